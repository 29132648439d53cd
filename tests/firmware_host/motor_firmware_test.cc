// The emulated MIT motor firmware (firmware_host/emulator/): one reply per frame, reply encoding
// and the error code, watchdog, enter / exit / set-zero, the kept command and the menu commands
// that would kick, the PD law; and the ideal motors on a transport: id filter, silent motors,
// the servo, a profile's motors. The simbus runs the same firmware behind MuJoCo
// (tests/simbus/), the bridge and runner tests against ideal motors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

#include "can/inproc_bus.h"
#include "emulator/ideal_motors.h"
#include "emulator/motor_firmware.h"

namespace dodont::emulator {
namespace {

constexpr int64_t kMs = 1000000;

// Packs a command with the given ranges (what a host sends).
void command_bytes(const mit::Ranges& r, const mit::Command& c, uint8_t out[8]) {
  ASSERT_TRUE(mit::pack_command(r, c, out));
}

FirmwareConfig config() {
  FirmwareConfig c;
  c.can_id = 3;
  c.ranges = {12.5f, 50.0f, 500.0f, 5.0f, 18.0f};
  return c;
}

TEST(MotorFirmware, RepliesOnceToEveryFrameKindInAnyMode) {
  MotorFirmware fw(config());
  can::CanFrame reply;
  uint8_t cmd[8];
  command_bytes(fw.config().ranges, {0.1f, 0, 5, 0.1f, 0}, cmd);
  const uint8_t short_frame[3] = {1, 2, 3};
  int64_t t = 10 * kMs;
  EXPECT_TRUE(fw.receive(cmd, 8, t, 0, 0, &reply));                        // menu: command
  EXPECT_TRUE(fw.receive(short_frame, 3, t, 0, 0, &reply));                // malformed
  EXPECT_TRUE(fw.receive(mit::kEnterMotorModeFrame, 8, t, 0, 0, &reply));  // enter
  EXPECT_TRUE(fw.receive(mit::kSetZeroFrame, 8, t, 0, 0, &reply));         // ignored in motor
  EXPECT_TRUE(fw.receive(cmd, 8, t, 0, 0, &reply));
  EXPECT_TRUE(fw.receive(mit::kExitMotorModeFrame, 8, t, 0, 0, &reply));
  EXPECT_EQ(fw.counters().replies, 6u);
  EXPECT_EQ(fw.counters().malformed, 1u);
  EXPECT_EQ(fw.counters().zeros_ignored, 1u);
  EXPECT_EQ(reply.id, mit::kHostId);
  EXPECT_EQ(reply.data[0], 3);
}

TEST(MotorFirmware, ReplyEncodesPositionVelocityTorqueAtEachLength) {
  for (const uint8_t len : {uint8_t{6}, uint8_t{7}, uint8_t{8}}) {
    FirmwareConfig c = config();
    c.reply_len = len;
    MotorFirmware fw(c);
    can::CanFrame reply;
    ASSERT_TRUE(fw.receive(mit::kEnterMotorModeFrame, 8, kMs, 1.0f, -2.0f, &reply));
    ASSERT_EQ(reply.len, len);
    mit::Reply r;
    ASSERT_TRUE(mit::unpack_reply(c.ranges, reply.data, reply.len, &r));
    EXPECT_EQ(r.motor_id, 3);
    EXPECT_NEAR(r.p, 1.0f, 4e-4f);
    EXPECT_NEAR(r.v, -2.0f, 0.03f);
    EXPECT_NEAR(r.t, 0.0f, 0.01f);
    // The facts' test vector (p 1, v -2, t 3, V +-65) has the same p field bits: 0x8A3C.
    EXPECT_EQ(reply.data[1], 0x8A);
    EXPECT_EQ(reply.data[2], 0x3C);
  }
}

TEST(MotorFirmware, PdLawWithClampAndFilteredFeedForward) {
  MotorFirmware fw(config());
  can::CanFrame reply;
  uint8_t cmd[8];
  fw.receive(mit::kEnterMotorModeFrame, 8, kMs, 0, 0, &reply);
  command_bytes(fw.config().ranges, {0.5f, 1.0f, 20.0f, 0.5f, 2.0f}, cmd);
  fw.receive(cmd, 8, kMs, 0, 0, &reply);
  const mit::Command c = fw.command();  // quantised values, as the firmware sees them
  // After many 25 us cycles the filtered t_ff has reached t_ff.
  const float tau = fw.torque(0.2f, -0.4f, 2 * kMs, 0.01);
  EXPECT_NEAR(tau, c.kp * (c.p - 0.2f) + c.kd * (c.v + 0.4f) + c.t, 1e-4f);
  // One cycle after a step in t_ff only 10 % of the step has passed the filter.
  command_bytes(fw.config().ranges, {0.0f, 0.0f, 0.0f, 0.0f, 10.0f}, cmd);
  fw.receive(cmd, 8, 3 * kMs, 0, 0, &reply);
  EXPECT_NEAR(fw.torque(0, 0, 3 * kMs, 25e-6), c.t + 0.1f * (fw.command().t - c.t), 0.01f);
  // Far from the target the torque saturates at t_max.
  command_bytes(fw.config().ranges, {10.0f, 0.0f, 500.0f, 0.0f, 0.0f}, cmd);
  fw.receive(cmd, 8, 4 * kMs, 0, 0, &reply);
  EXPECT_FLOAT_EQ(fw.torque(0, 0, 4 * kMs, 0.001), 18.0f);
  EXPECT_FLOAT_EQ(fw.torque(20.0f, 0, 4 * kMs, 0.001), -18.0f);
}

TEST(MotorFirmware, WatchdogZeroesTheCommandAfter25ms) {
  MotorFirmware fw(config());
  can::CanFrame reply;
  uint8_t cmd[8];
  fw.receive(mit::kEnterMotorModeFrame, 8, 0, 0, 0, &reply);
  command_bytes(fw.config().ranges, {0.5f, 0, 20.0f, 0.5f, 0}, cmd);
  fw.receive(cmd, 8, 10 * kMs, 0, 0, &reply);
  EXPECT_GT(fw.torque(0, 0, 34 * kMs, 0.001), 5.0f);  // 24 ms after the command
  EXPECT_EQ(fw.counters().watchdog_trips, 0u);
  // 26 ms: limp (only the t_ff filter's residue of the -0.004 Nm zero code), still in motor mode
  EXPECT_NEAR(fw.torque(0, 0, 36 * kMs, 0.001), 0.0f, 1e-3f);
  EXPECT_EQ(fw.counters().watchdog_trips, 1u);
  EXPECT_EQ(fw.mode(), Mode::kMotor);
  EXPECT_EQ(fw.command().kp, 0.0f);
  EXPECT_EQ(fw.command().kd, 0.0f);
  // A special frame does not feed the watchdog; a fresh setpoint does.
  fw.receive(cmd, 8, 40 * kMs, 0, 0, &reply);
  EXPECT_GT(fw.torque(0, 0, 41 * kMs, 0.001), 5.0f);
  fw.receive(mit::kEnterMotorModeFrame, 8, 60 * kMs, 0, 0, &reply);
  EXPECT_NEAR(fw.torque(0, 0, 66 * kMs, 0.001), 0.0f, 1e-3f);
  EXPECT_EQ(fw.counters().watchdog_trips, 2u);
}

TEST(MotorFirmware, CommandFromBeforeEnableIsAppliedOnEnter) {
  MotorFirmware fw(config());
  can::CanFrame reply;
  uint8_t cmd[8];
  command_bytes(fw.config().ranges, {1.0f, 0, 30.0f, 0, 0}, cmd);
  fw.receive(cmd, 8, kMs, 0, 0, &reply);
  EXPECT_EQ(fw.torque(0, 0, 2 * kMs, 0.001), 0.0f);  // menu mode: gate driver off
  fw.receive(mit::kEnterMotorModeFrame, 8, 3 * kMs, 0, 0, &reply);
  EXPECT_NEAR(fw.torque(0, 0, 4 * kMs, 0.001), 18.0f, 1e-4f);  // the kick: 30 Nm/rad, clamped
  // Exit zeroes the commands: entering again gives no torque.
  fw.receive(mit::kExitMotorModeFrame, 8, 5 * kMs, 0, 0, &reply);
  fw.receive(mit::kEnterMotorModeFrame, 8, 6 * kMs, 0, 0, &reply);
  EXPECT_EQ(fw.torque(0, 0, 7 * kMs, 0.001), 0.0f);
}

TEST(MotorFirmware, SetZeroOnlyInMenuModeThenSilentForASecond) {
  MotorFirmware fw(config());
  can::CanFrame reply;
  ASSERT_TRUE(fw.receive(mit::kSetZeroFrame, 8, kMs, 0.7f, 0, &reply));
  mit::Reply r;
  ASSERT_TRUE(mit::unpack_reply(fw.config().ranges, reply.data, reply.len, &r));
  EXPECT_NEAR(r.p, 0.0f, 4e-4f);  // the reply already reads the new zero
  EXPECT_FALSE(fw.receive(mit::kEnterMotorModeFrame, 8, 500 * kMs, 0.7f, 0, &reply));
  EXPECT_EQ(fw.counters().silenced, 1u);
  EXPECT_EQ(fw.mode(), Mode::kMenu);  // the lost frame was not acted on
  ASSERT_TRUE(fw.receive(mit::kEnterMotorModeFrame, 8, 1002 * kMs, 0.9f, 0, &reply));
  ASSERT_TRUE(mit::unpack_reply(fw.config().ranges, reply.data, reply.len, &r));
  EXPECT_NEAR(r.p, 0.2f, 4e-4f);
  // In motor mode set-zero is ignored (zero unchanged).
  fw.receive(mit::kSetZeroFrame, 8, 1003 * kMs, 0.9f, 0, &reply);
  EXPECT_FLOAT_EQ(fw.zero_offset(), 0.7f);
}

TEST(MotorFirmware, ErrorCodeMakesTheReplyEightBytes) {
  for (const uint8_t len : {uint8_t{6}, uint8_t{7}, uint8_t{8}}) {
    FirmwareConfig c = config();
    c.reply_len = len;
    MotorFirmware fw(c);
    can::CanFrame clean, faulted;
    ASSERT_TRUE(fw.receive(mit::kEnterMotorModeFrame, 8, kMs, 1.0f, -2.0f, &clean));
    fw.set_error_code(2);  // over-current
    ASSERT_TRUE(fw.receive(mit::kEnterMotorModeFrame, 8, kMs, 1.0f, -2.0f, &faulted));
    ASSERT_EQ(faulted.len, 8);
    EXPECT_EQ(faulted.data[7], 2);
    for (int k = 0; k < len && k < 7; ++k) EXPECT_EQ(faulted.data[k], clean.data[k]) << k;
    if (len == 6) {
      EXPECT_EQ(faulted.data[6], 0);  // a byte the 6-byte layout does not have
    }
    mit::Reply r;
    ASSERT_TRUE(mit::unpack_reply(c.ranges, faulted.data, faulted.len, &r));
    EXPECT_EQ(r.error_code, 2);
    fw.set_error_code(0);
    ASSERT_TRUE(fw.receive(mit::kEnterMotorModeFrame, 8, kMs, 1.0f, -2.0f, &faulted));
    EXPECT_EQ(faulted.len, len);
  }
}

TEST(MotorFirmware, TemperatureIsByteSixOfTheLongerReplies) {
  FirmwareConfig c = config();
  c.temperature = 41;
  MotorFirmware fw(c);
  can::CanFrame reply;
  ASSERT_TRUE(fw.receive(mit::kEnterMotorModeFrame, 8, kMs, 0, 0, &reply));
  mit::Reply r;
  ASSERT_TRUE(mit::unpack_reply(c.ranges, reply.data, reply.len, &r));
  EXPECT_EQ(r.byte6, 41);
  EXPECT_EQ(r.error_code, 0);
}

TEST(MotorFirmware, CountsMenuCommandsThatEnterWouldApply) {
  MotorFirmware fw(config());
  can::CanFrame reply;
  uint8_t cmd[8];
  command_bytes(fw.config().ranges, {0.5f, 0, 0, 0, 0}, cmd);  // a target without gain: harmless
  fw.receive(cmd, 8, kMs, 0, 0, &reply);
  EXPECT_EQ(fw.counters().menu_commands_with_gain, 0u);
  for (const mit::Command& c : {mit::Command{0, 0, 5.0f, 0, 0}, mit::Command{0, 0, 0, 0.5f, 0},
                                mit::Command{0, 0, 0, 0, 1.0f}}) {
    command_bytes(fw.config().ranges, c, cmd);
    fw.receive(cmd, 8, kMs, 0, 0, &reply);
  }
  EXPECT_EQ(fw.counters().menu_commands_with_gain, 3u);
  fw.receive(mit::kEnterMotorModeFrame, 8, kMs, 0, 0, &reply);
  fw.receive(cmd, 8, kMs, 0, 0, &reply);  // in motor mode a gain is what the host wants
  EXPECT_EQ(fw.counters().menu_commands_with_gain, 3u);
}

// ---- ideal motors on the in-process bus ----

struct IdealRig {
  can::InprocBus bus;
  can::InprocPort* host = bus.add_port("host");
  can::InprocPort* port = bus.add_port("motors");
  IdealMotors motors;
  int64_t t = kMs;

