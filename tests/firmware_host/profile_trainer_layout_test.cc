// The example profiles' body_state fields against what the trainer writes: every field names an
// observation element of its robot's env (trainer/envs/host_layout.cc) with the same unit, and
// every element of the env's observation is a motor's feedback or a body field, except the ones
// the profile says the host cannot measure yet (the quadruped's passive ankles and servo
// activations, issue "the quadruped on motors").
#include <gtest/gtest.h>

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

void check(envs::Robot robot, const char* file, const std::set<std::string>& not_sourced_kinds) {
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
    if (f >= 0) {
      EXPECT_FALSE(motor) << e;
      EXPECT_EQ(h.observation_unit[k], p.body.fields[static_cast<size_t>(f)].unit) << e;
      fields_seen.insert(e);
    } else if (!motor) {
      const bool allowed = not_sourced_kinds.count(kind) > 0 ||
                           (kind != "act" && not_sourced_kinds.count(kind + ":" + rest) > 0);
      EXPECT_TRUE(allowed) << e << " is neither a motor's feedback nor a body_state field of "
                           << file;
    }
  }
  // No field the env does not observe (a typo would never be sourced).
  EXPECT_EQ(fields_seen.size(), static_cast<size_t>(p.body.field_count()));
}

TEST(ProfileTrainerLayout, CheetahRootJointsComeFromTheBodyNode) {
  check(envs::Robot::kCheetah, "cheetah.json", {});
}

TEST(ProfileTrainerLayout, QuadrupedTorsoAndSensorsComeFromTheBodyNode) {
  check(envs::Robot::kQuadruped, "quadruped.json",
        {"act", "q:ankle_front_left", "q:ankle_front_right", "q:ankle_back_right",
         "q:ankle_back_left", "qd:ankle_front_left", "qd:ankle_front_right", "qd:ankle_back_right",
         "qd:ankle_back_left"});
}

}  // namespace
}  // namespace dodont
