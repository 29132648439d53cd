// Evaluation rewards: DMC's linear tolerance, and each task responds to the motion it names.
#include <gtest/gtest.h>

#include <limits>
#include <vector>

#include "envs/env.h"
#include "envs/rewards.h"

namespace dodont::envs {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Tolerance, LinearMatchesDmc) {
  // Inside the bounds: 1.
  EXPECT_EQ(tolerance_linear(12.0, 10.0, kInf, 10.0, 0.0), 1.0);
  // Cheetah run: clip(v / 10, 0, 1).
  EXPECT_DOUBLE_EQ(tolerance_linear(4.0, 10.0, kInf, 10.0, 0.0), 0.4);
  EXPECT_EQ(tolerance_linear(-3.0, 10.0, kInf, 10.0, 0.0), 0.0);
  // Quadruped move: 0.5 + 0.5 v / s between -s and s.
  EXPECT_DOUBLE_EQ(tolerance_linear(0.0, 5.0, kInf, 5.0, 0.5), 0.5);
  EXPECT_DOUBLE_EQ(tolerance_linear(-2.5, 5.0, kInf, 5.0, 0.5), 0.25);
  EXPECT_EQ(tolerance_linear(-6.0, 5.0, kInf, 5.0, 0.5), 0.0);
  // Upright: (1 + u) / 2.
  EXPECT_DOUBLE_EQ(tolerance_linear(0.2, 1.0, kInf, 2.0, 0.0), 0.6);
  // Upper bound side, and margin 0.
  EXPECT_DOUBLE_EQ(tolerance_linear(1.5, 0.0, 1.0, 1.0, 0.0), 0.5);
  EXPECT_EQ(tolerance_linear(1.5, 0.0, 1.0, 0.0, 0.0), 0.0);
}

// Sets a velocity on a freshly reset env and recomputes everything derived from it.
void push(Env& env, int dof, double velocity) {
  env.mj_data()->qvel[dof] = velocity;
  env.refresh_observation();
}

TEST(CheetahRewards, PushedForwardRunsBackwardRunsBackSpunFlips) {
  auto model = load_robot(Robot::kCheetah);
  Env env(model);
  env.reset(1);
  const mjData* d = env.mj_data();
  push(env, 0, 5.0);  // every body moves at +5 m/s: COM speed 5
  EXPECT_NEAR(task_reward(Task::kCheetahRun, *model, d), 0.5, 1e-3);
  EXPECT_EQ(task_reward(Task::kCheetahRunBackward, *model, d), 0.0);
  push(env, 0, -5.0);
  EXPECT_EQ(task_reward(Task::kCheetahRun, *model, d), 0.0);
  EXPECT_NEAR(task_reward(Task::kCheetahRunBackward, *model, d), 0.5, 1e-3);
  push(env, 0, 0.0);
  push(env, 2, 20.0);  // nose-down spin about +y: a forward flip
  EXPECT_GT(task_reward(Task::kCheetahFlip, *model, d), 0.5);
  push(env, 2, -20.0);
  EXPECT_EQ(task_reward(Task::kCheetahFlip, *model, d), 0.0);
  EXPECT_THROW(task_reward(Task::kQuadrupedRun, *model, d), EnvError);
}

TEST(CheetahRewards, StepRewardsAreSummedOverTheActionRepeat) {
  Env env(load_robot(Robot::kCheetah));
  env.reset(1);
  EXPECT_EQ(env.reward(Task::kCheetahRun), 0.0);
  push(env, 0, 8.0);
  env.step(std::vector<float>(6, 0.0f));
  // Still moving forward fast after 0.02 s: two control steps of about 0.8 each.
  EXPECT_GT(env.reward(Task::kCheetahRun), 1.2);
  EXPECT_LE(env.reward(Task::kCheetahRun), 2.0);
  EXPECT_EQ(env.reward(Task::kCheetahRunBackward), 0.0);
  EXPECT_THROW(env.reward(Task::kQuadrupedWalk), EnvError);
}