  explicit IdealRig(std::vector<IdealMotor> ms) : motors(port, std::move(ms)) {}
  // Sends a frame to `id`, lets the motors answer, returns the replies.
  std::vector<can::CanFrame> exchange(uint32_t id, const uint8_t* data, uint8_t len) {
    can::CanFrame f;
    f.id = id;
    f.len = len;
    std::copy(data, data + len, f.data);
    bus.set_time_ns(t);
    host->send(f);
    motors.service(t);
    t += 2 * kMs;
    std::vector<can::CanFrame> out;
    can::CanFrame r;
    can::ErrorFrameInfo info;
    while (host->receive(&r, &info, 0) == can::ReceiveResult::kFrame) out.push_back(r);
    return out;
  }
};

IdealMotor ideal(uint8_t id) {
  IdealMotor m;
  m.firmware.config().can_id = id;
  m.firmware.config().ranges = config().ranges;
  return m;
}

TEST(IdealMotors, EachMotorAnswersItsOwnIdOnTheHostId) {
  IdealRig rig({ideal(1), ideal(2)});
  rig.motors.motor(1).p = 0.25f;
  const auto r = rig.exchange(2, mit::kEnterMotorModeFrame, 8);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].id, mit::kHostId);
  mit::Reply rep;
  ASSERT_TRUE(mit::unpack_reply(config().ranges, r[0].data, r[0].len, &rep));
  EXPECT_EQ(rep.motor_id, 2);
  EXPECT_NEAR(rep.p, 0.25f, 4e-4f);
  EXPECT_EQ(rig.motors.motor(1).firmware.mode(), Mode::kMotor);
  EXPECT_EQ(rig.motors.motor(0).firmware.mode(), Mode::kMenu);
  EXPECT_TRUE(rig.exchange(3, mit::kEnterMotorModeFrame, 8).empty());  // no such motor
  EXPECT_TRUE(rig.exchange(2 | can::kEffFlag, mit::kEnterMotorModeFrame, 8).empty());
}

