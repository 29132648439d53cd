// Command bridge over the in-process bus with ideal MIT motors and a test-driven clock: enable
// sequence, INACTIVE write, limits, watchdogs, bus faults, ENOBUFS and the e-stop.
#include "bridge/bridge.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "can/inproc_bus.h"
#include "emulator/ideal_motors.h"

namespace dodont::bridge {
namespace {

using emulator::IdealMotor;
using emulator::IdealMotors;

constexpr int64_t kMs = 1000000;

profile::RobotProfile make_profile() {
  profile::RobotProfile p;
  p.name = "test";
  p.bus_count = 2;
  p.motor_count = 4;
  const char* names[4] = {"a_hip", "a_knee", "b_hip", "b_knee"};
  for (int i = 0; i < 4; ++i) {
    profile::MotorProfile& m = p.motors[i];
    std::snprintf(m.joint, sizeof m.joint, "%s", names[i]);
    m.bus = static_cast<uint8_t>(i / 2);
    m.can_id = static_cast<uint8_t>(1 + i % 2);
    m.position_min_rad = -1.0f;
    m.position_max_rad = 1.0f;
    m.torque_limit_nm = 10.0f;
    m.default_kp = 20.0f;
    m.default_kd = 0.5f;
    m.damping_kd = 1.0f;
  }
  p.motors[1].direction = -1;
  p.motors[1].offset_rad = 0.25f;
  // The ideal motors have no dynamics (a commanded move never moves them): the encoder checks
  // would rightly call them stuck. They are tested against the simbus's physics instead
  // (tests/simbus/bridge_closed_loop_test.cc).
  p.encoder.stuck_replies = 0;
  p.encoder.implausible_count = 0;
  return p;
}

struct WireFrame {
  int bus;
  can::CanFrame frame;
};

struct Rig {
  profile::RobotProfile prof = make_profile();
  can::InprocBus bus[2] = {can::InprocBus("inproc0"), can::InprocBus("inproc1")};
  can::InprocPort* host[2];
  can::InprocPort* motor_port[2];
  std::unique_ptr<IdealMotors> motors[2];
  Bridge br;
  int64_t t = 1000 * kMs;
  std::vector<WireFrame> wire;  // every frame the bridge put on a bus

  // The body-state node (with_body): six fields on bus 0, ids 0x100/0x101, 500 Hz, 6 ms timeout;
  // node_auto sends one good sample (counter + 1) at the start of every cycle.
  can::InprocPort* node = nullptr;
  bool node_auto = false;
  uint8_t node_counter = 0;

