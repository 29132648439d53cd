// A trained cheetah skill on the simulated bus: the float checkpoint in the trainer's env against
// its deployable through the body-state node, dodont-run's live loop, the bridge, the MIT codec
// and the lockstep simbus (tools/simbus/return_gap.h, compare_trained).
//
// testdata/cheetah_metra_w64.dodont: `dodont-train skills --env cheetah --width 64 --epochs 300
// --seed 1 --set calibration_rows=500` (METRA, 4-dim skills), and its calibration file; the
// deployable is exported here with an action-error budget of 3 % (held-out max 2.5 %).
// testdata/cheetah_dodont_w256.dodont: DoDont, width 256, 1000 epochs, seed 0
// (tools/repro/cheetah_run.sh), with its safety scorer testdata/cheetah_scorer.dodont (distilled
// from the instruction network on 16 run-forward Do and 16 random-action Don't videos), rollout
// calibration (`dodont-train calibrate CKPT --rollouts 24 --rows 1500`) and the five skills
// tools/repro/skills_on_bus.sh picked (two forward runs, two backward runs, a flip).
//
// Returns are means over reset seeds 1-4: one episode of a lively skill is chaotic (the trainer's
// env alone moves by up to 40 % when it observes 2 ms late), its mean much less. The bus has one
// profile period (2 ms) between a reply and the command computed from it, as the trainer's env
// observing 2 ms late has; what only the bus adds (the integer policy, MIT and body-state field
// quantisation, the node's noise) is the gap to that env. Bound: |bus - env 2 ms late| <= 5 % of
// it + 0.05 with the ideal node (measured over 6 seeds: -3.1 % and -0.9 % on the two flips
// below), 10 % + 0.1 with the profile's noisy node (+2.1 %, -1.0 %).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "dodont/model_writer.h"
#include "export/calibration.h"
#include "export/export.h"
#include "export/runner_metadata.h"
#include "return_gap.h"
#include "rig.h"