TEST(IdealMotors, ASilentMotorActsOnEveryFrameButNeverReplies) {
  IdealRig rig({ideal(1)});
  rig.motors.motor(0).silent = true;
  EXPECT_TRUE(rig.exchange(1, mit::kEnterMotorModeFrame, 8).empty());
  EXPECT_EQ(rig.motors.motor(0).firmware.mode(), Mode::kMotor);
  EXPECT_TRUE(rig.exchange(1, mit::kExitMotorModeFrame, 8).empty());
  EXPECT_EQ(rig.motors.motor(0).firmware.mode(), Mode::kMenu);
}

TEST(IdealMotors, TheServoFollowsTheTargetAtItsRateInMotorModeOnly) {
  IdealMotor m = ideal(1);
  m.servo_step_rad = 0.01f;
  m.servo_dt_s = 0.002f;
  IdealRig rig({m});
  IdealMotor& s = rig.motors.motor(0);
  const mit::Ranges& ranges = config().ranges;
  uint8_t cmd[8];
  command_bytes(ranges, {0.025f, 0, 10.0f, 0.5f, 0}, cmd);
  rig.exchange(1, cmd, 8);  // menu mode: the gate driver is off, the shaft stays
  EXPECT_EQ(s.p, 0.0f);
  EXPECT_EQ(s.v, 0.0f);
  rig.exchange(1, mit::kEnterMotorModeFrame, 8);
  const float target = s.firmware.command().p;  // the quantised target
  for (int k = 1; k <= 2; ++k) {
    const auto r = rig.exchange(1, cmd, 8);
    EXPECT_FLOAT_EQ(s.p, 0.01f * static_cast<float>(k));
    EXPECT_FLOAT_EQ(s.v, 5.0f);  // 0.01 rad in 2 ms
    ASSERT_EQ(r.size(), 1u);
    mit::Reply rep;
    ASSERT_TRUE(mit::unpack_reply(ranges, r[0].data, r[0].len, &rep));
    EXPECT_NEAR(rep.p, s.p, 4e-4f);  // the reply reports the shaft after this command's move
    EXPECT_NEAR(rep.v, 5.0f, 0.03f);
    EXPECT_NEAR(rep.t, 0.0f, 0.01f);  // no physics: no torque
  }
  rig.exchange(1, cmd, 8);
  EXPECT_FLOAT_EQ(s.p, target);                       // the last, shorter step lands on the target
  command_bytes(ranges, {0.5f, 0, 0, 1.0f, 0}, cmd);  // damping: no position gain
  rig.exchange(1, cmd, 8);
  EXPECT_FLOAT_EQ(s.p, target);
  EXPECT_EQ(s.v, 0.0f);
}

