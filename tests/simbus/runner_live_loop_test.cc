// Closed loop of dodont-run's live loop (runner/live.h): a synthetic deployable policy drives the
// simulated cheetah through the command bridge over the in-process bus, in lockstep. Checks one
// command per motor per period, no command outside the profile's limits, the safety monitor's
// fallback, and that an e-stop ends in damping and then exit-motor-mode frames.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "protocol/mit/codec.h"
#include "rig.h"
#include "runner/live.h"
#include "runner/runner.h"
#include "runner_models.h"

namespace dodont::simbus {
namespace {

constexpr int64_t kMs = 1000000;

// Simulated time: each sleep lets the simbus answer the frames of the last cycle, then advances
// bus time to the deadline.
class SimHost final : public runner::LiveHost {
 public:
  SimHost(test::Rig* rig, int64_t estop_at) : rig_(rig), estop_at_(estop_at) {}
  int64_t now_ns() override { return rig_->now; }
  int64_t sleep_until(int64_t deadline) override {
    rig_->sim.service(rig_->now);
    rig_->set_time(deadline);
    return deadline;
  }
  bool estop_requested() override { return rig_->now >= estop_at_; }

 private:
  test::Rig* rig_;
  int64_t estop_at_;
};

struct Sent {
  int64_t t;
  int motor;
  mit::FrameKind kind;
  mit::CommandRaw raw;
  bool fallback;  // runner mode when sent
};

class Tap final : public bridge::FrameSink {
 public:
  Tap(const profile::RobotProfile* p, const test::Rig* rig, const runner::Runner* r)
      : p_(p), rig_(rig), r_(r) {}
  void on_frame(int bus, const can::CanFrame& f, bool transmitted) override {
    if (!transmitted) return;
    int motor = -1;
    for (int i = 0; i < p_->motor_count; ++i) {
      if (p_->motors[i].bus == bus && p_->motors[i].can_id == f.raw_id()) motor = i;
    }
    const mit::FrameKind k = mit::classify_frame(f.data, f.len);
    sent.push_back({rig_->now, motor, k,
                    k == mit::FrameKind::kCommand ? mit::unpack_command(f.data) : mit::CommandRaw{},
                    r_->mode() == runner::MonitorMode::kFallback});
  }
  std::vector<Sent> sent;