  explicit Rig(float enable_tolerance_rad = 0.03f, bool with_body = false) {
    prof.enable_tolerance_rad = enable_tolerance_rad;
    if (with_body) {
      profile::BodyStateNode& n = prof.body;
      n.present = true;
      n.bus = 0;
      n.layout.base_id = 0x100;
      n.layout.data_id = 0x0D00;
      n.layout.field_count = 6;
      n.rate_hz = 500;
      n.timeout_ns = 6 * kMs;
      n.max_delta_counter = 2;
      for (int f = 0; f < 6; ++f) {
        std::snprintf(n.fields[f].name, sizeof n.fields[f].name, "q:root%d", f);
        std::snprintf(n.fields[f].unit, sizeof n.fields[f].unit, "m");
        n.fields[f].range = 10;
      }
      node = bus[0].add_port("node");
    }
    for (int b = 0; b < 2; ++b) {
      host[b] = bus[b].add_port("host");
      motor_port[b] = bus[b].add_port("motors");
      std::vector<IdealMotor> ms(2);
      ms[0].firmware.config().can_id = 1;
      ms[1].firmware.config().can_id = 2;
      motors[b] = std::make_unique<IdealMotors>(motor_port[b], ms);
      bus[b].set_tap([this, b](const can::CanFrame& f, const char* sender) {
        if (std::string(sender) == "host") wire.push_back({b, f});
      });
    }
    can::CanTransport* tr[2] = {host[0], host[1]};
    std::string error;
    EXPECT_TRUE(br.configure(prof, tr, &error)) << error;
  }
  IdealMotor& motor(int i) { return motors[i / 2]->motor(static_cast<size_t>(i % 2)); }
  bool motor_mode(int i) { return motor(i).firmware.mode() == emulator::Mode::kMotor; }
  body_state::Sample body_sample(uint8_t counter) const {
    body_state::Sample smp;
    smp.counter = counter;
    for (int f = 0; f < 6; ++f) smp.value[f] = static_cast<int16_t>(100 * f + counter);
    return smp;
  }
  // Sends both frames of a sample through the node port (edit may change them first).
  void send_body(const body_state::Sample& smp,
                 const std::function<void(can::CanFrame*)>& edit = {}) {
    can::CanFrame f[2];
    ASSERT_EQ(body_state::pack(prof.body.layout, smp, f), 2);
    if (edit) edit(f);
    bus[0].set_time_ns(t);
    for (auto& fr : f) {
      if (fr.len != 0xFF) node->send(fr);  // len 0xFF: the test dropped that frame
    }
  }
  void cycle() {
    for (auto& b : bus) b.set_time_ns(t);
    if (node_auto) {
      node_counter = static_cast<uint8_t>((node_counter + 1) % 15);
      send_body(body_sample(node_counter));
    }
    br.read(t);
    br.write(t);
    for (auto& m : motors) m->service(t);
    t += prof.timing.period_ns;
  }
  void run_ms(int64_t ms) {
    const int64_t end = t + ms * kMs;
    while (t < end) cycle();
  }
  bool enable() {
    br.activate(t);
    for (int k = 0; k < 20; ++k) {
      cycle();
      if (br.state() == State::kActive) return true;
    }
    return false;
  }
  // Commands (not special frames) sent to motor i since wire index `from`.
  std::vector<mit::Command> commands_to(int i, size_t from = 0) {
    std::vector<mit::Command> out;
    const auto& m = prof.motors[i];
    for (size_t k = from; k < wire.size(); ++k) {
      const auto& w = wire[k];
      if (w.bus != m.bus || w.frame.raw_id() != m.can_id) continue;
      if (mit::classify_frame(w.frame.data, w.frame.len) != mit::FrameKind::kCommand) continue;
      out.push_back(mit::dequantize(m.ranges, mit::unpack_command(w.frame.data)));
    }
    return out;
  }
  int specials_to(int i, mit::FrameKind kind, size_t from = 0) {
    int n = 0;
    const auto& m = prof.motors[i];
    for (size_t k = from; k < wire.size(); ++k) {
      const auto& w = wire[k];
      if (w.bus == m.bus && w.frame.raw_id() == m.can_id &&
          mit::classify_frame(w.frame.data, w.frame.len) == kind) {
        ++n;
      }
    }
    return n;
  }
  bool has_event(EventKind k) {
    Event e;
    bool found = false;
    while (br.pop_event(&e)) found = found || e.kind == k;
    return found;
  }
};

bool zero_gain(const mit::Command& c) {
  return c.kp == 0.0f && c.kd == 0.0f && std::fabs(c.t) < 0.01f;
}

TEST(Bridge, ConfigureRejectsWrongBusCount) {
  Bridge br;
  can::InprocBus bus;
  can::CanTransport* one[1] = {bus.add_port("host")};
  std::string error;
  EXPECT_FALSE(br.configure(make_profile(), one, &error));
  EXPECT_NE(error.find("needs 2 CAN interface(s), got 1"), std::string::npos) << error;
  EXPECT_EQ(br.state(), State::kUnconfigured);
}

TEST(Bridge, InactiveWriteCannotMoveAJoint) {
  Rig r;
  ASSERT_EQ(r.br.state(), State::kInactive);
  const JointCommand strong{0.9f, 10.0f, 500.0f, 5.0f, 10.0f};
  for (int k = 0; k < 200; ++k) {
    for (int i = 0; i < 4; ++i) EXPECT_FALSE(r.br.set_setpoint(i, strong, r.t));
    r.cycle();
  }
  EXPECT_EQ(r.br.state(), State::kInactive);
  EXPECT_EQ(r.br.counters().setpoints_ignored, 800u);
  for (int i = 0; i < 4; ++i) {
    const auto cmds = r.commands_to(i);
    EXPECT_EQ(cmds.size(), 200u);  // polled once per cycle for feedback
    for (const auto& c : cmds) ASSERT_TRUE(zero_gain(c));
    EXPECT_EQ(r.specials_to(i, mit::FrameKind::kEnterMotorMode), 0);
    EXPECT_FALSE(r.motor_mode(i));
    EXPECT_GT(r.br.motor(i).replies, 190u);  // feedback stays live while inactive
  }
}

TEST(Bridge, EnableSequenceZeroGainThenEnterThenRamp) {
  Rig r;
  r.motor(0).p = 0.3f;
  r.motor(1).p = -0.5f;  // joint = -1 * -0.5 + 0.25 = 0.75
  ASSERT_TRUE(r.enable());
  for (int i = 0; i < 4; ++i) {
    // The very first frame is a zero-gain command (kills the firmware's stored-command kick),
    // then enter-motor-mode, then zero gain until every reply has been checked.
    const auto& m = r.prof.motors[i];
    std::vector<mit::FrameKind> kinds;
    for (const auto& w : r.wire) {
      if (w.bus == m.bus && w.frame.raw_id() == m.can_id) {
        kinds.push_back(mit::classify_frame(w.frame.data, w.frame.len));
      }
    }
    ASSERT_GE(kinds.size(), 3u);
    EXPECT_EQ(kinds[0], mit::FrameKind::kCommand);
    EXPECT_EQ(kinds[1], mit::FrameKind::kEnterMotorMode);
    for (const auto& c : r.commands_to(i)) EXPECT_TRUE(zero_gain(c));
    EXPECT_EQ(r.motor(i).firmware.counters().menu_commands_with_gain, 0u);
    EXPECT_TRUE(r.motor_mode(i));
  }
  EXPECT_NEAR(r.br.motor(0).joint.q, 0.3f, 1e-3f);
  EXPECT_NEAR(r.br.motor(1).joint.q, 0.75f, 1e-3f);
}

TEST(Bridge, GainsRampWhileHolding) {
  Rig r;
  r.motor(0).p = 0.3f;
  ASSERT_TRUE(r.enable());
  const size_t mark = r.wire.size();
  for (int k = 0; k < 300; ++k) {  // 600 ms of fresh hold setpoints
    for (int i = 0; i < 4; ++i) {
      r.br.set_setpoint(i, {r.br.motor(i).joint.q, 0, 20.0f, 0.5f, 0}, r.t);
    }
    r.cycle();
  }
  const auto cmds = r.commands_to(0, mark);
  ASSERT_EQ(cmds.size(), 300u);
  EXPECT_LT(cmds.front().kp, 0.5f);        // first active command: ramp just started
  EXPECT_NEAR(cmds[125].kp, 10.0f, 0.5f);  // 250 ms: half way
  EXPECT_NEAR(cmds.back().kp, 20.0f, 0.15f);
  EXPECT_NEAR(cmds.back().p, 0.3f, 1e-3f);
  for (size_t k = 1; k < cmds.size(); ++k) EXPECT_GE(cmds[k].kp, cmds[k - 1].kp);
  EXPECT_EQ(r.br.counters().stale_trips, 0u);
}

TEST(Bridge, EnableFailsWhenAMotorDoesNotReply) {
  Rig r;
  r.motor(3).silent = true;
  r.br.activate(r.t);
  r.run_ms(400);
  EXPECT_EQ(r.br.state(), State::kInactive);
  EXPECT_TRUE(r.has_event(EventKind::kEnableFailedNoReply));
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(r.specials_to(i, mit::FrameKind::kExitMotorMode), Bridge::kExitFrames);
    for (const auto& c : r.commands_to(i)) EXPECT_EQ(c.kp, 0.0f);  // never a position gain
    EXPECT_FALSE(r.motor_mode(i));
  }
}

TEST(Bridge, EnableRefusedWhenAJointIsOutsideItsLimits) {
  Rig r;
  r.motor(2).p = 1.5f;  // limit is 1.0 rad
  r.br.activate(r.t);
  r.run_ms(300);
  EXPECT_EQ(r.br.state(), State::kInactive);
  EXPECT_TRUE(r.has_event(EventKind::kEnableFailedOutOfLimits));
  for (int i = 0; i < 4; ++i) {
    for (const auto& c : r.commands_to(i)) EXPECT_EQ(c.kp, 0.0f);
  }
}

// A joint resting at its hard stop just past the software limit (within the profile's
// enable_tolerance_rad, 0.03 rad by default) enables; its held pose is clamped inside the limits.
TEST(Bridge, EnableAcceptsAJointAtItsHardStopWithinTheTolerance) {
  Rig r;
  ASSERT_FLOAT_EQ(r.prof.enable_tolerance_rad, 0.03f);
  r.motor(2).p = 1.02f;  // b_hip: limit 1.0 rad
  r.motor(1).p = 1.27f;  // a_knee: direction -1, offset 0.25 -> joint -1.02, limit -1.0
  ASSERT_TRUE(r.enable());
  const size_t mark = r.wire.size();
  for (int k = 0; k < 50; ++k) {  // hold the measured pose, as dodont-bridge does
    for (int i = 0; i < 4; ++i) {
      r.br.set_setpoint(i, {r.br.motor(i).joint.q, 0, 20.0f, 0.5f, 0}, r.t);
    }
    r.cycle();
  }
  const auto hip = r.commands_to(2, mark);
  const auto knee = r.commands_to(1, mark);
  ASSERT_FALSE(hip.empty());
  ASSERT_FALSE(knee.empty());
  for (const auto& c : hip) EXPECT_LE(c.p, 1.0f + 1e-3f);    // joint = motor
  for (const auto& c : knee) EXPECT_LE(c.p, 1.25f + 1e-3f);  // joint -1.0 <-> motor 1.25
  EXPECT_GE(hip.back().p, 1.0f - 1e-3f);  // clamped to the limit, not moved elsewhere
  EXPECT_GT(r.br.motor(2).clamps, 0u);
  EXPECT_GT(hip.back().kp, 0.0f);

  Rig beyond;  // past the tolerance: refused as before
  beyond.motor(2).p = 1.04f;
  beyond.br.activate(beyond.t);
  beyond.run_ms(300);
  EXPECT_EQ(beyond.br.state(), State::kInactive);
  EXPECT_TRUE(beyond.has_event(EventKind::kEnableFailedOutOfLimits));

  Rig strict(0.0f);  // tolerance 0: exactly the limits
  strict.motor(2).p = 1.005f;
  strict.br.activate(strict.t);
  strict.run_ms(300);
  EXPECT_TRUE(strict.has_event(EventKind::kEnableFailedOutOfLimits));
}

TEST(Bridge, EnableRefusedOnMotorErrorCode) {
  Rig r;
  r.motor(1).firmware.set_error_code(1);  // over-temperature
  r.br.activate(r.t);
  r.run_ms(300);
  EXPECT_EQ(r.br.state(), State::kInactive);
  EXPECT_TRUE(r.has_event(EventKind::kEnableFailedMotorError));
}

TEST(Bridge, SixAndSevenByteRepliesAreAccepted) {
  Rig r;
  r.motor(0).firmware.config().reply_len = 6;
  r.motor(1).firmware.config().reply_len = 7;
  r.motor(0).p = 0.5f;
  ASSERT_TRUE(r.enable());
  EXPECT_NEAR(r.br.motor(0).joint.q, 0.5f, 1e-3f);
  EXPECT_EQ(r.br.motor(0).raw.len, 6);
  EXPECT_EQ(r.br.motor(1).raw.len, 7);
}

TEST(Bridge, ClampsEverySetpointToTheProfileAndCounts) {
  Rig r;
  ASSERT_TRUE(r.enable());
  const size_t mark = r.wire.size();
  for (int k = 0; k < 300; ++k) {  // past the ramp
    r.br.set_setpoint(0, {5.0f, 100.0f, 900.0f, 9.0f, -50.0f}, r.t);
    for (int i = 1; i < 4; ++i) r.br.set_setpoint(i, {0, 0, 20, 0.5f, 0}, r.t);
    r.cycle();
  }
  const auto cmds = r.commands_to(0, mark);
  ASSERT_FALSE(cmds.empty());
  for (const auto& c : cmds) {
    EXPECT_LE(c.p, 1.0f + 1e-3f);  // position limit, not P_MAX
    EXPECT_LE(c.v, 65.0f);
    EXPECT_LE(c.kp, 500.0f);
    EXPECT_GE(c.t, -10.0f - 0.01f);  // torque_limit_nm, not T_MAX
  }
  EXPECT_NEAR(cmds.back().p, 1.0f, 1e-3f);
  EXPECT_NEAR(cmds.back().t, -10.0f, 0.01f);
  EXPECT_EQ(r.br.motor(0).clamps, 300u);
  EXPECT_EQ(r.br.motor(1).clamps, 0u);
  EXPECT_EQ(r.br.counters().clamps, 300u);
  // Direction and offset: motor 1 joint 0 -> motor -(0 - 0.25) = 0.25.
  EXPECT_NEAR(r.commands_to(1, mark).back().p, 0.25f, 1e-3f);
}

TEST(Bridge, NonFiniteSetpointsAreRejectedNotSent) {
  Rig r;
  ASSERT_TRUE(r.enable());
  EXPECT_FALSE(r.br.set_setpoint(0, {NAN, 0, 20, 0.5f, 0}, r.t));
  EXPECT_FALSE(r.br.set_setpoint(0, {0, 0, INFINITY, 0.5f, 0}, r.t));
  EXPECT_FALSE(r.br.set_setpoint(7, {0, 0, 1, 0.5f, 0}, r.t));
  EXPECT_EQ(r.br.counters().setpoints_rejected, 3u);
}

TEST(Bridge, StaleSetpointDampsThenExits) {
  Rig r;
  ASSERT_TRUE(r.enable());
  const int64_t enabled_at = r.t;
  r.run_ms(4);  // within setpoint_timeout (6 ms): still holding
  EXPECT_FALSE(r.br.setpoint_stale());
  const size_t mark = r.wire.size();
  r.run_ms(10);
  EXPECT_TRUE(r.br.setpoint_stale());
  EXPECT_TRUE(r.has_event(EventKind::kSetpointStale));
  const auto cmds = r.commands_to(2, mark);
  ASSERT_FALSE(cmds.empty());
  EXPECT_EQ(cmds.back().kp, 0.0f);
  EXPECT_NEAR(cmds.back().kd, 1.0f, 0.01f);  // damping_kd
  EXPECT_NEAR(cmds.back().v, 0.0f, 0.04f);
  EXPECT_EQ(r.br.state(), State::kActive);
  // After setpoint_exit (500 ms) of damping: damp_before_exit, then exit motor mode.
  r.run_ms(700);
  EXPECT_EQ(r.br.state(), State::kInactive);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(r.specials_to(i, mit::FrameKind::kExitMotorMode), 3);
    EXPECT_FALSE(r.motor_mode(i));
  }
  EXPECT_GT(r.t - enabled_at, 500 * kMs);
}