TEST(IdealMotors, AProfilesMotorsSitAtTheirJointLimitCentres) {
  profile::RobotProfile p;
  p.bus_count = 2;
  p.motor_count = 3;
  p.host_id = 5;
  p.timing.period_ns = 4 * kMs;
  for (int i = 0; i < 3; ++i) {
    profile::MotorProfile& mp = p.motors[i];
    std::snprintf(mp.joint, sizeof mp.joint, "j%d", i);
    mp.bus = static_cast<uint8_t>(i == 2 ? 1 : 0);
    mp.can_id = static_cast<uint8_t>(i + 1);
    mp.position_min_rad = -0.5f;
    mp.position_max_rad = 1.5f;
  }
  p.motors[1].direction = -1;
  p.motors[1].offset_rad = 0.25f;
  can::InprocBus bus[2];
  can::CanTransport* ports[2] = {bus[0].add_port("motors"), bus[1].add_port("motors")};
  std::vector<IdealMotors> robot = ideal_robot(p, ports, 0.003f);
  ASSERT_EQ(robot.size(), 2u);
  ASSERT_EQ(robot[0].size(), 2u);
  ASSERT_EQ(robot[1].size(), 1u);
  EXPECT_EQ(robot[0].motor(1).firmware.config().can_id, 2);
  EXPECT_EQ(robot[1].motor(0).firmware.config().can_id, 3);
  EXPECT_EQ(robot[1].motor(0).firmware.config().host_id, 5u);
  EXPECT_FLOAT_EQ(robot[0].motor(0).p, 0.5f);
  EXPECT_FLOAT_EQ(robot[0].motor(1).p, -0.25f);  // motor = direction * (joint - offset)
  EXPECT_FLOAT_EQ(robot[1].motor(0).servo_step_rad, 0.003f);
  EXPECT_FLOAT_EQ(robot[1].motor(0).servo_dt_s, 0.004f);
}

}  // namespace
}  // namespace dodont::emulator