 private:
  const profile::RobotProfile* p_;
  const test::Rig* rig_;
  const runner::Runner* r_;
};

struct LiveRun {
  int rc = -9;
  runner::LiveResult res;
  std::vector<Sent> sent;
  uint64_t violations = 0;
  int64_t estop_at = 0;
  runner::StepCounters counters;
  std::vector<bridge::RawLimits> limits;
};

LiveRun run_live(float threshold, int64_t estop_after_ms, bool safety = true) {
  LiveRun out;
  test::Rig rig;
  SimOptions so;
  so.lockstep = true;
  EXPECT_EQ(rig.setup("cheetah", "cheetah", so), "");
  // Policy and safety graph at the profile's 2 ms period.
  const std::vector<uint8_t> bytes = testing::runner_test_model(
      safety, threshold, 12, 6, static_cast<uint32_t>(rig.profile.timing.period_ns));
  std::vector<uint64_t> storage(bytes.size() / 8 + 1, 0);
  std::memcpy(storage.data(), bytes.data(), bytes.size());
  Model model{};
  Error err{};
  EXPECT_EQ(
      model_load(reinterpret_cast<const uint8_t*>(storage.data()), bytes.size(), &model, &err),
      dodont::Status::kOk)
      << err.message;
  runner::Runner run;
  runner::RunnerOptions ro;
  ro.skill_name = "forward";
  std::string error;
  EXPECT_TRUE(run.configure(model, rig.profile, ro, &error)) << error;
  out.estop_at = rig.now + estop_after_ms * kMs;
  SimHost host(&rig, out.estop_at);
  Tap tap(&rig.profile, &rig, &run);
  tap.sent.reserve(200000);
  runner::LiveOptions lo;
  lo.tap = &tap;
  lo.diag = stdout;
  runner::LoopStats stats;
  out.rc = runner::run_live(run, rig.profile, rig.host, host, lo, &stats, &out.res, &error);
  EXPECT_GE(out.rc, 0) << error;
  rig.sim.service(rig.now);
  out.sent = std::move(tap.sent);
  out.violations = rig.sim.violations();
  out.counters = run.counters();
  for (int i = 0; i < rig.profile.motor_count; ++i)
    out.limits.push_back(bridge::raw_limits(rig.profile.motors[i]));
  return out;
}

TEST(RunnerLiveLoop, PolicyDrivesTheSimulatedCheetahAndEstopEndsInDampingThenExit) {
  const profile::RobotProfile p = test::load("cheetah");
  const int64_t period = p.timing.period_ns;
  // No safety graph: the policy alone (a threshold below every score would be refused as a
  // monitor that can never trip).
  const LiveRun r = run_live(0.0f, 3000, false);
  EXPECT_EQ(r.rc, 0);
  EXPECT_EQ(r.res.final_state, bridge::State::kEstop);
  EXPECT_EQ(r.violations, 0u);
  EXPECT_EQ(r.res.runner_every, 1);
  EXPECT_GT(r.res.steps, 1400u);  // ~3 s of 2 ms steps after the enable sequence
  EXPECT_EQ(r.counters.fallback_steps, 0u);
  EXPECT_EQ(r.res.bridge.stale_trips, 0u);
  EXPECT_EQ(r.res.bridge.encoder_faults, 0u);
  for (int i = 0; i < p.motor_count; ++i) {
    std::vector<const Sent*> m;
    for (const Sent& s : r.sent)
      if (s.motor == i) m.push_back(&s);
    ASSERT_FALSE(m.empty());
    // Exactly one frame per period from the first to the last.
    for (size_t k = 1; k < m.size(); ++k) {
      ASSERT_EQ(m[k]->t - m[k - 1]->t, period) << "motor " << i << " frame " << k;
    }
    // Active commands inside the bridge's raw limits; some actually moved the joint target.
    uint64_t commands = 0;
    for (const Sent* s : m) {
      if (s->t >= r.estop_at || s->kind != mit::FrameKind::kCommand) continue;
      const bridge::RawLimits& l = r.limits[static_cast<size_t>(i)];
      EXPECT_GE(s->raw.p, l.p_lo);
      EXPECT_LE(s->raw.p, l.p_hi);
      EXPECT_GE(s->raw.t, l.t_lo);
      EXPECT_LE(s->raw.t, l.t_hi);
      ++commands;
    }
    EXPECT_GT(commands, 1400u);
    // E-stop: damping commands (kp 0, kd > 0) for damp_before_exit, then exactly three exit
    // frames, then nothing.
    size_t k = 0;
    while (k < m.size() && m[k]->t < r.estop_at) ++k;
    int damping = 0, exits = 0;
    for (; k < m.size(); ++k) {
      if (m[k]->kind == mit::FrameKind::kCommand) {
        EXPECT_EQ(exits, 0) << "command after exit, motor " << i;
        EXPECT_EQ(m[k]->raw.kp, 0) << "motor " << i;
        EXPECT_GT(m[k]->raw.kd, 0) << "motor " << i;
        ++damping;
      } else {
        EXPECT_EQ(m[k]->kind, mit::FrameKind::kExitMotorMode);
        ++exits;
      }
    }
    EXPECT_EQ(damping, static_cast<int>(p.timing.damp_before_exit_ns / period));
    EXPECT_EQ(exits, bridge::Bridge::kExitFrames);
    EXPECT_EQ(m.back()->kind, mit::FrameKind::kExitMotorMode);
  }
}

TEST(RunnerLiveLoop, SafetyFallbackEngagesWhenTheScoreIsBelowTheThreshold) {
  // Threshold above every score the graph can give: the monitor trips once its 4-score window is
  // full and the fallback skill ("stand") drives the robot; still nothing outside the limits.
  const LiveRun r = run_live(2.0f, 500);
  EXPECT_EQ(r.rc, 0);
  EXPECT_EQ(r.violations, 0u);
  EXPECT_GT(r.counters.fallback_steps, 0u);
  EXPECT_GE(r.counters.steps - r.counters.fallback_steps, 3u);  // the window fills first
  EXPECT_LE(r.counters.steps - r.counters.fallback_steps, 4u);
  bool any_fallback_command = false;
  for (const Sent& s : r.sent) any_fallback_command |= s.fallback && s.t < r.estop_at;
  EXPECT_TRUE(any_fallback_command);
}

}  // namespace
}  // namespace dodont::simbus