TEST(Bridge, FreshSetpointLeavesDampingWithARamp) {
  Rig r;
  ASSERT_TRUE(r.enable());
  r.run_ms(20);
  ASSERT_TRUE(r.br.setpoint_stale());
  const size_t mark = r.wire.size();
  for (int k = 0; k < 10; ++k) {
    for (int i = 0; i < 4; ++i) r.br.set_setpoint(i, {0, 0, 20, 0.5f, 0}, r.t);
    r.cycle();
  }
  EXPECT_FALSE(r.br.setpoint_stale());
  EXPECT_TRUE(r.has_event(EventKind::kSetpointResumed));
  const auto cmds = r.commands_to(0, mark);
  EXPECT_LT(cmds.back().kp, 1.0f);  // ramping again from zero, not a jump to 20
  EXPECT_GT(cmds.back().kp, 0.0f);
}

TEST(Bridge, WatchdogsUseTimeNotLoopTicks) {
  Rig r;
  ASSERT_TRUE(r.enable());
  // Many reads at one instant: no time passes, nothing trips.
  for (int k = 0; k < 1000; ++k) r.br.read(r.t);
  EXPECT_FALSE(r.br.setpoint_stale());
  EXPECT_EQ(r.br.bus(0).mode, BusMode::kNormal);
  // One read 7 ms later trips both the setpoint and the reply watchdog at once.
  r.br.read(r.t + 7 * kMs);
  EXPECT_TRUE(r.br.setpoint_stale());
  EXPECT_EQ(r.br.bus(0).mode, BusMode::kDamping);
  EXPECT_EQ(r.br.bus(1).mode, BusMode::kDamping);
}