TEST(QuadrupedRewards, UprightHighAtResetLowAfterFlipping) {
  auto model = load_robot(Robot::kQuadruped);
  Env env(model);
  env.reset(1);
  mjData* d = env.mj_data();
  EXPECT_GT(task_reward(Task::kQuadrupedUpright, *model, d), 0.99);
  // Upside down: rotate 180 degrees about x.
  const double flipped[4] = {0.0, 1.0, 0.0, 0.0};
  mju_copy4(d->qpos + 3, flipped);
  d->qpos[2] = 1.0;
  env.refresh_observation();
  EXPECT_LT(task_reward(Task::kQuadrupedUpright, *model, d), 0.01);
  EXPECT_LT(task_reward(Task::kQuadrupedWalk, *model, d), 0.01);
  // On its side: half.
  const double side[4] = {std::sqrt(0.5), std::sqrt(0.5), 0.0, 0.0};
  mju_copy4(d->qpos + 3, side);
  env.refresh_observation();
  EXPECT_NEAR(task_reward(Task::kQuadrupedUpright, *model, d), 0.5, 1e-9);
}

TEST(QuadrupedRewards, WalkAndRunScaleWithForwardSpeed) {
  auto model = load_robot(Robot::kQuadruped);
  Env env(model);
  env.reset(1);
  const mjData* d = env.mj_data();
  // At rest: move term 0.5 for both speeds.
  EXPECT_NEAR(task_reward(Task::kQuadrupedWalk, *model, d), 0.5, 0.01);
  EXPECT_NEAR(task_reward(Task::kQuadrupedRun, *model, d), 0.5, 0.01);
  push(env, 0, 1.0);  // 1 m/s forward (the torso faces +x at reset)
  EXPECT_GT(task_reward(Task::kQuadrupedWalk, *model, d), 0.98);
  EXPECT_NEAR(task_reward(Task::kQuadrupedRun, *model, d), 0.6, 0.01);
  EXPECT_NEAR(task_reward(Task::kQuadrupedRunBackward, *model, d), 0.4, 0.01);
  push(env, 0, -1.0);
  EXPECT_LT(task_reward(Task::kQuadrupedWalk, *model, d), 0.01);
  // run_backward is run mirrored: 1 m/s toward -x scores what 1 m/s toward +x scores on run
  EXPECT_NEAR(task_reward(Task::kQuadrupedRunBackward, *model, d), 0.6, 0.01);
  EXPECT_LT(task_reward(Task::kQuadrupedRun, *model, d), 0.45);
}

TEST(PointMassRewards, MovingRightAndReachingTheGoal) {
  auto model = load_robot(Robot::kPointMass);
  Env env(model);
  env.reset(1);
  EXPECT_EQ(env.reward(Task::kPointMassMoveRight), 0.0);
  double reach_at_start = task_reward(Task::kPointMassReach, *model, env.mj_data());
  EXPECT_LT(reach_at_start, 0.2);  // 2.8 m from (2, 2)
  // Head diagonally for the goal, then check both rewards along the way.
  double best_reach = 0.0;
  while (!env.done()) {
    double dx = kPointMassGoal[0] - env.position().x, dy = kPointMassGoal[1] - env.position().y;
    env.step(std::vector<float>{static_cast<float>(dx), static_cast<float>(dy)});
    best_reach = std::max(best_reach, env.reward(Task::kPointMassReach));
  }
  EXPECT_EQ(best_reach, 2.0);  // within 0.3 m for both control steps of some env step
  env.reset(1);
  for (int t = 0; t < 100; ++t) env.step(std::vector<float>{1.0f, 0.0f});
  EXPECT_NEAR(env.reward(Task::kPointMassMoveRight), 2.0, 1e-9);  // at ~2 m/s: clipped at 1, x 2
}

TEST(TaskNames, RoundTripPerRobot) {
  for (Robot r : all_robots()) {
    for (Task t : robot_spec(r).tasks) EXPECT_EQ(task_from_name(r, task_name(t)), t);
  }
  EXPECT_EQ(task_from_name(Robot::kCheetah, "upright"), std::nullopt);
  EXPECT_EQ(robot_from_name("quadruped"), Robot::kQuadruped);
  EXPECT_EQ(robot_from_name("humanoid"), std::nullopt);
}

}  // namespace
}  // namespace dodont::envs
