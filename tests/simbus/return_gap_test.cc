// The bus reaches the trainer's return: one synthetic policy in the trainer's cheetah env (float)
// and through dodont-run's live loop on the lockstep simbus (16x8 integers, MIT fields), from the
// same reset, summed over the same 200-step episode (tools/simbus/return_gap.h).
//
// Tolerance: |bus - env| <= 5% of the env return + 0.01. What differs on the bus is small per
// step: the exported policy's actions (held-out max |da| < 0.02 of [-1, 1], asserted), encoder
// codes (16-bit p: 0.4 mrad, 12-bit v: 0.024 rad/s), quantised gains (12-bit kp, kd: <= 0.3%),
// and the 2 ms between a reply and the command computed from it. Over 4 s these perturbations
// move the small returns of random policies (which mostly settle into a posture) by a few %.
// Measured with the profile's motors (torque limits = the model's gears), policy seeds 1-6 x the
// two skills below: position mode 0.8-4.3 % (one 6.9 %, one 35 % of a 0.08 return); torque mode
// at weight gain 0.8 0.2-2.8 % (one 13.5 % of a 0.07 return, 0.009 absolute, which is what the
// absolute term is for). At the default gain 1.5 torque-mode policies drive the gears to 97 % and
// flail: their returns move by up to 100 % under the same perturbations, and in the trainer's env
// alone by 41 % when it observes 2 ms late, so they measure chaos, not the bus. A different skill
// changes the return by far more than the tolerance, so the check tells policies apart.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "return_gap.h"

namespace dodont::simbus {
namespace {

std::string profile_path() {
  const char* dir = std::getenv("DODONT_SOURCE_DIR");
  return std::string(dir != nullptr ? dir : ".") + "/models/profiles/cheetah.json";
}

double tolerance(double env_return) {
  return 0.05 * std::fabs(env_return) + 0.01;
}

// Torque-mode policies at weight gain 0.8 (see above).
constexpr double kTorqueGain = 0.8;

ReturnGapResult run(uint64_t policy_seed, std::vector<double> skill, bool torque = false) {
  ReturnGapOptions o;
  o.profile_path = profile_path();
  o.policy_seed = policy_seed;
  o.torque = torque;
  if (torque) o.policy_gain = kTorqueGain;
  o.skill = std::move(skill);
  ReturnGapResult r;
  std::string error;
  EXPECT_TRUE(compare_returns(o, &r, &error)) << error;
  std::printf(
      "%s policy %llu z (%.1f, %.1f): env %.4f (2 ms late %.4f, native 10 ms %.4f), bus "
      "%.4f, gap %+.4f, tolerance %.4f\n",
      torque ? "torque" : "position", static_cast<unsigned long long>(policy_seed), o.skill[0],
      o.skill[1], r.env_return, r.env_delayed_return, r.env_native_return, r.bus_return, r.gap(),
      tolerance(r.env_return));
  return r;
}

void expect_same_return(const ReturnGapResult& r) {
  EXPECT_EQ(r.episode_steps, 200);
  EXPECT_EQ(r.rewards, 400);  // 200 env steps x action repeat 2
  EXPECT_GE(r.runner_steps, 200u);
  EXPECT_EQ(r.violations, 0u);
  EXPECT_EQ(r.fallback_steps, 0u);
  EXPECT_LT(r.export_action_error, 0.02);
  EXPECT_GT(r.max_abs_action, 0.3);  // the policy drives the joints, not just holds them
  EXPECT_GT(r.env_return, 0.0);
  EXPECT_LE(std::fabs(r.gap()), tolerance(r.env_return));
}

TEST(ReturnGap, BusReturnMatchesTheTrainerEnvWithinTolerance) {
  const ReturnGapResult a = run(1, {0.6, -0.8});
  expect_same_return(a);
  const ReturnGapResult b = run(5, {0.6, -0.8});
  expect_same_return(b);
}

// The trainer's native cheetah actuation: t = gear * a (clamped to the profile's torque limits on
// both sides), kp = kd = 0 on the wire. Action errors weigh more here (0.01 of a unit action is
// 1.2 N m on a 120 gear).
TEST(ReturnGap, TorqueModeBusReturnMatchesTheTrainerEnvWithinTolerance) {
  expect_same_return(run(1, {0.6, -0.8}, true));
  expect_same_return(run(5, {0.6, -0.8}, true));
}

TEST(ReturnGap, AnotherSkillGivesAReturnOutsideTheTolerance) {
  const ReturnGapResult a = run(2, {0.6, -0.8}, true);
  const ReturnGapResult c = run(2, {-0.6, 0.8}, true);
  expect_same_return(c);
  EXPECT_GT(std::fabs(a.env_return - c.env_return), 10 * tolerance(a.env_return));
  EXPECT_GT(std::fabs(a.bus_return - c.env_return), tolerance(c.env_return));
}

TEST(ReturnGap, PhysicsStepThatDoesNotDivideTheControlStepIsOneClearError) {
  ReturnGapOptions o;
  o.profile_path = profile_path();
  o.physics_dt_s = 0.0003;  // does not divide the 10 ms control step
  ReturnGapResult r;
  std::string error;
  EXPECT_FALSE(compare_returns(o, &r, &error));
  EXPECT_NE(error.find("physics step"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
}

}  // namespace
}  // namespace dodont::simbus
