// Env: observation sizes and layout, reset distributions, determinism, 200-step episodes, action
// mapping and validation, the legacy step matching mj_step.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "envs/env.h"
#include "envs/observation.h"
#include "envs/reset_distribution.h"
#include "envs/rewards.h"

namespace dodont::envs {
namespace {

std::vector<float> random_action(Rng& rng, int n) {
  std::vector<float> a(static_cast<size_t>(n));
  for (float& v : a) v = static_cast<float>(rng.uniform(-1.0, 1.0));
  return a;
}

// One episode's observations, concatenated, for seed and action seed.
std::vector<float> rollout(Env& env, uint64_t seed, uint64_t action_seed, int steps) {
  std::vector<float> out;
  auto obs = env.reset(seed);
  out.insert(out.end(), obs.begin(), obs.end());
  Rng rng(action_seed);
  for (int t = 0; t < steps; ++t) {
    obs = env.step(random_action(rng, env.action_dim()));
    out.insert(out.end(), obs.begin(), obs.end());
  }
  return out;
}

class EveryRobot : public ::testing::TestWithParam<Robot> {};

TEST_P(EveryRobot, ObservationSizesAreMetras) {
  Env env(load_robot(GetParam()));
  const int expected = GetParam() == Robot::kCheetah     ? 18
                       : GetParam() == Robot::kQuadruped ? 81
                                                         : 4;
  EXPECT_EQ(env.obs_dim(), expected);
  EXPECT_EQ(env.reset(1).size(), static_cast<size_t>(expected));
  EXPECT_EQ(env.step(std::vector<float>(static_cast<size_t>(env.action_dim()), 0.0f)).size(),
            static_cast<size_t>(expected));
  for (float v : env.observation()) EXPECT_TRUE(std::isfinite(v));
}

TEST_P(EveryRobot, EpisodeIs200StepsThenStepThrows) {
  Env env(load_robot(GetParam()));
  std::vector<float> zero(static_cast<size_t>(env.action_dim()), 0.0f);
  EXPECT_THROW(env.step(zero), EnvError);  // before reset
  env.reset(3);
  int steps = 0;
  while (!env.done()) {
    env.step(zero);
    ++steps;
  }
  EXPECT_EQ(steps, 200);
  EXPECT_EQ(env.steps(), 200);
  EXPECT_NEAR(env.mj_data()->time, 200 * env.spec().env_step_seconds(), 1e-9);
  EXPECT_THROW(env.step(zero), EnvError);
  env.reset(4);
  EXPECT_FALSE(env.done());
  EXPECT_EQ(env.steps(), 0);
}

// Offline datasets record longer episodes (ExORL / HILP: 1000 steps) of the same dynamics.
TEST_P(EveryRobot, EpisodeLengthOverridesTheSpecs) {
  Env env(load_robot(GetParam()), 230);
  EXPECT_EQ(env.episode_steps(), 230);
  std::vector<float> zero(static_cast<size_t>(env.action_dim()), 0.0f);
  env.reset(3);
  int steps = 0;
  while (!env.done()) {
    env.step(zero);
    ++steps;
  }
  EXPECT_EQ(steps, 230);
  EXPECT_THROW(env.step(zero), EnvError);
  EXPECT_EQ(Env(load_robot(GetParam()), 0).episode_steps(), env.spec().episode_steps);
  EXPECT_THROW(Env(load_robot(GetParam()), -1), EnvError);
}

TEST_P(EveryRobot, SameSeedSameTrajectoryBitForBit) {
  auto model = load_robot(GetParam());
  Env a(model), b(model);
  const int steps = GetParam() == Robot::kQuadruped ? 40 : 100;
  EXPECT_EQ(rollout(a, 7, 11, steps), rollout(b, 7, 11, steps));
  // Re-using an env after another episode changes nothing either.
  rollout(b, 8, 12, 5);
  EXPECT_EQ(rollout(a, 7, 11, steps), rollout(b, 7, 11, steps));
  // Another seed is another start.
  EXPECT_NE(rollout(a, 7, 11, 0), rollout(b, 9, 11, 0));
}

TEST_P(EveryRobot, ActionsMapOntoCtrlRangeAndBadActionsThrow) {
  Env env(load_robot(GetParam()));
  const mjModel* m = env.mj_model();
  env.reset(1);
  std::vector<float> a(static_cast<size_t>(env.action_dim()));
  for (size_t i = 0; i < a.size(); ++i) a[i] = i % 3 == 0 ? -1.0f : i % 3 == 1 ? 0.5f : 7.0f;
  env.step(a);
  for (int i = 0; i < m->nu; ++i) {
    double lo = m->actuator_ctrlrange[2 * i], hi = m->actuator_ctrlrange[2 * i + 1];
    double expected = i % 3 == 0 ? lo : i % 3 == 1 ? lo + 0.75 * (hi - lo) : hi;  // 7 clamps
    EXPECT_DOUBLE_EQ(env.mj_data()->ctrl[i], expected) << i;
  }
  a[0] = std::nanf("");
  EXPECT_THROW(env.step(a), EnvError);
  a.pop_back();
  EXPECT_THROW(env.step(a), EnvError);
}

TEST_P(EveryRobot, LegacyStepIsTheSamePhysicsAsMjStep) {
  Env env(load_robot(GetParam()));
  const mjModel* m = env.mj_model();
  env.reset(5);
  mjData* raw = mj_makeData(m);
  mj_copyData(raw, m, env.mj_data());
  Rng rng(6);
  for (int t = 0; t < 20; ++t) {
    auto a = random_action(rng, env.action_dim());
    env.step(a);
    for (int k = 0; k < env.spec().control_substeps * env.spec().action_repeat; ++k) {
      mju_copy(raw->ctrl, env.mj_data()->ctrl, m->nu);
      mj_step(m, raw);
    }
  }
  // Same operations regrouped; MuJoCo's two code paths may round the quadruped's quaternion
  // update one ulp apart, so "same" is 1e-9 after 20 env steps, not bit-exact.
  constexpr double kSamePhysics = 1e-9;
  for (int i = 0; i < m->nq; ++i) EXPECT_NEAR(raw->qpos[i], env.mj_data()->qpos[i], kSamePhysics);
  for (int i = 0; i < m->nv; ++i) EXPECT_NEAR(raw->qvel[i], env.mj_data()->qvel[i], kSamePhysics);
  mj_deleteData(raw);
}

TEST_P(EveryRobot, PositionIsTheTorsoGeom) {
  Env env(load_robot(GetParam()));
  env.reset(1);
  const mjtNum* p = env.mj_data()->geom_xpos + 3 * env.model().index().torso_geom;
  EXPECT_EQ(env.position().x, p[0]);
  EXPECT_EQ(env.position().y, p[1]);
}

INSTANTIATE_TEST_SUITE_P(Envs, EveryRobot,
                         ::testing::Values(Robot::kCheetah, Robot::kQuadruped, Robot::kPointMass),
                         [](const auto& param_info) { return robot_spec(param_info.param).name; });

TEST(CheetahReset, JointsInRangeRootSettledTimeZero) {
  Env env(load_robot(Robot::kCheetah));
  const mjModel* m = env.mj_model();
  std::vector<double> bshin;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    auto obs = env.reset(seed);
    const mjData* d = env.mj_data();
    EXPECT_EQ(d->time, 0.0);
    for (int i = 0; i < m->nu; ++i) EXPECT_EQ(d->ctrl[i], 0.0);
    // After 2 s of settling the legs are still within their ranges (soft limits allow a little)
    // and the torso rests near the ground: rootz is measured from the start height 0.7 m.
    for (int j = 3; j < 9; ++j) {
      EXPECT_GE(d->qpos[j], m->jnt_range[2 * j] - 0.1) << j;
      EXPECT_LE(d->qpos[j], m->jnt_range[2 * j + 1] + 0.1) << j;
    }
    EXPECT_GT(d->qpos[1], -0.7);
    EXPECT_LT(d->qpos[1], 0.0);
    EXPECT_LT(std::abs(d->qpos[0]), 1.0);  // the settle does not walk far
    // Global x is in the observation (METRA's 18-D, not DMC's 17-D).
    EXPECT_EQ(obs[0], static_cast<float>(d->qpos[0]));
    bshin.push_back(d->qpos[4]);
  }
  // The joint draw is random: 20 seeds give 20 different leg poses.
  std::sort(bshin.begin(), bshin.end());
  EXPECT_EQ(std::adjacent_find(bshin.begin(), bshin.end()), bshin.end());
}

TEST(QuadrupedReset, NearlyUprightAtOriginJustAboveTheFloor) {
  Env env(load_robot(Robot::kQuadruped));
  const mjModel* m = env.mj_model();
  for (uint64_t seed = 0; seed < 20; ++seed) {
    auto obs = env.reset(seed);
    mjData* d = env.mj_data();
    EXPECT_EQ(d->qpos[0], 0.0);
    EXPECT_EQ(d->qpos[1], 0.0);
    // normalise((1,0,0,0) + 0.02 N): 5 sigma bounds on the quaternion's vector part.
    for (int i = 4; i < 7; ++i) EXPECT_LT(std::abs(d->qpos[i]), 0.1);
    EXPECT_NEAR(mju_norm(d->qpos + 3, 4), 1.0, 1e-12);
    for (int i = 7; i < m->nq; ++i) EXPECT_EQ(d->qpos[i], 0.0);
    for (int i = 0; i < m->nv; ++i) EXPECT_EQ(d->qvel[i], 0.0);
    EXPECT_EQ(d->ncon, 0);
    // The lowest contact-free height on the 1 cm grid: toes reach 0.52 m below the level torso,
    // a little more when it tilts.
    EXPECT_GT(d->qpos[2], 0.5);
    EXPECT_LT(d->qpos[2], 0.65);
    EXPECT_GT(obs[quadruped_obs::kTorsoUpright], 0.98f);
    EXPECT_EQ(obs[quadruped_obs::kXyz + 2], static_cast<float>(d->qpos[2]));
    // One centimetre lower touches the floor.
    d->qpos[2] -= 0.01;
    mj_forward(m, d);
    EXPECT_GT(d->ncon, 0);
  }
}

TEST(PointMassReset, StartsInTheSmallSquareAtRest) {
  Env env(load_robot(Robot::kPointMass));
  for (uint64_t seed = 0; seed < 50; ++seed) {
    auto obs = env.reset(seed);
    EXPECT_LE(std::abs(obs[0]), kPointMassStartHalfWidth);
    EXPECT_LE(std::abs(obs[1]), kPointMassStartHalfWidth);
    EXPECT_EQ(obs[2], 0.0f);
    EXPECT_EQ(obs[3], 0.0f);
  }
}

TEST(QuadrupedObservation, LayoutMatchesTheDocumentedRanges) {
  Env env(load_robot(Robot::kQuadruped));
  env.reset(1);
  Rng rng(2);
  for (int t = 0; t < 10; ++t) env.step(random_action(rng, 12));
  auto obs = env.observation();
  const mjData* d = env.mj_data();
  const ModelIndex& ix = env.model().index();
  namespace q = quadruped_obs;
  for (int i = 0; i < 16; ++i) {
    EXPECT_EQ(obs[static_cast<size_t>(q::kJointPos + i)], static_cast<float>(d->qpos[7 + i]));
    EXPECT_EQ(obs[static_cast<size_t>(q::kJointVel + i)], static_cast<float>(d->qvel[6 + i]));
  }
  for (int i = 0; i < 12; ++i) {
    EXPECT_EQ(obs[static_cast<size_t>(q::kActivation + i)], static_cast<float>(d->act[i]));
  }
  EXPECT_EQ(obs[q::kTorsoVelocity], static_cast<float>(d->sensordata[ix.velocimeter]));
  EXPECT_EQ(obs[q::kImu + 3], static_cast<float>(d->sensordata[ix.imu_gyro]));
  // Standing on its toes, the front-left toe force is arcsinh-compressed and non-zero.
  EXPECT_EQ(obs[q::kForceTorque], static_cast<float>(std::asinh(d->sensordata[ix.toe_force[0]])));
  EXPECT_EQ(obs[q::kForceTorque + 12],
            static_cast<float>(std::asinh(d->sensordata[ix.toe_torque[0]])));
}

TEST(PointMass, FullThrottleRightMovesRightAndIsBounded) {
  Env env(load_robot(Robot::kPointMass));
  env.reset(1);
  double x0 = env.position().x;
  std::vector<float> right = {1.0f, 0.0f};
  while (!env.done()) env.step(right);
  // Top speed 2 m/s over 4 s, minus the ~1 s spin-up: between 5 and 8 m.
  EXPECT_GT(env.position().x - x0, 5.0);
  EXPECT_LT(env.position().x - x0, 8.0);
  EXPECT_NEAR(env.observation()[2], 2.0, 0.05);
}

}  // namespace
}  // namespace dodont::envs

