// A trained cheetah skill on the simulated bus: the float checkpoint in the trainer's env against
// its 16x8 deployable through the body-state node, dodont-run's live loop, the bridge, the MIT
// codec and the lockstep simbus (tools/simbus/return_gap.h, compare_trained).
//
// testdata/cheetah_metra_w64.dodont: `dodont-train skills --env cheetah --width 64 --epochs 300
// --seed 1 --set calibration_rows=500` (METRA, 4-dim skills), and its calibration file; the
// deployable is exported here with an action-error budget of 3 %: its held-out max error is
// 2.5 % of the range, above the exporter's default 2 % (trained cheetah policies miss it until the
// exporter's mixed-precision layers; the other options, --headroom and --percentile, do not
// bring it under 2.4 %).
//
// Bound: |bus - env| <= 5 % of the env return + 0.05 (measured +2.38 % and +0.16 % on the two
// flip skills below with the ideal node; over 15 skills of three width-128 checkpoints 12 were
// within 5 %, tools/simbus/README.md). What differs on the bus: the 16x8 policy (max action error
// 2.5 % of the range: torque actions feel it most, 0.025 x 120 N m = 3 N m on bthigh before the
// 48 N m clamp), MIT and body-state field quantisation (rootx in 6.1 mm codes), and the 2 ms
// between a reply and the command computed from it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "dodont/model_writer.h"
#include "export/calibration.h"
#include "export/export.h"
#include "return_gap.h"

namespace dodont::simbus {
namespace {

std::string source(const std::string& rel) {
  const char* dir = std::getenv("DODONT_SOURCE_DIR");
  return std::string(dir != nullptr ? dir : ".") + "/" + rel;
}

const std::string kCheckpoint = "tests/simbus/testdata/cheetah_metra_w64.dodont";
const std::string kCalibration = "tests/simbus/testdata/cheetah_metra_w64.calib.dodont";

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::vector<uint8_t> out;
  FILE* f = std::fopen(path.c_str(), "rb");
  EXPECT_NE(f, nullptr) << path;
  if (f == nullptr) return out;
  uint8_t buf[65536];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) out.insert(out.end(), buf, buf + n);
  std::fclose(f);
  return out;
}

// A right-is-safe state scorer over the transition (s, s') of the trainer's 18-element cheetah
// observation: p = sigmoid(k (x' - margin)), x' = s'[0] = the torso's rootx after the step. The
// analytic form of what a scorer distilled from a right-is-safe instruction network learns (as
// the trainer's learning check does for the point mass), with a margin so that it says
// "hazardous" before the torso reaches x = 0.
std::vector<uint8_t> right_safe_scorer(double k, double margin) {
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  w.set_string("dodont.producer", "tests/simbus/trained_gap_test");
  const uint32_t g = w.add_graph("safety", true);
  const uint32_t in = w.add_value(g, format::DType::kF32, {1, 1, 36});
  const uint32_t y = w.add_value(g, format::DType::kF32, {1, 1, 1});
  const uint32_t p = w.add_value(g, format::DType::kF32, {1, 1, 1});
  std::vector<float> weight(36, 0.0f), bias = {static_cast<float>(-k * margin)};
  weight[18] = static_cast<float>(k);
  OpSpec fc{format::OpType::kFullyConnected, {in}, y};
  fc.tensors[format::kSlotWeights] =
      w.add_tensor("safety/fc.weight", format::DType::kF32, {1, 36}, weight.data());
  fc.tensors[format::kSlotBias] =
      w.add_tensor("safety/fc.bias", format::DType::kF32, {1}, bias.data());
  w.add_op(g, fc);
  w.add_op(g, OpSpec{format::OpType::kSigmoid, {y}, p});
  w.set_graph_io(g, {in}, {p});
  std::vector<uint8_t> out;
  std::string error;
  EXPECT_TRUE(w.finish(&out, &error)) << error;
  return out;
}

constexpr double kScorerGain = 40, kScorerMargin = 0.08;  // per m; m

