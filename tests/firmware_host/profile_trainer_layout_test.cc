// The example profiles' body_state fields against what the trainer writes: every field names an
// observation element of its robot's env (trainer/envs/host_layout.cc) with the same unit, and
// every element of the env's observation is a motor's feedback, a body field, or the activation
// of a servo the host computes (the quadruped's act:ACTUATOR, runner.action_mode servo).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <set>
#include <string>

#include "envs/host_layout.h"
#include "envs/robot_model.h"
#include "profile/profile.h"

namespace dodont {
namespace {

std::string source_dir() {
  const char* s = std::getenv("DODONT_SOURCE_DIR");
  return s ? s : ".";
}

void check(envs::Robot robot, const char* file) {
  profile::RobotProfile p;
  std::string error;
  ASSERT_TRUE(profile::load_profile(source_dir() + "/models/profiles/" + file, &p, &error))
      << error;
  ASSERT_TRUE(p.body.present);
  const auto model = envs::load_robot(robot);
  const envs::HostLayout h = envs::host_layout(*model);
  std::set<std::string> fields_seen;
  for (size_t k = 0; k < h.observation.size(); ++k) {
    const std::string& e = h.observation[k];
    const int f = p.body.find_field(e);
    const size_t colon = e.find(':');
    const std::string kind = e.substr(0, colon), rest = e.substr(colon + 1);
    const bool motor = (kind == "q" || kind == "qd") && p.find_joint(rest) >= 0;
    const bool servo = kind == "act" && h.action_mode == "servo" &&
                       std::find(h.action.begin(), h.action.end(), rest) != h.action.end();
    if (f >= 0) {
      EXPECT_FALSE(motor) << e;
      EXPECT_EQ(h.observation_unit[k], p.body.fields[static_cast<size_t>(f)].unit) << e;
      fields_seen.insert(e);
    } else {
      EXPECT_TRUE(motor || servo) << e << " is neither a motor's feedback, a servo's activation "
                                  << "nor a body_state field of " << file;
    }
  }
  // No field the env does not observe (a typo would never be sourced).
  EXPECT_EQ(fields_seen.size(), static_cast<size_t>(p.body.field_count()));
}

TEST(ProfileTrainerLayout, CheetahRootJointsComeFromTheBodyNode) {
  check(envs::Robot::kCheetah, "cheetah.json");
}

TEST(ProfileTrainerLayout, QuadrupedTorsoAndSensorsComeFromTheBodyNode) {
  check(envs::Robot::kQuadruped, "quadruped.json");
}

// Every hinge the quadruped's servos act on is a motor of its profile, and every motor is driven.
TEST(ProfileTrainerLayout, QuadrupedServosDriveEveryMotorOfTheProfile) {
  profile::RobotProfile p;
  std::string error;
  ASSERT_TRUE(profile::load_profile(source_dir() + "/models/profiles/quadruped.json", &p, &error))
      << error;
  const envs::HostLayout h = envs::host_layout(*envs::load_robot(envs::Robot::kQuadruped));
  ASSERT_EQ(h.action_mode, "servo");
  ASSERT_EQ(h.action.size(), 12u);
  EXPECT_EQ(h.action[1], "lift_front_left");
  ASSERT_EQ(h.servo_joints.size(), static_cast<size_t>(p.motor_count));
  for (const std::string& j : h.servo_joints) EXPECT_GE(p.find_joint(j), 0) << j;
  ASSERT_EQ(h.servo_transmission.size(), 12u * 16u);
  // lift_front_left = .5 pitch - .5 ankle (models/mjcf/quadruped.xml), kp 1000, filter 0.1 s
  const std::vector<float> lift(h.servo_transmission.begin() + 16,
                                h.servo_transmission.begin() + 32);
  EXPECT_EQ(lift, (std::vector<float>{0, 0.5f, 0, -0.5f, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(h.servo_kp[1], 1000.0f);
  EXPECT_FLOAT_EQ(h.servo_tau_s[1], 0.1f);
}

}  // namespace
}  // namespace dodont
