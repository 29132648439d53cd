// HostLayout: the names, units and action mapping the trainer writes as runner metadata, checked
// against the env's own observations and actions (a renamed joint or a reordered observation
// must fail here, not on a robot).
#include "envs/host_layout.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "envs/env.h"

namespace dodont::envs {
namespace {

class EveryRobot : public ::testing::TestWithParam<Robot> {};

TEST_P(EveryRobot, OneNameAndUnitPerObservationElement) {
  const auto model = load_robot(GetParam());
  const HostLayout h = host_layout(*model);
  EXPECT_EQ(h.observation.size(), static_cast<size_t>(model->spec().obs_dim));
  EXPECT_EQ(h.observation_unit.size(), h.observation.size());
  EXPECT_EQ(h.action.size(), static_cast<size_t>(model->spec().action_dim));
  EXPECT_EQ(h.action_offset.size(), h.action.size());
  EXPECT_EQ(h.action_scale.size(), h.action.size());
  for (float s : h.action_scale) EXPECT_GT(s, 0.0f);
  EXPECT_EQ(h.period_ns, std::llround(model->spec().env_step_seconds() * 1e9));
}

// Every q:J / qd:J element holds joint J's position / velocity after a few random steps.
TEST_P(EveryRobot, JointNamesPointAtTheObservedValues) {
  const auto model = load_robot(GetParam());
  const HostLayout h = host_layout(*model);
  Env env(model);
  env.reset(5);
  Rng rng(9);
  std::vector<float> a(static_cast<size_t>(env.action_dim()));
  for (int t = 0; t < 10; ++t) {
    for (float& v : a) v = static_cast<float>(rng.uniform(-1.0, 1.0));
    env.step(a);
  }
  const mjModel* m = model->mj();
  const mjData* d = env.mj_data();
  int checked = 0;
  for (size_t k = 0; k < h.observation.size(); ++k) {
    const std::string& e = h.observation[k];
    const size_t colon = e.find(':');
    const std::string kind = e.substr(0, colon);
    if (kind != "q" && kind != "qd") continue;
    const int j = mj_name2id(m, mjOBJ_JOINT, e.substr(colon + 1).c_str());
    ASSERT_GE(j, 0) << e;
    const double want = kind == "q" ? d->qpos[m->jnt_qposadr[j]] : d->qvel[m->jnt_dofadr[j]];
    EXPECT_FLOAT_EQ(env.observation()[k], static_cast<float>(want)) << e;
    ++checked;
  }
  EXPECT_GE(checked, 2 * model->spec().action_dim);
}

INSTANTIATE_TEST_SUITE_P(Robots, EveryRobot,
                         ::testing::Values(Robot::kCheetah, Robot::kQuadruped, Robot::kPointMass),
                         [](const auto& param_info) { return robot_spec(param_info.param).name; });

TEST(HostLayout, CheetahIsTorqueControlledWithTheDmcGears) {
  const HostLayout h = host_layout(*load_robot(Robot::kCheetah));
  EXPECT_EQ(h.action_mode, "torque");
  EXPECT_EQ(h.action,
            (std::vector<std::string>{"bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot"}));
  EXPECT_EQ(h.action_scale, (std::vector<float>{120, 90, 60, 90, 60, 30}));
  EXPECT_EQ(h.action_offset, std::vector<float>(6, 0.0f));
  EXPECT_EQ(h.observation.front(), "q:rootx");  // root state: no motor reports it
  EXPECT_EQ(h.observation[3], "q:bthigh");
  EXPECT_EQ(h.observation[9], "qd:rootx");
  EXPECT_EQ(h.observation_unit[0], "m");
  EXPECT_EQ(h.observation_unit[2], "rad");
  EXPECT_EQ(h.observation_unit[11], "rad/s");
  EXPECT_EQ(h.period_ns, 20'000'000);
}

TEST(HostLayout, QuadrupedServosTargetJointsAndTendons) {
  const HostLayout h = host_layout(*load_robot(Robot::kQuadruped));
  EXPECT_EQ(h.action_mode, "servo");  // position servos the host computes
  EXPECT_EQ(h.action[0], "yaw_front_left");
  EXPECT_EQ(h.action[1], "lift_front_left");  // a tendon's servo
  // the 16 hinges, and extend_front_left = .25 pitch - .5 knee + .25 ankle
  ASSERT_EQ(h.servo_joints.size(), 16u);
  EXPECT_EQ(h.servo_joints[3], "ankle_front_left");
  ASSERT_EQ(h.servo_transmission.size(), 12u * 16u);
  EXPECT_EQ(std::vector<float>(h.servo_transmission.begin(), h.servo_transmission.begin() + 4),
            (std::vector<float>{1, 0, 0, 0}));  // yaw on its hinge
  EXPECT_EQ(
      std::vector<float>(h.servo_transmission.begin() + 32, h.servo_transmission.begin() + 36),
      (std::vector<float>{0, 0.25f, -0.5f, 0.25f}));
  EXPECT_EQ(h.servo_kp, std::vector<float>(12, 1000.0f));
  EXPECT_EQ(h.servo_tau_s, std::vector<float>(12, 0.1f));
  EXPECT_FLOAT_EQ(h.action_offset[1], 0.05f);  // ctrlrange [-1, 1.1]
  EXPECT_FLOAT_EQ(h.action_scale[1], 1.05f);
  EXPECT_FLOAT_EQ(h.action_scale[2], 0.8f);  // extend: [-0.8, 0.8]
  EXPECT_EQ(h.observation[0], "xpos:torso:0");
  EXPECT_EQ(h.observation[35], "act:yaw_front_left");
  EXPECT_EQ(h.observation[50], "upright:torso");
  EXPECT_EQ(h.observation[80].rfind("asinh:sensor:", 0), 0u);
  EXPECT_EQ(h.period_ns, 40'000'000);
}

}  // namespace
}  // namespace dodont::envs
