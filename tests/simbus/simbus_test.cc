// The simulated bus on the in-process bus: the profile against the model, one reply per frame
// with the motor id, PD tracking on the MuJoCo joint, lockstep, the fault log and held physics;
// the limit check of received commands and the fault grammar. The firmware behind it is tested
// alone in tests/firmware_host/motor_firmware_test.cc.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "command_check.h"
#include "faults.h"
#include "rig.h"

namespace dodont::simbus {
namespace {

constexpr int64_t kMs = 1000000;

// Packs a command with the given ranges (what a host sends).
void command_bytes(const mit::Ranges& r, const mit::Command& c, uint8_t out[8]) {
  ASSERT_TRUE(mit::pack_command(r, c, out));
}

TEST(CommandCheck, FlagsTargetsAndTorquesOutsideTheProfile) {
  const profile::RobotProfile p = test::load("cheetah");
  const profile::MotorProfile& m = p.motors[p.find_joint("fthigh")];  // [-0.99484, 0.00698]
  uint8_t cmd[8];
  char why[128];
  command_bytes(m.ranges, {0.00698f, 0, 40, 1, 0}, cmd);  // clamped exactly to the limit
  EXPECT_TRUE(command_within_limits(m, cmd, why, sizeof why));
  command_bytes(m.ranges, {0.05f, 0, 40, 1, 0}, cmd);
  EXPECT_FALSE(command_within_limits(m, cmd, why, sizeof why));
  EXPECT_NE(std::string(why).find("q_des"), std::string::npos);
  command_bytes(m.ranges, {0.05f, 0, 0, 1.5f, 0}, cmd);  // damping: target exerts nothing
  EXPECT_TRUE(command_within_limits(m, cmd, why, sizeof why));
  command_bytes(m.ranges, {0, 0, 0, 0, m.torque_limit_nm - 0.5f}, cmd);  // under the cap
  EXPECT_TRUE(command_within_limits(m, cmd, why, sizeof why));
  command_bytes(m.ranges, {0, 0, 0, 0, m.torque_limit_nm + 2.0f}, cmd);  // over it
  EXPECT_FALSE(command_within_limits(m, cmd, why, sizeof why));
}

TEST(FaultLine, ParsesTheGrammarAndRejectsBadLines) {
  const profile::RobotProfile p = test::load("cheetah");
  Fault f;
  bool is_fault = false;
  std::string error;
  ASSERT_TRUE(parse_fault_line("250 drop bthigh p=0.5 for=100", p, &f, &is_fault, &error));
  EXPECT_TRUE(is_fault);
  EXPECT_EQ(f.kind, FaultKind::kDrop);
  EXPECT_EQ(f.start_ns, 250 * kMs);
  EXPECT_EQ(f.end_ns, 350 * kMs);
  EXPECT_DOUBLE_EQ(f.value, 0.5);
  ASSERT_TRUE(parse_fault_line("  # only a comment", p, &f, &is_fault, &error));
  EXPECT_FALSE(is_fault);
  ASSERT_TRUE(parse_fault_line("0 bus-off bus1", p, &f, &is_fault, &error));
  EXPECT_EQ(f.bus, 1);
  EXPECT_EQ(f.end_ns, kForever);
  for (const char* bad :
       {"10 drop", "x drop all", "10 melt all", "10 drop knee", "10 drop bus2", "10 drop all p=2",
        "10 delay all p=1", "10 bus-off bthigh", "10 reply-len all len=9", "10 drop all for=-1",
        // times past a year of bus time would overflow the nanosecond conversion
        "1e300 drop all", "10 drop all for=1e300"}) {
    EXPECT_FALSE(parse_fault_line(bad, p, &f, &is_fault, &error)) << bad;
    EXPECT_FALSE(error.empty());
  }
}

// ---- behind the simbus, over the in-process bus ----

TEST(SimBus, RejectsAProfileThatDoesNotMatchTheModel) {
  test::Rig rig;
  const std::string error = rig.setup("cheetah", "quadruped");
  EXPECT_NE(error.find("joint 'yaw_front_left' is not in the model"), std::string::npos) << error;
  test::Rig rig2;
  EXPECT_NE(rig2.setup("no_such_robot", "cheetah").find("not a robot name"), std::string::npos);
}

TEST(SimBus, OneReplyPerFrameOnTheRightBusWithTheMotorId) {
  test::Rig rig;
  ASSERT_EQ(rig.setup("cheetah", "cheetah"), "");
  const uint8_t zero_gain[8] = {0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF};
  for (int round = 0; round < 3; ++round) {
    for (int i = 0; i < rig.profile.motor_count; ++i) rig.send(i, zero_gain, 8);
    rig.sim.service(rig.now);
    for (int b = 0; b < rig.profile.bus_count; ++b) {
      const auto r = rig.replies(b);
      ASSERT_EQ(r.size(), 3u);
      for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(r[k].id, rig.profile.host_id);
        EXPECT_EQ(r[k].len, 8);
        EXPECT_EQ(r[k].data[0], k + 1);  // ids 1, 2, 3 in send order
      }
    }
    rig.set_time(rig.now + 2 * kMs);
  }
  // A frame for an id that is not on that bus gets no reply and is counted.
  can::CanFrame f;
  f.id = 9;
  f.len = 8;
  rig.host[0]->send(f);
  rig.sim.service(rig.now);
  EXPECT_TRUE(rig.replies(0).empty());
  EXPECT_EQ(rig.sim.counters().unknown_ids, 1u);
  EXPECT_EQ(rig.sim.violations(), 0u);
}

TEST(SimBus, JointTracksAPdCommandAndOutOfLimitCommandsAreCounted) {
  test::Rig rig;
  ASSERT_EQ(rig.setup("cheetah", "cheetah"), "");
  const int i = rig.profile.find_joint("bthigh");  // limits [-0.52, 1.05], AK10-9: 65 Nm
  const mit::Ranges& r = rig.profile.motors[i].ranges;
  uint8_t cmd[8];
  // Stiff gains: the DMC cheetah's joints carry a stiffness-8 spring, a soft PD settles short.
  command_bytes(r, {0.4f, 0, 200.0f, 2.0f, 0}, cmd);
  rig.send(i, mit::kEnterMotorModeFrame, 8);
  for (int k = 0; k < 1000; ++k) {  // 2 s at 500 Hz
    rig.send(i, cmd, 8);
    rig.set_time(rig.now + 2 * kMs);
    rig.sim.service(rig.now);
  }
  // The leg pushes the body up off the ground, so the joint settles short of the target where
  // the PD torque balances that load: it moved from 0 towards 0.4 and came to rest.
  const double q0 = 0.0;
  EXPECT_GT(rig.sim.joint_q(i) - q0, 0.15);
  EXPECT_LT(std::fabs(rig.sim.joint_qd(i)), 0.05);
  // The torque on the joint is the firmware's PD law on the simulated state.
  const mit::Command c = rig.sim.firmware(i).command();
  EXPECT_NEAR(rig.sim.joint_tau(i),
              c.kp * (c.p - rig.sim.joint_q(i)) + c.kd * (c.v - rig.sim.joint_qd(i)) + c.t, 0.5);
  EXPECT_GT(std::fabs(rig.sim.joint_tau(i)), 1.0);
  EXPECT_NEAR(rig.sim.sim_time_s(), 2.0, 0.01);
  // The reply reports the simulated joint.
  rig.replies(rig.profile.motors[i].bus);
  rig.send(i, cmd, 8);
  rig.sim.service(rig.now);
  const auto rep = rig.replies(rig.profile.motors[i].bus);
  ASSERT_EQ(rep.size(), 1u);
  mit::Reply decoded;
  ASSERT_TRUE(mit::unpack_reply(r, rep[0].data, rep[0].len, &decoded));
  EXPECT_NEAR(decoded.p, rig.sim.joint_q(i), 1e-3);
  EXPECT_EQ(rig.sim.violations(), 0u);
  command_bytes(r, {1.5f, 0, 20.0f, 0.5f, 0}, cmd);  // above the 1.05 limit
  rig.send(i, cmd, 8);
  rig.sim.service(rig.now);
  EXPECT_EQ(rig.sim.violations(), 1u);
  EXPECT_NE(std::string(rig.sim.traffic(i).first_violation).find("q_des"), std::string::npos);
}

TEST(SimBus, LockstepIsDeterministicAndStepsOncePerCycle) {
  double q[2] = {0, 0};
  for (int run = 0; run < 2; ++run) {
    test::Rig rig;
    SimOptions o;
    o.lockstep = true;
    ASSERT_EQ(rig.setup("cheetah", "cheetah", o), "");
    uint8_t cmd[8];
    command_bytes(rig.profile.motors[0].ranges, {0.5f, 0, 40.0f, 1.0f, 0}, cmd);
    rig.send(0, mit::kEnterMotorModeFrame, 8);
    rig.sim.service(rig.now);
    for (int k = 0; k < 200; ++k) {
      rig.send(0, cmd, 8);
      // Wall time jitters by run: lockstep physics must not care.
      rig.set_time(rig.now + (run == 0 ? 2 : 3) * kMs);
      rig.sim.service(rig.now);
    }
    EXPECT_EQ(rig.sim.counters().cycles, 200u);
    EXPECT_NEAR(rig.sim.sim_time_s(), 200 * 0.002, 1e-9);
    q[run] = rig.sim.joint_q(0);
  }
  EXPECT_EQ(q[0], q[1]);
}

TEST(SimBus, FaultsAreLoggedWithTheirTimes) {
  test::Rig rig;
  const profile::RobotProfile p = test::load("cheetah");
  std::vector<Fault> faults(2);
  bool is_fault = false;
  std::string error;
  ASSERT_TRUE(parse_fault_line("10 silent bthigh for=20", p, &faults[0], &is_fault, &error));
  ASSERT_TRUE(parse_fault_line("40 reply-len bus1 len=4", p, &faults[1], &is_fault, &error));
  ASSERT_EQ(rig.setup("cheetah", "cheetah", {}, faults), "");
  const uint8_t zero_gain[8] = {0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF};
  int bthigh_replies = 0, short_replies = 0;
  for (int k = 0; k < 30; ++k) {  // 60 ms
    for (int i = 0; i < rig.profile.motor_count; ++i) rig.send(i, zero_gain, 8);
    rig.sim.service(rig.now);
    for (const auto& f : rig.replies(0)) bthigh_replies += f.data[0] == 1 ? 1 : 0;
    for (const auto& f : rig.replies(1)) short_replies += f.len == 4 ? 1 : 0;
    rig.set_time(rig.now + 2 * kMs);
  }
  EXPECT_EQ(bthigh_replies, 30 - 10);  // silent from 10 ms to 30 ms: 10 cycles
  EXPECT_EQ(short_replies, 3 * 10);    // from 40 ms on
  const auto& log = rig.sim.fault_log();
  ASSERT_EQ(log.size(), 3u);
  EXPECT_EQ(log[0].t_ns, 10 * kMs);
  EXPECT_EQ(log[1].t_ns, 30 * kMs);
  EXPECT_FALSE(log[1].started);
  EXPECT_EQ(log[2].t_ns, 40 * kMs);
}

TEST(SimBus, HeldPhysicsKeepsTheSetStateInRealTimeAndLockstepThenResumes) {
  for (const bool lockstep : {false, true}) {
    test::Rig rig;
    SimOptions o;
    o.lockstep = lockstep;
    ASSERT_EQ(rig.setup("cheetah", "cheetah", o), "");
    const mjModel* m = rig.sim.model();
    std::vector<double> qpos(m->qpos0, m->qpos0 + m->nq), qvel(static_cast<size_t>(m->nv), 0.0);
    const int bthigh = m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "bthigh")];
    qpos[static_cast<size_t>(bthigh)] = 0.3;
    qvel[0] = 0.5;
    std::string error;
    ASSERT_TRUE(rig.sim.set_state(qpos, qvel, &error)) << error;
    EXPECT_FALSE(rig.sim.set_state(std::vector<double>(3, 0.0), qvel, &error));
    EXPECT_NE(error.find("positions"), std::string::npos) << error;
    EXPECT_EQ(rig.sim.sim_time_s(), 0.0);
    rig.sim.hold_physics(true);
    uint8_t zero[8];
    mit::pack_command(mit::CommandRaw{}, zero);
    for (int k = 0; k < 50; ++k) {  // 100 ms of frames and clock: nothing moves
      rig.send(0, zero, 8);
      rig.set_time(rig.now + 2 * kMs);
      rig.sim.service(rig.now);
    }
    EXPECT_EQ(rig.replies(0).size(), 50u);  // still answered
    EXPECT_EQ(rig.sim.counters().physics_steps, 0u);
    EXPECT_EQ(rig.sim.joint_q(0), 0.3);
    EXPECT_EQ(rig.sim.data()->qvel[0], 0.5);
    // Released: the next cycle (lockstep) or 2 ms of clock (real time) is 4 physics steps, not
    // a catch-up of the held 100 ms.
    rig.sim.hold_physics(false);
    rig.send(0, zero, 8);
    rig.set_time(rig.now + 2 * kMs);
    rig.sim.service(rig.now);
    EXPECT_EQ(rig.sim.counters().physics_steps, 4u) << (lockstep ? "lockstep" : "real time");
    EXPECT_NEAR(rig.sim.sim_time_s(), 0.002, 1e-12);
    EXPECT_NE(rig.sim.joint_q(0), 0.3);
  }
}

}  // namespace
}  // namespace dodont::simbus