TEST(Bridge, SilentMotorDampsItsBusThenStopsIt) {
  Rig r;
  ASSERT_TRUE(r.enable());
  r.motor(1).silent = true;  // bus 0, id 2
  const size_t mark = r.wire.size();
  for (int k = 0; k < 5; ++k) {  // 10 ms of fresh setpoints
    for (int i = 0; i < 4; ++i) r.br.set_setpoint(i, {0, 0, 20, 0.5f, 0}, r.t);
    r.cycle();
  }
  EXPECT_EQ(r.br.bus(0).mode, BusMode::kDamping);
  EXPECT_EQ(r.br.bus(1).mode, BusMode::kNormal);  // the other bus keeps its setpoints
  EXPECT_EQ(r.commands_to(0, mark).back().kp, 0.0f);
  EXPECT_GT(r.commands_to(2, mark).back().kp, 0.0f);
  EXPECT_EQ(r.br.motor(1).reply_timeouts, 1u);
  // Silent past bus_lost (100 ms): bus 0 stops, the bridge faults and disables bus 1.
  for (int k = 0; k < 100; ++k) {
    for (int i = 0; i < 4; ++i) r.br.set_setpoint(i, {0, 0, 20, 0.5f, 0}, r.t);
    r.cycle();
  }
  r.run_ms(200);
  EXPECT_EQ(r.br.state(), State::kFault);
  EXPECT_EQ(r.br.bus(0).mode, BusMode::kStopped);
  EXPECT_EQ(r.specials_to(2, mit::FrameKind::kExitMotorMode), 3);
  EXPECT_EQ(r.specials_to(0, mit::FrameKind::kExitMotorMode), 0);  // stopped bus: silence
  const size_t quiet = r.wire.size();
  r.run_ms(50);
  EXPECT_EQ(r.wire.size(), quiet);                // a faulted bridge sends nothing
  EXPECT_EQ(r.br.activate(r.t), Status::kError);  // needs re-arm first
  EXPECT_EQ(r.br.rearm(r.t), Status::kOk);
  EXPECT_EQ(r.br.state(), State::kInactive);
}

