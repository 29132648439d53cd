// dodont-bridge input lines: setpoints with defaults, operator commands, and clear errors.
#include "bridge/setpoint_line.h"

#include <gtest/gtest.h>

namespace dodont::bridge {
namespace {

profile::RobotProfile two_joints() {
  profile::RobotProfile p;
  p.motor_count = 2;
  std::snprintf(p.motors[0].joint, 32, "hip");
  std::snprintf(p.motors[1].joint, 32, "knee");
  p.motors[0].default_kp = 20;
  p.motors[0].default_kd = 0.5f;
  p.motors[1].default_kp = 30;
  p.motors[1].default_kd = 0.7f;
  return p;
}

TEST(SetpointLine, SetpointsWithDefaults) {
  const auto p = two_joints();
  ParsedLine l;
  std::string e;
  ASSERT_TRUE(parse_setpoint_line("hip=0.1 knee=-0.2,1,40,1.5,2  # trailing comment", p, &l, &e))
      << e;
  EXPECT_EQ(l.kind, LineKind::kSetpoints);
  EXPECT_TRUE(l.set[0] && l.set[1]);
  EXPECT_FLOAT_EQ(l.command[0].q, 0.1f);
  EXPECT_FLOAT_EQ(l.command[0].kp, 20.0f);
  EXPECT_FLOAT_EQ(l.command[0].kd, 0.5f);
  EXPECT_FLOAT_EQ(l.command[1].qd, 1.0f);
  EXPECT_FLOAT_EQ(l.command[1].kp, 40.0f);
  EXPECT_FLOAT_EQ(l.command[1].tau, 2.0f);
  ASSERT_TRUE(parse_setpoint_line("knee=+0.3", p, &l, &e));
  EXPECT_FALSE(l.set[0]);
  EXPECT_TRUE(l.set[1]);
  ASSERT_TRUE(parse_setpoint_line("*=0,0,5", p, &l, &e));
  EXPECT_TRUE(l.set[0] && l.set[1]);
  EXPECT_FLOAT_EQ(l.command[1].kp, 5.0f);
  EXPECT_FLOAT_EQ(l.command[1].kd, 0.7f);
}

TEST(SetpointLine, Commands) {
  const auto p = two_joints();
  ParsedLine l;
  std::string e;
  ASSERT_TRUE(parse_setpoint_line("   ", p, &l, &e));
  EXPECT_EQ(l.kind, LineKind::kEmpty);
  ASSERT_TRUE(parse_setpoint_line("enable", p, &l, &e));
  EXPECT_EQ(l.kind, LineKind::kEnable);
  ASSERT_TRUE(parse_setpoint_line("estop\r\n", p, &l, &e));
  EXPECT_EQ(l.kind, LineKind::kEstop);
  ASSERT_TRUE(parse_setpoint_line("zero knee", p, &l, &e));
  EXPECT_EQ(l.kind, LineKind::kZero);
  EXPECT_EQ(l.zero_motor, 1);
  ASSERT_TRUE(parse_setpoint_line("zero all", p, &l, &e));
  EXPECT_EQ(l.zero_motor, -1);
  ASSERT_TRUE(parse_setpoint_line("wait 250", p, &l, &e));
  EXPECT_EQ(l.kind, LineKind::kWait);
  EXPECT_EQ(l.wait_ns, 250000000);
}

TEST(SetpointLine, ErrorsNameTheToken) {
  const auto p = two_joints();
  ParsedLine l;
  const struct {
    const char* line;
    const char* message;
  } cases[] = {
      {"elbow=1", "unknown joint 'elbow'"},
      {"hip=", "expected 1 to 5 finite numbers"},
      {"hip=1,2,3,4,5,6", "expected 1 to 5 finite numbers"},
      {"hip=nan", "expected 1 to 5 finite numbers"},
      {"hip=inf", "expected 1 to 5 finite numbers"},
      {"hip=1x", "expected 1 to 5 finite numbers"},
      {"hip", "expected JOINT=q"},
      {"enable now", "'enable' takes no further arguments"},
      {"zero", "needs a joint name"},
      {"zero elbow", "unknown joint 'elbow'"},
      {"wait -3", "expected milliseconds"},
  };
  for (const auto& c : cases) {
    std::string e;
    EXPECT_FALSE(parse_setpoint_line(c.line, p, &l, &e)) << c.line;
    EXPECT_NE(e.find(c.message), std::string::npos) << c.line << " -> " << e;
  }
}

}  // namespace
}  // namespace dodont::bridge
