// Limiter: clamps each field to the profile's joint limits, says what it changed, and replaces
// non-finite values with safe ones.
#include "bridge/safety/limiter.h"

#include <gtest/gtest.h>

#include <cmath>

namespace dodont::bridge {
namespace {

const JointLimits kLimits{-1.0f, 0.5f, 30.0f, 500.0f, 5.0f, 10.0f};

TEST(Limiter, InsideLimitsIsUntouched) {
  JointCommand c{0.2f, -3.0f, 50.0f, 1.0f, 9.5f};
  const LimitResult r = enforce(kLimits, &c);
  EXPECT_FALSE(r.clamped());
  EXPECT_EQ(c.q, 0.2f);
  EXPECT_EQ(c.tau, 9.5f);
  JointCommand edge{0.5f, 30.0f, 500.0f, 5.0f, -10.0f};
  EXPECT_FALSE(enforce(kLimits, &edge).clamped());  // limits are inclusive
}

TEST(Limiter, EachFieldClampsAndReportsItsBit) {
  JointCommand c{0.6f, 0, 0, 0, 0};
  EXPECT_EQ(enforce(kLimits, &c).bits, kLimitQ);
  EXPECT_EQ(c.q, 0.5f);
  c = {-1.5f, 0, 0, 0, 0};
  EXPECT_EQ(enforce(kLimits, &c).bits, kLimitQ);
  EXPECT_EQ(c.q, -1.0f);
  c = {0, -31.0f, 0, 0, 0};
  EXPECT_EQ(enforce(kLimits, &c).bits, kLimitQd);
  EXPECT_EQ(c.qd, -30.0f);
  c = {0, 0, 501.0f, 0, 0};
  EXPECT_EQ(enforce(kLimits, &c).bits, kLimitKp);
  EXPECT_EQ(c.kp, 500.0f);
  c = {0, 0, -1.0f, -0.1f, 0};
  EXPECT_EQ(enforce(kLimits, &c).bits, kLimitKp | kLimitKd);
  EXPECT_EQ(c.kp, 0.0f);
  EXPECT_EQ(c.kd, 0.0f);
  c = {0, 0, 0, 0, 10.01f};
  EXPECT_EQ(enforce(kLimits, &c).bits, kLimitTau);
  EXPECT_EQ(c.tau, 10.0f);
}

TEST(Limiter, NonFiniteBecomesSafe) {
  JointCommand c{NAN, 0, 100.0f, 1.0f, 0};
  const LimitResult r = enforce(kLimits, &c);
  EXPECT_TRUE(r.bits & kLimitNonFinite);
  EXPECT_EQ(c.kp, 0.0f);  // an unknown target must not pull the joint
  EXPECT_EQ(c.q, -0.25f);
  c = {0, INFINITY, 10.0f, NAN, -INFINITY};
  EXPECT_EQ(enforce(kLimits, &c).bits, kLimitQd | kLimitKd | kLimitTau | kLimitNonFinite);
  EXPECT_EQ(c.qd, 0.0f);
  EXPECT_EQ(c.kd, 0.0f);
  EXPECT_EQ(c.tau, 0.0f);
  EXPECT_EQ(c.kp, 10.0f);
}

TEST(Limiter, LimitsComeFromTheProfile) {
  profile::MotorProfile m;
  m.position_min_rad = -0.5f;
  m.position_max_rad = 1.0f;
  m.torque_limit_nm = 12.0f;
  m.ranges.v_max = 45.0f;
  const JointLimits l = joint_limits(m);
  EXPECT_EQ(l.q_min, -0.5f);
  EXPECT_EQ(l.q_max, 1.0f);
  EXPECT_EQ(l.qd_max, 45.0f);
  EXPECT_EQ(l.kp_max, 500.0f);
  EXPECT_EQ(l.kd_max, 5.0f);
  EXPECT_EQ(l.tau_max, 12.0f);
}

}  // namespace
}  // namespace dodont::bridge