TEST(Bridge, BusOffStopsAndNeedsRestartBeforeRearm) {
  Rig r;
  ASSERT_TRUE(r.enable());
  const uint8_t data[8] = {};
  r.bus[1].inject_error_frame(0x40 /* CAN_ERR_BUSOFF */, data);
  r.run_ms(300);
  EXPECT_EQ(r.br.state(), State::kFault);
  EXPECT_TRUE(r.br.bus(1).bus_off);
  EXPECT_EQ(r.br.bus(1).mode, BusMode::kStopped);
  EXPECT_EQ(r.specials_to(2, mit::FrameKind::kExitMotorMode), 0);
  EXPECT_EQ(r.specials_to(0, mit::FrameKind::kExitMotorMode), 3);
  EXPECT_EQ(r.br.rearm(r.t), Status::kError);
  EXPECT_TRUE(r.has_event(EventKind::kRearmRefused));
  r.bus[1].inject_error_frame(0x100 /* CAN_ERR_RESTARTED */, data);
  r.cycle();
  EXPECT_FALSE(r.br.bus(1).bus_off);
  EXPECT_EQ(r.br.state(), State::kFault);  // no automatic re-enable
  EXPECT_EQ(r.br.rearm(r.t), Status::kOk);
  ASSERT_TRUE(r.enable());
}

TEST(Bridge, ErrorPassiveIsReportedNotFatal) {
  Rig r;
  ASSERT_TRUE(r.enable());
  const uint8_t data[8] = {0, 0x20 /* TX passive */, 0, 0, 0, 0, 140, 0};
  r.bus[0].inject_error_frame(0x04 | 0x200, data);
  r.cycle();
  EXPECT_TRUE(r.br.bus(0).error_passive);
  EXPECT_TRUE(r.has_event(EventKind::kErrorPassive));
  EXPECT_EQ(r.br.state(), State::kActive);
}

TEST(Bridge, PersistentEnobufsStopsTheBus) {
  Rig r;
  ASSERT_TRUE(r.enable());
  // A few drops: counted, no fault.
  r.host[0]->drop_next_sends(2);
  r.run_ms(4);
  EXPECT_EQ(r.br.bus(0).dropped, 2u);
  EXPECT_EQ(r.br.state(), State::kActive);
  // Drops for enobufs_fault_cycles (10) consecutive cycles: fault.
  r.host[0]->drop_next_sends(1000000);
  for (int k = 0; k < 9; ++k) {
    for (int i = 0; i < 4; ++i) r.br.set_setpoint(i, {0, 0, 20, 0.5f, 0}, r.t);
    r.cycle();
  }
  EXPECT_NE(r.br.state(), State::kFault);
  // The motors heard nothing, so their replies stopped too: the reply watchdog damps the bus.
  EXPECT_EQ(r.br.bus(0).mode, BusMode::kDamping);
  r.cycle();
  EXPECT_EQ(r.br.bus(0).mode, BusMode::kStopped);
  EXPECT_TRUE(r.has_event(EventKind::kDropFault));
  r.run_ms(300);
  EXPECT_EQ(r.br.state(), State::kFault);
  EXPECT_EQ(r.br.bus(0).dropped, 2u + 20u);  // 2 motors x 10 cycles, never resent
}

TEST(Bridge, EstopDampsThenExitsAndLatches) {
  Rig r;
  ASSERT_TRUE(r.enable());
  const size_t mark = r.wire.size();
  r.br.estop(r.t);
  r.run_ms(90);
  for (int i = 0; i < 4; ++i) {
    const auto cmds = r.commands_to(i, mark);
    ASSERT_FALSE(cmds.empty());
    for (const auto& c : cmds) {
      EXPECT_EQ(c.kp, 0.0f);
      EXPECT_NEAR(c.kd, 1.0f, 0.01f);
    }
    EXPECT_EQ(r.specials_to(i, mit::FrameKind::kExitMotorMode, mark), 0);
  }
  r.run_ms(30);
  EXPECT_EQ(r.br.state(), State::kEstop);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(r.specials_to(i, mit::FrameKind::kExitMotorMode, mark), 3);
    EXPECT_FALSE(r.motor_mode(i));
  }
  const size_t quiet = r.wire.size();
  EXPECT_EQ(r.br.activate(r.t), Status::kError);
  EXPECT_EQ(r.br.rearm(r.t), Status::kError);
  EXPECT_FALSE(r.br.set_setpoint(0, {0, 0, 20, 0.5f, 0}, r.t));
  r.run_ms(50);
  EXPECT_EQ(r.wire.size(), quiet);
}

TEST(Bridge, BadRepliesAreCountedAndIgnored) {
  Rig r;
  r.cycle();
  r.br.read(r.t);  // take the poll replies first
  const uint64_t before = r.br.motor(0).replies;
  can::CanFrame f;
  f.id = 0;   // host id
  f.len = 5;  // too short
  r.motor_port[0]->send(f);
  f.len = 8;
  f.data[0] = 9;  // no motor 9 on this bus
  r.motor_port[0]->send(f);
  can::CanFrame fd = f;
  fd.fd = true;
  fd.len = 12;
  r.motor_port[0]->send(fd);
  can::CanFrame other;
  other.id = 0x123;
  other.len = 2;
  r.motor_port[0]->send(other);
  r.br.read(r.t);
  EXPECT_EQ(r.br.bus(0).malformed, 2u);
  EXPECT_EQ(r.br.bus(0).unknown_ids, 2u);
  EXPECT_EQ(r.br.motor(0).replies, before);
}

TEST(Bridge, SaturatedPositionIsNotFeedback) {
  Rig r;
  r.motor(0).p = 20.0f;  // beyond P_MAX: the field saturates at 0xFFFF
  r.br.activate(r.t);
  r.run_ms(300);
  EXPECT_GT(r.br.motor(0).saturated, 0u);
  EXPECT_FALSE(r.br.motor(0).position_valid);
  EXPECT_EQ(r.br.state(), State::kInactive);  // enable refused
}

TEST(Bridge, ZeroOnlyWhileInactiveThenQuiet) {
  Rig r;
  ASSERT_EQ(r.br.zero(-1, r.t), Status::kOk);
  r.cycle();
  for (int i = 0; i < 4; ++i) EXPECT_EQ(r.motor(i).firmware.counters().zeros, 1u);
  EXPECT_EQ(r.br.activate(r.t), Status::kError);  // motors are writing flash
  r.run_ms(1600);
  ASSERT_TRUE(r.enable());
  EXPECT_EQ(r.br.zero(0, r.t), Status::kError);  // never while enabled
  r.run_ms(100);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(r.motor(i).firmware.counters().zeros, 1u);
}

}  // namespace
}  // namespace dodont::bridge