namespace dodont::envs {
namespace {

TEST(Quadruped, StandsThroughAnEpisodeAtZeroAction) {
  // Zero action = the middle of every servo range: the legs must carry the 107 kg body.
  Env env(load_robot(Robot::kQuadruped));
  env.reset(1);
  std::vector<float> zero(12, 0.0f);
  while (!env.done()) env.step(zero);
  EXPECT_GT(env.observation()[quadruped_obs::kTorsoUpright], 0.95f);
  EXPECT_GT(env.observation()[quadruped_obs::kXyz + 2], 0.4f);
  EXPECT_LT(std::hypot(env.position().x, env.position().y), 0.2);
  EXPECT_EQ(env.simulation_warnings(), 0);
}

}  // namespace
}  // namespace dodont::envs

namespace dodont::envs {
namespace {

// The stock dm_control protocol (HILP's offline data): the cheetah resets as under METRA and its
// observation is METRA's without rootx; one env step is one control step; episodes are 1000 steps.
TEST(StockDmcProtocol, CheetahIsMetrasWithoutRootxAtActionRepeatOne) {
  auto model = load_robot(Robot::kCheetah);
  Env metra(model), stock(model, 0, Protocol::kStockDmc);
  EXPECT_EQ(stock.obs_dim(), 17);
  EXPECT_EQ(stock.action_repeat(), 1);
  EXPECT_DOUBLE_EQ(stock.env_step_seconds(), 0.01);
  EXPECT_EQ(stock.episode_steps(), 1000);
  EXPECT_EQ(metra.obs_dim(), 18);
  const std::span<const float> reset = metra.reset(4);
  const std::vector<float> full(reset.begin(), reset.end());
  const std::span<const float> cut = stock.reset(4);
  EXPECT_EQ(std::vector<float>(full.begin() + 1, full.end()),
            std::vector<float>(cut.begin(), cut.end()));
  const std::vector<float> a(6, 0.5f);
  metra.step(a);
  stock.step(a);
  EXPECT_DOUBLE_EQ(stock.mj_data()->time, 0.01);
  EXPECT_DOUBLE_EQ(metra.mj_data()->time, 0.02);
}

// The quadruped resets in any orientation (DMC's Move task; METRA's stays near upright), and its
// observation is METRA's of the same state without the torso's xyz.
TEST(StockDmcProtocol, QuadrupedStartsInAnyOrientationWithoutTheTorsoPosition) {
  auto model = load_robot(Robot::kQuadruped);
  Env metra(model), stock(model, 0, Protocol::kStockDmc);
  ASSERT_EQ(stock.obs_dim(), 78);
  int upside_down = 0;
  for (uint64_t seed = 0; seed < 40; ++seed) {
    stock.reset(seed);
    if (task_reward(Task::kQuadrupedUpright, *model, stock.mj_data()) < 0.5) ++upside_down;
    metra.reset(seed);
    EXPECT_GT(task_reward(Task::kQuadrupedUpright, *model, metra.mj_data()), 0.99);
  }
  EXPECT_GT(upside_down, 5);  // about half of uniform orientations point the torso down
  const mjData* s = stock.mj_data();
  mjData* m = metra.mj_data();
  mju_copy(m->qpos, s->qpos, model->mj()->nq);
  mju_copy(m->qvel, s->qvel, model->mj()->nv);
  mju_copy(m->act, s->act, model->mj()->na);
  metra.refresh_observation();
  const std::span<const float> full = metra.observation(), cut = stock.observation();
  EXPECT_EQ(std::vector<float>(full.begin() + 3, full.end()),
            std::vector<float>(cut.begin(), cut.end()));
}

TEST(StockDmcProtocol, ThePointMassHasNone) {
  EXPECT_THROW(Env(load_robot(Robot::kPointMass), 0, Protocol::kStockDmc), EnvError);
}

}  // namespace
}  // namespace dodont::envs