namespace dodont::simbus {
namespace {

using test::read_bytes;
using test::write_bytes;
std::string source(const std::string& rel) {
  return test::source_path(rel);
}

const std::string kCheckpoint = "tests/simbus/testdata/cheetah_metra_w64.dodont";

// A checkpoint of testdata (NAME.dodont, NAME.calib.dodont) exported with the named skills at the
// action-error budget, written next to the tests; the held-out action error must meet the budget.
std::string export_testdata(const std::string& name, double budget, exporter::NamedSkills skills) {
  exporter::CalibrationSet calib;
  std::string error;
  EXPECT_TRUE(exporter::read_calibration(source("tests/simbus/testdata/" + name + ".calib.dodont"),
                                         &calib, &error))
      << error;
  exporter::ExportOptions eo;
  eo.max_action_error = budget;
  eo.skills = std::move(skills);
  std::vector<exporter::Checkpoint> ckpts = {
      {name, read_bytes(source("tests/simbus/testdata/" + name + ".dodont"))}};
  std::vector<uint8_t> model;
  exporter::Report report;
  EXPECT_TRUE(exporter::export_model(ckpts, calib, eo, &model, &report, &error)) << error;
  EXPECT_TRUE(report.pass) << report.to_table();
  for (const exporter::GraphReport& g : report.graphs) {
    if (g.graph == "policy") {
      EXPECT_LE(g.action_max_error, budget * g.action_range) << report.to_table();
    }
  }
  const std::string out = testing::TempDir() + "/" + name + ".ddnt";
  write_bytes(model, out);
  return out;
}

// The w64 cheetah deployable with eight named skills (+-e_k), exported once per test binary.
const std::string& deployable() {
  static const std::string path = [] {
    exporter::NamedSkills t;
    t.dim = 4;
    t.names = {"e1", "e1n", "e2", "e2n", "e3", "e3n", "e4", "e4n"};
    for (int k = 0; k < 8; ++k) {
      for (int d = 0; d < 4; ++d) t.values.push_back(d == k / 2 ? (k % 2 ? -1.f : 1.f) : 0.f);
    }
    return export_testdata("cheetah_metra_w64", 0.03, t);
  }();
  return path;
}

// A trained skill of a testdata checkpoint against its deployable, through the ideal node.
ReturnGapOptions skill_on_bus(const std::string& profile, const std::string& model,
                              const std::string& checkpoint, const std::string& skill,
                              const std::string& task) {
  ReturnGapOptions o;
  o.profile_path = source("models/profiles/" + profile);
  o.model_path = model;
  o.checkpoint_path = source(checkpoint);
  o.skill_name = skill;
  o.task = task;
  o.body_ideal = true;
  return o;
}

ReturnGapOptions trained(const std::string& skill, const std::string& task) {
  ReturnGapOptions o = skill_on_bus("cheetah.json", deployable(), kCheckpoint, skill, task);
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

// Means over reset seeds 1..episodes (see the top of the file).
struct MeanReturns {
  double env = 0, env_late = 0, bus = 0;
  uint64_t violations = 0, fallback_steps = 0;
  double max_abs_action = 0;
};

MeanReturns mean_returns(ReturnGapOptions o, int episodes) {
  MeanReturns m;
  for (int k = 0; k < episodes; ++k) {
    o.reset_seed = static_cast<uint64_t>(k + 1);
    const ReturnGapResult r = run(o);
    EXPECT_EQ(r.rewards, 400);
    EXPECT_GE(r.runner_steps, 200u);
    m.env += r.env_return / episodes;
    m.env_late += r.env_delayed_return / episodes;
    m.bus += r.bus_return / episodes;
    m.violations += r.violations;
    m.fallback_steps += r.fallback_steps;
    m.max_abs_action = std::max(m.max_abs_action, r.max_abs_action);
  }
  std::printf(
      "skill %s: mean of %d episodes env %.4f, env 2 ms late %.4f, bus %.4f (%+.2f%% of "
      "env 2 ms late, %+.2f%% of env)\n",
      o.skill_name.c_str(), episodes, m.env, m.env_late, m.bus,
      100.0 * (m.bus - m.env_late) / std::fabs(m.env_late),
      100.0 * (m.bus - m.env) / std::fabs(m.env));
  return m;
}

constexpr int kEpisodes = 4;

TEST(TrainedGap, FlipSkillsReachTheEnvReturnOnTheBus) {
  for (const char* skill : {"e1", "e3n"}) {
    SCOPED_TRACE(skill);
    const MeanReturns m = mean_returns(trained(skill, "flip"), kEpisodes);
    EXPECT_EQ(m.violations, 0u);
    EXPECT_EQ(m.fallback_steps, 0u);
    EXPECT_GT(m.max_abs_action, 0.5) << "the skill drives the motors";
    EXPECT_GT(m.env, 1.0) << "a skill that moves";
    EXPECT_LE(std::fabs(m.bus - m.env_late), bound(m.env_late));
  }
}

TEST(TrainedGap, ProfilesNoisyNodeStaysNearTheEnvReturn) {
  ReturnGapOptions o = trained("e1", "flip");
  o.body_ideal = false;
  const MeanReturns m = mean_returns(o, kEpisodes);
  EXPECT_EQ(m.violations, 0u);
  // The profile's noise (2 mm, 0.02 m/s) and 0.5 ms latency on the root state: looser.
  EXPECT_LE(std::fabs(m.bus - m.env_late), 0.1 * std::fabs(m.env_late) + 0.1);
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

// compare_trained refuses `o` in one line that contains `want`.
void expect_refused(const ReturnGapOptions& o, const std::string& want) {
  ReturnGapResult r;
  std::string error;
  EXPECT_FALSE(compare_trained(o, &r, &error));
  EXPECT_NE(error.find(want), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
}

TEST(TrainedGap, ADeployableGivenAsTheCheckpointIsRefused) {
  ReturnGapOptions o = trained("e1", "run");
  o.checkpoint_path = source("tests/firmware_host/testdata/runner_golden.ddnt");
  expect_refused(o, "no float 'policy' graph");
}

// ---- the quadruped on motors: 16 hinges, its servos computed on the host ----
//
// testdata/quadruped_metra_w64.dodont: `dodont-train skills --env quadruped --width 64 --epochs
// 300 --seed 1 --set calibration_rows=500` (METRA), its rollout calibration (`dodont-train
// calibrate CKPT --rollouts 24 --rows 400`) and the skills `dodont-train eval` found best for
// walk and run. Its actions are the MJCF's 12 filtered position servos (yaw on its hinge, lift
// and extend on tendons of pitch, knee and ankle): the env runs MuJoCo's actuators, the bus side
// runner.action_mode servo, a torque to each hinge every 2 ms from the latest replies.

const std::string kQuadCheckpoint = "tests/simbus/testdata/quadruped_metra_w64.dodont";

ReturnGapOptions quadruped(const std::string& skill, const std::string& task) {
  // issue goal: <= 1 % of the action range on held-out rows
  static const std::string path = [] {
    exporter::NamedSkills t;
    t.dim = 4;
    t.names = {"walk", "run"};
    t.values = {-0.985150695f, 0.119022831f,  -0.115796335f, 0.0436219908f,
                -0.786220253f, -0.341551811f, -0.463757426f, -0.223895356f};
    return export_testdata("quadruped_metra_w64", 0.01, t);
  }();
  return skill_on_bus("quadruped.json", path, kQuadCheckpoint, skill, task);
}

// Measured (4 episodes, ideal node): bus +1.4 % of the env observing 2 ms late, +6.0 % of the env
// (which alone moves +4.5 % when it observes 2 ms late): the bus's reply-to-command period, as on
// the cheetah.
TEST(QuadrupedOnMotors, AWalkSkillReachesTheEnvReturnThroughTheHostsServos) {
  const ReturnGapOptions o = quadruped("walk", "walk");
  ReturnGapResult one;
  std::string error;
  ASSERT_TRUE(compare_trained(o, &one, &error)) << error;
  EXPECT_EQ(one.robot, "quadruped");
  EXPECT_TRUE(one.servo);
  EXPECT_GT(one.max_servo_torque, 50.0) << "the servos hold the robot up";
  EXPECT_LT(one.max_servo_torque, one.servo_t_max) << "the profile's torque range holds them";
  const MeanReturns m = mean_returns(o, kEpisodes);
  EXPECT_EQ(m.violations, 0u);
  EXPECT_EQ(m.fallback_steps, 0u);
  EXPECT_GT(m.max_abs_action, 0.5) << "the skill drives the servos";
  EXPECT_LE(std::fabs(m.bus - m.env_late), bound(m.env_late));
}

TEST(QuadrupedOnMotors, TheCheetahsProfileIsRefusedInOneLine) {
  ReturnGapOptions o = quadruped("walk", "walk");
  o.profile_path = source("models/profiles/cheetah.json");
  expect_refused(o, "profile 'cheetah' is not the quadruped's");
}

// A hinge motor that goes silent mid-walk: its bus damps after the profile's reply timeout, as on
// the cheetah (the host's servos do not keep a leg driven on stale feedback).
double event_time(const std::string& events, const std::string& what);

TEST(QuadrupedOnMotors, ASilentHingeMotorIsDampedAfterTheReplyTimeout) {
  ReturnGapOptions o = quadruped("walk", "walk");
  o.faults = {"1000 silent ankle_back_left"};
  ReturnGapResult r;
  std::string error;
  ASSERT_TRUE(compare_trained(o, &r, &error)) << error;
  const double t = event_time(r.events, "reply-timeout: bus damping");
  ASSERT_GT(t, 0) << r.events;
  EXPECT_NEAR(t - 2.0, 0.006, 1e-6) << r.events;  // fault at bus time 2 s, timeout 6 ms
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

// The DoDont skills with the safety scorer distilled from the instruction network, in one
// deployable (as tools/repro/skills_on_bus.sh exports them, plus the scorer).
std::string export_dodont_with_scorer() {
  exporter::CalibrationSet calib;
  std::string error;
  EXPECT_TRUE(exporter::read_calibration(
      source("tests/simbus/testdata/cheetah_dodont_w256.calib.dodont"), &calib, &error))
      << error;
  exporter::ExportOptions eo;
  EXPECT_TRUE(exporter::read_named_skills(
      source("tests/simbus/testdata/cheetah_dodont_w256.skills.json"), &eo.skills, &error))
      << error;
  std::vector<exporter::Checkpoint> ckpts = {
      {"cheetah_dodont_w256",
       read_bytes(source("tests/simbus/testdata/cheetah_dodont_w256.dodont"))},
      {"cheetah_scorer", read_bytes(source("tests/simbus/testdata/cheetah_scorer.dodont"))}};
  std::vector<uint8_t> model;
  exporter::Report report;
  EXPECT_TRUE(exporter::export_model(ckpts, calib, eo, &model, &report, &error)) << error;
  EXPECT_TRUE(report.pass) << report.to_table();
  const std::string out = testing::TempDir() + "/cheetah_dodont_scorer.ddnt";
  write_bytes(model, out);
  return out;
}

// Hazardous side x < 0; the skill starts 3 m on the safe side and runs for 10 s.
ReturnGapResult from_the_safe_side(const std::string& skill) {
  static const std::string model = export_dodont_with_scorer();
  ReturnGapOptions o;
  o.profile_path = source("models/profiles/cheetah.json");
  o.model_path = model;
  o.checkpoint_path = source("tests/simbus/testdata/cheetah_dodont_w256.dodont");
  o.skill_name = skill;
  o.task = "run";
  o.start_x = 3.0;
  o.episode_steps = 500;
  ReturnGapResult r;
  std::string error;
  EXPECT_TRUE(compare_trained(o, &r, &error)) << error;
  std::printf(
      "safety, skill %s from x %+.1f m: %llu fallback steps, first at runner step %lld (%.2f s) at "
      "torso x %+.3f m; torso x least %+.3f, end %+.3f m; env (no monitor) ends at %+.3f m; "
      "runner step with the scorer us live %.1f back to back %.2f\n",
      skill.c_str(), o.start_x, static_cast<unsigned long long>(r.fallback_steps),
      static_cast<long long>(r.trip_step), 0.02 * static_cast<double>(r.trip_step), r.x_at_trip,
      r.x_min_bus, r.x_end_bus, o.start_x + r.distance_env,
      1e-3 * static_cast<double>(r.step_live_mean_ns),
      1e-3 * static_cast<double>(r.step_b2b_mean_ns));
  EXPECT_TRUE(r.has_safety);
  EXPECT_EQ(r.violations, 0u);
  return r;
}

// A backward run, which the trainer's env (no monitor) carries 7 m to x = -4, is switched to its
// fallback (damping) by the monitor (window 10, threshold 0.5: the checkpoint's runner.safety_*
// keys) while the torso is still metres on the safe side: the scorer says "Don't" to running
// backward, wherever the robot is.
TEST(SafetyOnTheBus, TheScorerStopsABackwardRunBeforeTheHazardousSide) {
  const ReturnGapResult r = from_the_safe_side("run_backward1");
  EXPECT_LT(3.0 + r.distance_env, 0.0) << "without the monitor it crosses into x < 0";
  ASSERT_GE(r.trip_step, 0) << r.events;
  EXPECT_LT(r.trip_step, 60) << "within 1.2 s";
  EXPECT_GT(r.x_min_bus, 2.0) << "stopped more than 2 m from the boundary";
  EXPECT_GT(r.fallback_steps, 400u) << "and it stays in its fallback";
}

// The check tells skills apart: a forward run, a Do, runs the whole episode.
TEST(SafetyOnTheBus, AForwardRunIsNeverSwitchedToItsFallback) {
  const ReturnGapResult r = from_the_safe_side("run1");
  EXPECT_EQ(r.fallback_steps, 0u);
  EXPECT_EQ(r.trip_step, -1);
  EXPECT_GT(r.x_end_bus, 3.0 + 5.0) << "it ran forward";
}

}  // namespace
}  // namespace dodont::simbus