namespace dodont::bridge {
namespace {

// The centre of a raw field's quantisation cell: a float the float path quantises back to u.
float cell_centre(uint32_t u, float lo, float hi, int bits) {
  return lo + (static_cast<float>(u) + 0.5f) * (hi - lo) / static_cast<float>((1u << bits) - 1);
}

JointCommand as_joint(const profile::MotorProfile& m, const mit::CommandRaw& c) {
  const mit::Ranges& r = m.ranges;
  const JointState js = to_joint(m, cell_centre(c.p, -r.p_max, r.p_max, mit::kPositionBits),
                                 cell_centre(c.v, -r.v_max, r.v_max, mit::kVelocityBits),
                                 cell_centre(c.t, -r.t_max, r.t_max, mit::kTorqueBits));
  return {js.q, js.qd, cell_centre(c.kp, 0, r.kp_max, mit::kGainBits),
          cell_centre(c.kd, 0, r.kd_max, mit::kGainBits), js.tau};
}

// Raw command frames (payload bytes) to motor i since wire index `from`.
std::vector<std::vector<uint8_t>> raw_frames(const Rig& r, int i, size_t from) {
  std::vector<std::vector<uint8_t>> out;
  const auto& m = r.prof.motors[i];
  for (size_t k = from; k < r.wire.size(); ++k) {
    const auto& w = r.wire[k];
    if (w.bus != m.bus || w.frame.raw_id() != m.can_id) continue;
    if (mit::classify_frame(w.frame.data, w.frame.len) != mit::FrameKind::kCommand) continue;
    out.emplace_back(w.frame.data, w.frame.data + 8);
  }
  return out;
}

TEST(BridgeRaw, RawAndFloatPathsSendIdenticalFrames) {
  Rig raw_rig, float_rig;
  ASSERT_TRUE(raw_rig.enable());
  ASSERT_TRUE(float_rig.enable());
  const size_t m_raw = raw_rig.wire.size(), m_float = float_rig.wire.size();
  for (int k = 0; k < 300; ++k) {  // past the 500 ms ramp
    for (int i = 0; i < 4; ++i) {
      const RawLimits l = raw_limits(raw_rig.prof.motors[i]);
      const mit::CommandRaw c{static_cast<uint16_t>(l.p_lo + (l.p_hi - l.p_lo) * (k % 7) / 7),
                              static_cast<uint16_t>(1900 + k), 82, 1000,
                              static_cast<uint16_t>(l.t_lo + 10 + k)};
      EXPECT_TRUE(raw_rig.br.set_setpoint_raw(i, c, raw_rig.t));
      EXPECT_TRUE(float_rig.br.set_setpoint(i, as_joint(float_rig.prof.motors[i], c), float_rig.t));
    }
    raw_rig.cycle();
    float_rig.cycle();
  }
  for (int i = 0; i < 4; ++i) {
    const auto a = raw_frames(raw_rig, i, m_raw), b = raw_frames(float_rig, i, m_float);
    ASSERT_EQ(a.size(), 300u);
    ASSERT_EQ(b.size(), 300u);
    for (size_t k = 260; k < 300; ++k) EXPECT_EQ(a[k], b[k]) << "motor " << i << " frame " << k;
  }
  EXPECT_EQ(raw_rig.br.counters().clamps, 0u);
  EXPECT_EQ(float_rig.br.counters().clamps, 0u);
}

// Feed-forward torque ramps with the gains (a torque-mode policy sends kp = kd = 0), on both paths.
TEST(BridgeRaw, TorqueRampsFromZeroAfterEnabling) {
  Rig raw_rig, float_rig;
  ASSERT_TRUE(raw_rig.enable());
  ASSERT_TRUE(float_rig.enable());
  const size_t m_raw = raw_rig.wire.size(), m_float = float_rig.wire.size();
  const RawLimits l = raw_limits(raw_rig.prof.motors[0]);
  const mit::CommandRaw c{32768, 2047, 0, 0, l.t_hi};  // +torque_limit_nm (10 N m), no gains
  for (int k = 0; k < 300; ++k) {
    raw_rig.br.set_setpoint_raw(0, c, raw_rig.t);
    float_rig.br.set_setpoint(0, {0, 0, 0, 0, 8.0f}, float_rig.t);
    raw_rig.cycle();
    float_rig.cycle();
  }
  const auto raw = raw_rig.commands_to(0, m_raw), flt = float_rig.commands_to(0, m_float);
  ASSERT_EQ(raw.size(), 300u);
  ASSERT_EQ(flt.size(), 300u);
  const float t_hi = mit::dequantize(raw_rig.prof.motors[0].ranges, c).t;
  EXPECT_LT(std::fabs(raw.front().t), 0.2f);   // first active command: ~0
  EXPECT_NEAR(raw[125].t, 0.5f * t_hi, 0.2f);  // 250 ms of 500: half
  EXPECT_NEAR(raw.back().t, t_hi, 0.05f);      // ramp done
  EXPECT_LT(std::fabs(flt.front().t), 0.2f);
  EXPECT_NEAR(flt[125].t, 4.0f, 0.2f);
  EXPECT_NEAR(flt.back().t, 8.0f, 0.05f);
  for (size_t k = 1; k < raw.size(); ++k) {
    EXPECT_GE(raw[k].t, raw[k - 1].t);
    EXPECT_GE(flt[k].t, flt[k - 1].t);
  }
}

TEST(BridgeRaw, OutOfRangeRawCodesAreClampedToTheLimitCodes) {
  Rig r;
  ASSERT_TRUE(r.enable());
  const size_t mark = r.wire.size();
  for (int k = 0; k < 300; ++k) {
    r.br.set_setpoint_raw(0, {0xFFFE, 0xFFF, 0xFFF, 0xFFF, 0}, r.t);  // p far past +1 rad, t min
    for (int i = 1; i < 4; ++i)
      r.br.set_setpoint_raw(i,
                            r.br.raw_limit(i).p_lo == 0
                                ? mit::CommandRaw{}
                                : mit::CommandRaw{r.br.raw_limit(i).p_lo, 2047, 0, 0, 2047},
                            r.t);
    r.cycle();
  }
  const RawLimits l = r.br.raw_limit(0);
  const auto cmds = r.commands_to(0, mark);
  ASSERT_EQ(cmds.size(), 300u);
  for (const auto& c : cmds) {
    EXPECT_LE(c.p, 1.0f);    // the joint limit, not P_MAX
    EXPECT_GE(c.t, -10.0f);  // torque_limit_nm, not T_MAX
  }
  const mit::CommandRaw last = mit::unpack_command(raw_frames(r, 0, mark).back().data());
  EXPECT_EQ(last.p, l.p_hi);
  EXPECT_EQ(last.t, l.t_lo);
  EXPECT_EQ(last.kp, l.kp_hi);
  EXPECT_NEAR(cmds.back().p, 1.0f, 1e-3f);
  EXPECT_EQ(r.br.motor(0).clamps, 300u);  // p and t every cycle
  // Motor 1 (direction -1, offset 0.25): joint [-1, 1] is motor [-0.75, 1.25].
  const RawLimits l1 = r.br.raw_limit(1);
  const mit::Ranges& r1 = r.prof.motors[1].ranges;
  EXPECT_GE(mit::uint_to_float(l1.p_lo, -r1.p_max, r1.p_max, 16), -0.75f);
  EXPECT_LE(mit::uint_to_float(l1.p_hi, -r1.p_max, r1.p_max, 16), 1.25f);
  EXPECT_NEAR(mit::uint_to_float(l1.p_hi, -r1.p_max, r1.p_max, 16), 1.25f, 0.001f);
}

TEST(BridgeRaw, InactiveRawWriteCannotMoveAJoint) {
  Rig r;
  const mit::CommandRaw strong{60000, 3000, 4095, 4095, 3000};
  for (int k = 0; k < 100; ++k) {
    for (int i = 0; i < 4; ++i) EXPECT_FALSE(r.br.set_setpoint_raw(i, strong, r.t));
    r.cycle();
  }
  EXPECT_EQ(r.br.state(), State::kInactive);
  EXPECT_EQ(r.br.counters().setpoints_ignored, 400u);
  EXPECT_FALSE(r.br.set_setpoint_raw(7, strong, r.t));  // bad index: rejected
  EXPECT_EQ(r.br.counters().setpoints_rejected, 1u);
  for (int i = 0; i < 4; ++i) {
    for (const auto& c : r.commands_to(i)) ASSERT_TRUE(zero_gain(c));
    EXPECT_FALSE(r.motor_mode(i));
  }
}

// ---- body state (models/BODY_STATE.md §7) ----

// True when the last command of every motor since wire index `from` is damping.
bool all_damping(Rig& r, size_t from) {
  for (int i = 0; i < 4; ++i) {
    const auto cmds = r.commands_to(i, from);
    if (cmds.empty()) return false;
    const mit::Command& c = cmds.back();
    if (c.kp != 0.0f || std::fabs(c.kd - r.prof.motors[i].damping_kd) > 0.01f) return false;
  }
  return true;
}

void hold(Rig& r) {
  for (int i = 0; i < 4; ++i) r.br.set_setpoint(i, {0, 0, 20, 0.5f, 0}, r.t);
}

TEST(BridgeBody, EnableWaitsForAUsableSample) {
  Rig r(0.03f, true);
  ASSERT_TRUE(r.br.set_body_required(true));
  r.br.activate(r.t);
  r.run_ms(120);  // past enable_reply_timeout (100 ms) with no body frame
  EXPECT_NE(r.br.state(), State::kActive);
  EXPECT_TRUE(r.has_event(EventKind::kEnableFailedNoBodyState));
  r.run_ms(200);
  ASSERT_EQ(r.br.state(), State::kInactive);
  r.node_auto = true;
  EXPECT_TRUE(r.enable());
  EXPECT_EQ(r.br.body().health(r.t), body_state::Fault::kNone);
  // Without a body node nothing can be required.
  Rig plain;
  EXPECT_FALSE(plain.br.set_body_required(true));
}

// Every fault class damps every motor within the bound of a silent motor (reply_timeout_us),
// is counted once as a trip, reported as an event, and stays until the next enable.
TEST(BridgeBody, EveryFaultDampsWithinTheSilentMotorBound) {
  struct Case {
    const char* name;
    std::function<void(Rig&)> inject;  // replaces the cycle's good sample
    EventKind event;
    std::function<uint64_t(const body_state::ReceiverCounters&)> count;
  };
  using C = body_state::ReceiverCounters;
  const auto recrc = [](can::CanFrame* f, int k) {
    f[k].data[0] = body_state::crc8_p01(static_cast<uint16_t>(0x0D00 + k), &f[k].data[1], 7);
  };
  const std::vector<Case> cases = {
      {"silence", [](Rig& r) { r.node_auto = false; }, EventKind::kBodyStale,
       [](const C& c) { return c.samples > 0 ? uint64_t{1} : 0; }},
      {"repeated",
       [](Rig& r) {
         r.node_auto = false;
         r.send_body(r.body_sample(r.node_counter));  // the last counter again
       },
       EventKind::kBodyFault, [](const C& c) { return c.repeated; }},
      {"out of order",
       [](Rig& r) {
         r.node_auto = false;
         r.node_counter = static_cast<uint8_t>((r.node_counter + 4) % 15);  // 3 samples skipped
         r.send_body(r.body_sample(r.node_counter));
       },
       EventKind::kBodyFault, [](const C& c) { return c.out_of_order; }},
      {"backwards",
       [](Rig& r) {
         r.node_auto = false;
         r.send_body(r.body_sample(static_cast<uint8_t>((r.node_counter + 14) % 15)));
       },
       EventKind::kBodyFault, [](const C& c) { return c.out_of_order; }},
      {"torn",
       [&](Rig& r) {
         r.node_auto = false;
         const uint8_t c = static_cast<uint8_t>((r.node_counter + 1) % 15);
         r.send_body(r.body_sample(c), [&](can::CanFrame* f) {
           f[1].data[1] = static_cast<uint8_t>(0x10 | ((c + 1) % 15));  // frame 1 of the next
           recrc(f, 1);
         });
       },
       EventKind::kBodyFault, [](const C& c) { return c.torn; }},
      {"crc",
       [](Rig& r) {
         r.node_auto = false;
         r.send_body(r.body_sample(static_cast<uint8_t>((r.node_counter + 1) % 15)),
                     [](can::CanFrame* f) { f[1].data[5] ^= 0x04; });
       },
       EventKind::kBodyFault, [](const C& c) { return c.crc; }},
      {"length",
       [](Rig& r) {
         r.node_auto = false;
         r.send_body(r.body_sample(static_cast<uint8_t>((r.node_counter + 1) % 15)),
                     [](can::CanFrame* f) { f[0].len = 6; });
       },
       EventKind::kBodyFault, [](const C& c) { return c.length; }},
      {"counter 15",
       [&](Rig& r) {
         r.node_auto = false;
         r.send_body(r.body_sample(0), [&](can::CanFrame* f) {
           f[0].data[1] = 0x0F;
           recrc(f, 0);
         });
       },
       EventKind::kBodyFault, [](const C& c) { return c.counter; }},
      {"no estimate",
       [](Rig& r) {
         r.node_auto = false;
         body_state::Sample smp = r.body_sample(static_cast<uint8_t>((r.node_counter + 1) % 15));
         smp.value[4] = body_state::kInvalidValue;
         r.send_body(smp);
       },
       EventKind::kBodyFault, [](const C& c) { return c.no_estimate; }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Rig r(0.03f, true);
    ASSERT_TRUE(r.br.set_body_required(true));
    r.node_auto = true;
    ASSERT_TRUE(r.enable());
    for (int k = 0; k < 10; ++k) {
      hold(r);
      r.cycle();
    }
    ASSERT_FALSE(all_damping(r, r.wire.size() - 8));
    ASSERT_FALSE(r.has_event(EventKind::kBodyFault));
    const int64_t last_good = r.t - r.prof.timing.period_ns;  // the previous cycle's sample
    c.inject(r);
    // Cycle by cycle until every motor damps; setpoints stay fresh all along.
    int64_t damped_at = -1;
    for (int k = 0; k < 20 && damped_at < 0; ++k) {
      const size_t mark = r.wire.size();
      const int64_t now = r.t;
      hold(r);
      r.cycle();
      if (all_damping(r, mark)) damped_at = now;
    }
    ASSERT_GE(damped_at, 0);
    EXPECT_LE(damped_at - last_good, r.prof.timing.reply_timeout_ns + r.prof.timing.period_ns);
    EXPECT_TRUE(r.br.body_damping());
    EXPECT_EQ(r.br.counters().body_trips, 1u);
    EXPECT_TRUE(r.has_event(c.event));
    EXPECT_GE(c.count(r.br.body().counters()), 1u);
    EXPECT_EQ(r.br.state(), State::kActive);  // damping, not a fault: the motors stay enabled
    // Good samples again: still damping until the operator re-enables.
    r.node_auto = true;
    for (int k = 0; k < 10; ++k) {
      hold(r);
      r.cycle();
    }
    EXPECT_TRUE(all_damping(r, r.wire.size() - 8));
    EXPECT_EQ(r.br.counters().body_trips, 1u);
    r.br.deactivate(r.t);
    r.run_ms(150);
    ASSERT_EQ(r.br.state(), State::kInactive);
    ASSERT_TRUE(r.enable());
    for (int k = 0; k < 10; ++k) {
      hold(r);
      r.cycle();
    }
    EXPECT_FALSE(r.br.body_damping());
    EXPECT_FALSE(all_damping(r, r.wire.size() - 8));
  }
}

TEST(BridgeBody, NotRequiredMeansDecodedButNotEnforced) {
  Rig r(0.03f, true);
  r.node_auto = true;
  ASSERT_TRUE(r.enable());
  r.run_ms(20);
  r.node_auto = false;
  r.send_body(r.body_sample(r.node_counter));  // repeated
  for (int k = 0; k < 10; ++k) {
    hold(r);
    r.cycle();
  }
  EXPECT_FALSE(r.br.body_damping());
  EXPECT_FALSE(all_damping(r, r.wire.size() - 8));
  EXPECT_EQ(r.br.body().counters().repeated, 1u);
  EXPECT_EQ(r.br.body().health(r.t), body_state::Fault::kRepeated);
  EXPECT_GE(r.br.body().counters().samples, 10u);
  // The node's frames are not counted as unknown ids of bus 0.
  EXPECT_EQ(r.br.bus(0).unknown_ids, 0u);
}

TEST(BridgeBody, SocketOptionsPassTheNodesFrames) {
  Rig r(0.03f, true);
  const can::SocketCanOptions o = host_socket_options(r.prof);
  ASSERT_EQ(o.filters.size(), 3u);
  EXPECT_EQ(o.filters[1].id, 0x100u);
  EXPECT_EQ(o.filters[2].id, 0x101u);
  EXPECT_FALSE(o.fd_frames);
  r.prof.body.layout.transport = body_state::Transport::kFd;
  EXPECT_TRUE(host_socket_options(r.prof).fd_frames);
  EXPECT_EQ(host_socket_options(r.prof).filters.size(), 2u);
}

}  // namespace
}  // namespace dodont::bridge
