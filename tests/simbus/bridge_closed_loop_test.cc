// Closed loop: the command bridge (firmware_host/bridge) streaming setpoints to the simbus over
// the in-process bus. Checks that joints track, that no command outside the profile's limits
// reaches the wire, and that under each injected fault the bridge reaches its safe state within
// the time the profile promises. Prints the fault matrix with the measured times.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "bridge/bridge.h"
#include "faults.h"
#include "rig.h"

namespace dodont::simbus {
namespace {

constexpr int64_t kMs = 1000000;
constexpr int64_t kFaultAtMs = 1000;  // after enable and the 0.5 s gain ramp

struct Outcome {
  double safe_ms = -1;  // fault start -> bus damping / stopped or bridge left active; -1: never
  bridge::State final_state = bridge::State::kUnconfigured;
  bridge::BusMode final_mode = bridge::BusMode::kNormal;
  uint64_t violations = 0;
  double track_error = 0;        // |q - target| of the tracked joint at the end (no fault runs)
  bool damping_on_wire = false;  // the firmware of a bus-0 motor holds kp 0, kd > 0
  uint64_t encoder_faults = 0;
  uint64_t implausible = 0;  // replies of the tracked joint failing the consistency check
};

// Runs the cheetah for duration_ms with the bridge holding the start pose and moving `joint`
// to `target`; `fault` (may be empty) is a simbus fault line; stale_at_ms >= 0 stops the setpoint
// stream then (an upstream fault).
// sine_amp > 0 adds a 1 Hz sine of that amplitude to the target (a moving joint, fastest at the
// fault time).
Outcome run(const std::string& fault, int64_t duration_ms, int64_t stale_at_ms = -1,
            const char* joint = "bthigh", float target = 0.15f, double sine_amp = 0) {
  test::Rig rig;
  std::vector<Fault> faults;
  const profile::RobotProfile p = test::load("cheetah");
  if (!fault.empty()) {
    Fault f;
    bool is_fault = false;
    std::string error;
    EXPECT_TRUE(parse_fault_line(fault, p, &f, &is_fault, &error)) << error;
    faults.push_back(f);
  }
  Outcome out;
  const std::string error = rig.setup("cheetah", "cheetah", {}, faults);
  EXPECT_EQ(error, "");
  if (!error.empty()) return out;
  bridge::Bridge br;
  std::string berr;
  EXPECT_TRUE(br.configure(rig.profile, rig.host, &berr)) << berr;
  const int64_t start = rig.now, period = rig.profile.timing.period_ns;
  const int tracked = rig.profile.find_joint(joint);
  std::array<bridge::JointCommand, profile::kMaxMotors> hold{};
  bool held = false;
  br.activate(start);
  for (int64_t t = start; t < start + duration_ms * kMs; t += period) {
    rig.set_time(t);
    br.read(t);
    bridge::Event ev;
    while (br.pop_event(&ev)) {
    }
    if (br.state() == bridge::State::kActive && !held) {
      for (int i = 0; i < rig.profile.motor_count; ++i) {
        const auto& m = rig.profile.motors[i];
        hold[i] = {br.motor(i).joint.q, 0, m.default_kp, m.default_kd, 0};
      }
      // The profile's bring-up gains cannot lift the body; the tracked joint gets stiff ones.
      hold[tracked] = {target, 0, 400.0f, 4.0f, 0};
      held = true;
    }
    if (held && sine_amp > 0) {
      const double s = static_cast<double>(t - start) * 1e-9;
      hold[tracked].q = target + static_cast<float>(sine_amp * std::sin(2 * std::numbers::pi * s));
    }
    const bool streaming = stale_at_ms < 0 || t - start < stale_at_ms * kMs;
    if (held && streaming) br.set_setpoints({hold.data(), size_t(rig.profile.motor_count)}, t);
    const bool after = t - start >= kFaultAtMs * kMs;
    const bool safe = br.state() != bridge::State::kActive || br.setpoint_stale() ||
                      br.bus(0).mode != bridge::BusMode::kNormal;
    if (after && safe && out.safe_ms < 0) {
      out.safe_ms = static_cast<double>(t - start - kFaultAtMs * kMs) * 1e-6;
    }
    br.write(t);
    rig.sim.service(t);
  }
  out.final_state = br.state();
  out.final_mode = br.bus(0).mode;
  out.violations = rig.sim.violations();
  out.track_error = std::fabs(rig.sim.joint_q(tracked) - hold[tracked].q);
  out.encoder_faults = br.counters().encoder_faults;
  out.implausible = br.motor(tracked).implausible_replies;
  for (int i = 0; i < rig.profile.motor_count; ++i) {
    if (rig.profile.motors[i].bus != 0) continue;
    const mit::Command& c = rig.sim.firmware(i).command();
    if (c.kp == 0 && c.kd > 0.5f) out.damping_on_wire = true;
  }
  return out;
}

TEST(BridgeClosedLoop, JointTracksTheSetpointWithNoOutOfLimitCommand) {
  const Outcome o = run("", 2000);
  EXPECT_EQ(o.final_state, bridge::State::kActive);
  // kp 400 against the ~27 Nm body load leaves about 0.07 rad of steady-state error.
  EXPECT_LT(o.track_error, 0.1) << "bthigh error " << o.track_error << " rad";
  EXPECT_EQ(o.violations, 0u);
  // A setpoint beyond the joint limit is clamped by the bridge: still nothing outside on the wire.
  const Outcome clamped = run("", 1500, -1, "fthigh", 0.5f);
  EXPECT_EQ(clamped.violations, 0u);
  EXPECT_GT(clamped.track_error, 0.5 - 0.00698 - 0.05);  // held at (or below) the 0.007 limit
}

// A moving joint, with and without encoder noise at a real encoder's level (std 0.001 rad is
// ~2.6 counts of a 14-bit encoder), must not trip the stuck or implausible-feedback checks.
TEST(BridgeClosedLoop, MovingJointAndRealEncoderNoiseDoNotTripEncoderChecks) {
  for (const char* f : {"", "0 noise all std=0.001"}) {
    const Outcome o = run(f, 3000, -1, "bthigh", 0.15f, 0.2);
    EXPECT_EQ(o.final_state, bridge::State::kActive) << f;
    EXPECT_EQ(o.encoder_faults, 0u) << f;
    EXPECT_EQ(o.violations, 0u) << f;
    EXPECT_LT(o.track_error, 0.2) << f;
    std::printf("moving joint, fault '%s': implausible replies %llu, tracking error %.3f rad\n", f,
                static_cast<unsigned long long>(o.implausible), o.track_error);
  }
}

// The fault matrix: fault line, the profile's promise (ms) and what "safe" must look like.
struct Case {
  const char* name;
  const char* fault;
  int64_t stale_at_ms;
  double sine_amp;   // moving target (encoder faults need motion to be observable)
  double budget_ms;  // reply_timeout / setpoint_timeout + detection granularity (2 periods)
  bridge::State final_state;
};

TEST(BridgeClosedLoop, EveryFaultReachesTheSafeStateInTime) {
  const profile::Timing tm = test::load("cheetah").timing;
  const double period = static_cast<double>(tm.period_ns) * 1e-6;
  const double reply_budget = static_cast<double>(tm.reply_timeout_ns) * 1e-6 + 2 * period;
  const double stale_budget = static_cast<double>(tm.setpoint_timeout_ns) * 1e-6 + 2 * period;
  const profile::EncoderChecks ec = test::load("cheetah").encoder;
  constexpr double kSineAmp = 0.2;  // rad, 1 Hz: 1.26 rad/s at the fault time
  // Stuck: stuck_replies replies plus the time the target needs to move stuck_motion_rad.
  const double stuck_budget = ec.stuck_replies * period +
                              1e3 * ec.stuck_motion_rad / (2 * std::numbers::pi * kSineAmp) +
                              2 * period;
  // Noise: implausible_count bad replies inside the window, at most the window.
  const double noise_budget = ec.implausible_window * period + 2 * period;
  const Case cases[] = {
      {"silent motor", "1000 silent bthigh", -1, 0, reply_budget, bridge::State::kFault},
      {"all frames dropped", "1000 drop bthigh p=1", -1, 0, reply_budget, bridge::State::kFault},
      {"replies 20 ms late", "1000 delay bthigh ms=20", -1, 0, reply_budget,
       bridge::State::kActive},
      {"reply length 5", "1000 reply-len bthigh len=5", -1, 0, reply_budget, bridge::State::kFault},
      {"motor error code", "1000 motor-error bthigh code=1", -1, 0, 2 * period,
       bridge::State::kActive},
      {"bus-off", "1000 bus-off bus0", -1, 0, 2 * period, bridge::State::kFault},
      {"setpoint stream stops", "", kFaultAtMs, 0, stale_budget, bridge::State::kActive},
      {"stuck encoder (moving)", "1000 stuck bthigh", -1, kSineAmp, stuck_budget,
       bridge::State::kFault},
      {"noisy encoder 0.02 rad", "1000 noise bthigh std=0.02", -1, kSineAmp, noise_budget,
       bridge::State::kFault},
      {"noisy encoder (static)", "1000 noise bthigh std=0.02", -1, 0, noise_budget,
       bridge::State::kFault},
  };
  std::printf("%-24s %-34s %10s %10s %-9s %s\n", "fault", "line", "safe_ms", "budget_ms", "final",
              "wire");
  for (const Case& c : cases) {
    const Outcome o = run(c.fault, kFaultAtMs + 300, c.stale_at_ms, "bthigh", 0.15f, c.sine_amp);
    std::printf("%-24s %-34s %10.1f %10.1f %-9s %s\n", c.name, c.fault, o.safe_ms, c.budget_ms,
                bridge::state_name(o.final_state), o.damping_on_wire ? "damping" : "-");
    EXPECT_GE(o.safe_ms, 0) << c.name << ": never reached the safe state";
    EXPECT_LE(o.safe_ms, c.budget_ms) << c.name;
    EXPECT_EQ(o.final_state, c.final_state) << c.name;
    EXPECT_EQ(o.violations, 0u) << c.name;
  }
  // Faults the bridge has no detector for: measured and reported, never an out-of-limit command.
  // A stuck encoder on a joint holding still is not observable (the motor keeps the torque it
  // had): no promise, but it must not cause an out-of-limit command either.
  for (const char* f : {"1000 stuck bthigh", "1000 drop bthigh p=0.3", "1000 error-passive bus0"}) {
    const Outcome o = run(f, kFaultAtMs + 300);
    std::printf("%-24s %-34s %10.1f %10s %-9s %s\n", "(no promise)", f, o.safe_ms, "-",
                bridge::state_name(o.final_state), o.damping_on_wire ? "damping" : "-");
    EXPECT_EQ(o.violations, 0u) << f;
  }
}

}  // namespace
}  // namespace dodont::simbus