// The deployable (with the scorer above when `scorer`), exported once per test binary with named
// skills, written next to the tests.
std::string export_deployable(bool scorer) {
  {
    exporter::CalibrationSet calib;
    std::string error;
    EXPECT_TRUE(exporter::read_calibration(source(kCalibration), &calib, &error)) << error;
    exporter::ExportOptions eo;
    eo.max_action_error = 0.03;
    eo.skills.dim = 4;
    eo.skills.names = {"e1", "e1n", "e2", "e2n", "e3", "e3n", "e4", "e4n"};
    for (int k = 0; k < 8; ++k) {
      for (int d = 0; d < 4; ++d)
        eo.skills.values.push_back(d == k / 2 ? (k % 2 ? -1.f : 1.f) : 0.f);
    }
    std::vector<exporter::Checkpoint> ckpts = {
        {"cheetah_metra_w64", read_bytes(source(kCheckpoint))}};
    if (scorer) ckpts.push_back({"right_safe", right_safe_scorer(kScorerGain, kScorerMargin)});
    std::vector<uint8_t> model;
    exporter::Report report;
    EXPECT_TRUE(exporter::export_model(ckpts, calib, eo, &model, &report, &error)) << error;
    EXPECT_TRUE(report.pass) << report.to_table();
    const std::string out =
        testing::TempDir() + (scorer ? "/cheetah_w64_scorer.ddnt" : "/cheetah_metra_w64.ddnt");
    FILE* f = std::fopen(out.c_str(), "wb");
    EXPECT_NE(f, nullptr);
    if (f != nullptr) {
      std::fwrite(model.data(), 1, model.size(), f);
      std::fclose(f);
    }
    return out;
  }
}

const std::string& deployable() {
  static const std::string path = export_deployable(false);
  return path;
}

ReturnGapOptions trained(const std::string& skill, const std::string& task) {
  ReturnGapOptions o;
  o.profile_path = source("models/profiles/cheetah.json");
  o.model_path = deployable();
  o.checkpoint_path = source(kCheckpoint);
  o.skill_name = skill;
  o.task = task;
  o.body_ideal = true;
  // The exporter's one scale per input gives q:rootz and qd:rootz a +-20.9 range the profile's
  // +-5 m / +-20 m/s fields cannot hold; the runner refuses that, so both ends widen them.
  o.widen_body_ranges = true;
  return o;
}

double bound(double env_return) {
  return 0.05 * std::fabs(env_return) + 0.05;
}

ReturnGapResult run(const ReturnGapOptions& o) {
  ReturnGapResult r;
  std::string error;
  EXPECT_TRUE(compare_trained(o, &r, &error)) << error;
  std::printf(
      "skill %s (%s%s): env %.4f (unclamped %.4f), bus %.4f, gap %+.4f (%+.2f%%), bound %.4f, "
      "torso x env %+.3f bus %+.3f m, runner step us live %.1f back to back %.1f\n",
      o.skill_name.c_str(), o.task.c_str(), o.body_ideal ? ", ideal node" : ", profile's node",
      r.env_return, r.env_unclamped_return, r.bus_return, r.gap(),
      100.0 * r.gap() / std::fabs(r.env_return), bound(r.env_return), r.distance_env,
      r.distance_bus, 1e-3 * static_cast<double>(r.step_live_mean_ns),
      1e-3 * static_cast<double>(r.step_b2b_mean_ns));
  return r;
}

void expect_within_bound(const ReturnGapResult& r) {
  EXPECT_EQ(r.rewards, 400);
  EXPECT_GE(r.runner_steps, 200u);
  EXPECT_EQ(r.violations, 0u);
  EXPECT_EQ(r.fallback_steps, 0u);
  EXPECT_GT(r.max_abs_action, 0.5) << "the skill drives the motors";
  EXPECT_LE(std::fabs(r.gap()), bound(r.env_return));
}

TEST(TrainedGap, FlipSkillsReachTheEnvReturnOnTheBus) {
  for (const char* skill : {"e1", "e3n"}) {
    SCOPED_TRACE(skill);
    const ReturnGapResult r = run(trained(skill, "flip"));
    expect_within_bound(r);
    EXPECT_GT(r.env_return, 1.0) << "a skill that moves";
  }
}

TEST(TrainedGap, ProfilesNoisyNodeStaysNearTheEnvReturn) {
  ReturnGapOptions o = trained("e1", "flip");
  o.body_ideal = false;
  const ReturnGapResult r = run(o);
  EXPECT_EQ(r.violations, 0u);
  // The profile's noise (2 mm, 0.02 m/s) and 0.5 ms latency on the root state: looser.
  EXPECT_LE(std::fabs(r.gap()), 0.1 * std::fabs(r.env_return) + 0.1);
}

TEST(TrainedGap, ANamedSkillTheModelLacksIsOneClearError) {
  ReturnGapOptions o = trained("walk", "run");
  ReturnGapResult r;
  std::string error;
  EXPECT_FALSE(compare_trained(o, &r, &error));
  EXPECT_NE(error.find("no such skill"), std::string::npos) << error;
  EXPECT_NE(error.find("e1n"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
}

TEST(TrainedGap, AZOfTheWrongDimensionIsOneClearError) {
  ReturnGapOptions o = trained("", "run");
  o.skill = {0.5, 0.5};
  ReturnGapResult r;
  std::string error;
  EXPECT_FALSE(compare_trained(o, &r, &error));
  EXPECT_NE(error.find("skill has 2 values"), std::string::npos) << error;
}

TEST(TrainedGap, ADeployableGivenAsTheCheckpointIsRefused) {
  ReturnGapOptions o = trained("e1", "run");
  o.checkpoint_path = source("tests/firmware_host/testdata/runner_golden.ddnt");
  ReturnGapResult r;
  std::string error;
  EXPECT_FALSE(compare_trained(o, &r, &error));
  EXPECT_NE(error.find("no float 'policy' graph"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
}

// ---- body-state node faults on the bus: the runner's bridge must damp the robot ----

// Bus time (s) of the first bridge event line containing `what`, or -1.
double event_time(const std::string& events, const std::string& what) {
  for (size_t at = 0; at < events.size();) {
    const size_t end = events.find('\n', at);
    const std::string line = events.substr(at, end - at);
    const size_t open = line.find('[');
    if (line.find(what) != std::string::npos && open != std::string::npos) {
      return std::atof(line.c_str() + open + 1);
    }
    if (end == std::string::npos) break;
    at = end + 1;
  }
  return -1;
}

ReturnGapResult with_fault(const std::string& line) {
  ReturnGapOptions o = trained("e1", "flip");
  o.faults = {line};
  ReturnGapResult r;
  std::string error;
  EXPECT_TRUE(compare_trained(o, &r, &error)) << error;
  std::printf("fault '%s': body trips %llu, motors damped %.1f ms after its start, final %s\n",
              line.c_str(), static_cast<unsigned long long>(r.body_trips),
              static_cast<double>(r.damped_after_ns) * 1e-6, r.final_state.c_str());
  return r;
}

// The fault starts 1 s into the run (bus time 2 s: the bus clock starts at 1 s). A silent motor is
// damped after the profile's reply timeout (6 ms, measured below); the body state must be as fast.
constexpr int64_t kSilentMotorBoundNs = 6000000;

TEST(BodyFaults, ASilentMotorIsDampedAfterTheReplyTimeout) {
  const ReturnGapResult r = with_fault("1000 silent bthigh");
  const double t = event_time(r.events, "reply-timeout: bus damping");
  ASSERT_GT(t, 0) << r.events;
  EXPECT_NEAR(t - 2.0, 1e-9 * kSilentMotorBoundNs, 1e-6) << r.events;
}

TEST(BodyFaults, EveryDetectableNodeFaultDampsTheRobotWithinTheSilentMotorBound) {
  struct Case {
    const char* fault;
    const char* event;  // what the bridge says
  };
  for (const Case& c : {Case{"1000 silent body", "body-state stale"},
                        Case{"1000 stale-counter body", "body-state fault"},
                        Case{"1000 bad-crc body", "body-state fault"},
                        Case{"1000 torn body", "body-state fault"}}) {
    SCOPED_TRACE(c.fault);
    const ReturnGapResult r = with_fault(c.fault);
    EXPECT_EQ(r.body_trips, 1u) << r.events;
    EXPECT_NE(r.events.find(c.event), std::string::npos) << r.events;
    ASSERT_GE(r.damped_after_ns, 0) << r.events;
    EXPECT_LE(r.damped_after_ns, kSilentMotorBoundNs) << r.events;
    EXPECT_EQ(r.violations, 0u);
  }
}

TEST(BodyFaults, LosingHalfTheFramesTripsOnceTheCounterSkipsTooFar) {
  // Single lost samples are within max_delta_counter (2) and tolerated, so the trip comes when
  // the losses line up (at random: 2-14 ms in the runs measured), not within a fixed bound.
  const ReturnGapResult r = with_fault("1000 drop body p=0.5");
  EXPECT_EQ(r.body_trips, 1u) << r.events;
  EXPECT_GE(r.damped_after_ns, 0) << r.events;
  EXPECT_LT(r.damped_after_ns, 100000000) << r.events;
}

TEST(BodyFaults, TornSamplesAreNamedByTheBridge) {
  const ReturnGapResult r = with_fault("1000 torn body");
  EXPECT_NE(r.events.find("torn sample"), std::string::npos) << r.events;
  EXPECT_GT(event_time(r.events, "torn sample"), 2.0);
}

TEST(BodyFaults, FrozenValuesWithALiveCounterPassTheProtocolChecks) {
  // A node whose estimate stops while its counter and CRC stay valid: nothing in the protocol
  // (counter, CRC, timeout) can see it, so the bridge does not trip; the motors are damped only
  // by the e-stop at the episode's end (~3 s later). A plausibility check against the motors'
  // motion is what would catch it.
  const ReturnGapResult r = with_fault("1000 frozen body");
  EXPECT_EQ(r.body_trips, 0u) << r.events;
  EXPECT_GT(r.damped_after_ns, 1000000000) << r.events;
}

TEST(BodyFaults, ACleanNodeNeverTrips) {
  ReturnGapOptions o = trained("e1", "flip");
  o.faults = {"4500 silent body for=1"};  // after the episode's end: nothing happens in it
  ReturnGapResult r;
  std::string error;
  ASSERT_TRUE(compare_trained(o, &r, &error)) << error;
  EXPECT_EQ(r.body_trips, 0u) << r.events;
  EXPECT_EQ(r.final_state, "estop");
}

// ---- the safety scorer on the bus ----

// The scorer exported with the trained policy, scoring the bus's own transitions (root state from
// the body-state node): started 0.15 m on the safe side, the skill's torso lurches back as it
// settles (-0.15 m in the first 0.25 s, then it crawls: the skills of this short-trained
// checkpoint move little under the profile's torque limits, 25-40 % of the trainer's gear
// torques), and the monitor (window 10, threshold 0.5: the checkpoint's runner.safety_* keys)
// switches it to its fallback (damping) once the windowed score falls below the threshold. The
// window makes it trip 0.2 s after the torso passes the margin, so this lurch still carries the
// torso ~1 cm past x = 0 (printed): the "stop before the boundary" case needs skills that travel.
TEST(SafetyOnTheBus, TheScorerSwitchesADriftingSkillToItsFallback) {
  static const std::string scorer_model = export_deployable(true);
  ReturnGapOptions o = trained("", "run_backward");
  o.model_path = scorer_model;
  o.skill = {0, 0, -0.7, -0.7};
  o.start_x = 0.15;
  o.episode_steps = 500;  // 10 s
  ReturnGapResult r;
  std::string error;
  ASSERT_TRUE(compare_trained(o, &r, &error)) << error;
  std::printf(
      "safety: %llu fallback steps, first fallback at runner step %lld (%.2f s) at torso x %+.3f "
      "m; torso x start %+.3f, least %+.3f, end %+.3f m; env (no monitor) travelled %+.3f m; "
      "runner step with the scorer us live %.1f back to back %.2f\n",
      static_cast<unsigned long long>(r.fallback_steps), static_cast<long long>(r.trip_step),
      0.02 * static_cast<double>(r.trip_step), r.x_at_trip, r.x_start_bus, r.x_min_bus, r.x_end_bus,
      r.distance_env, 1e-3 * static_cast<double>(r.step_live_mean_ns),
      1e-3 * static_cast<double>(r.step_b2b_mean_ns));
  ASSERT_TRUE(r.has_safety);
  EXPECT_LT(o.start_x + r.distance_env, kScorerMargin)
      << "without the monitor it passes the margin";
  ASSERT_GE(r.trip_step, 0) << r.events;
  EXPECT_GT(r.fallback_steps, 0u);
  EXPECT_LT(r.x_at_trip, kScorerMargin) << "the trip follows the scorer, not something else";
  EXPECT_EQ(r.violations, 0u);
}

}  // namespace
}  // namespace dodont::simbus
