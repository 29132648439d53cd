// The runner's stages alone (firmware_host/runner/): the observation map on known feedback gives
// known s16 codes, the skill source's fixed, goal and controller skills, the action map's clamps
// to the limiter's codes, and the safety stage tripping and recovering with its monitor. Every
// step-time call allocates nothing. runner_test.cc tests them composed, through Runner.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <string>
#include <vector>

#include "bridge/bridge.h"
#include "dodont/model_writer.h"
#include "profile/profile.h"
#include "runner/action_map.h"
#include "runner/observation_map.h"
#include "runner/safety_stage.h"
#include "runner/skill_source.h"
#include "runner_fixtures.h"
#include "runner_models.h"

#if defined(DODONT_COUNT_ALLOCATIONS)
#include "support/allocation_counter.h"
#endif

namespace dodont::runner {
namespace {

using fixtures::load;
using fixtures::source_dir;

// The cheetah with MIT ranges whose code steps are powers of two, so that every map of the test
// models' observation scales (q 2^-13 rad, qd 2^-9 rad/s) is exact: q code = p - 32767, qd code =
// v - 2047, tau (at 2^-7 N m) code = t - 2047. Its body fields q:rootx and qd:rootz hold exactly
// +-32767 steps of 2^-10 m and 2^-9 m/s, so their codes are the raw values.
profile::RobotProfile exact_profile() {
  profile::RobotProfile p = load("cheetah.json");
  for (int i = 0; i < p.motor_count; ++i) {
    profile::MotorProfile& m = p.motors[static_cast<size_t>(i)];
    m.ranges.p_max = 65535.0f / 16384;  // 2 p_max / (2^16 - 1) = 2^-13
    m.ranges.v_max = 4095.0f / 1024;    // 2 v_max / (2^12 - 1) = 2^-9
    m.ranges.t_max = 4095.0f / 256;     // 2 t_max / (2^12 - 1) = 2^-7
    m.direction = 1;
    m.offset_rad = 0;
  }
  p.body.fields[static_cast<size_t>(p.body.find_field("q:rootx"))].range = 32767.0f / 1024;
  p.body.fields[static_cast<size_t>(p.body.find_field("qd:rootz"))].range = 32767.0f / 512;
  return p;
}

// A model file loaded in place, with its runtime state on an aligned arena.
struct Loaded : fixtures::Loaded {
  std::vector<uint64_t> arena;
  State state{};
};
void load_bytes(const std::vector<uint8_t>& bytes, Loaded* l) {
  fixtures::load_bytes(bytes, l);
  if (::testing::Test::HasFatalFailure()) return;
  l->arena.assign(static_cast<size_t>(l->model.arena_bytes / 8 + 16), 0);
  uint8_t* base = reinterpret_cast<uint8_t*>(l->arena.data());
  uint8_t* aligned = base + ((64 - reinterpret_cast<uintptr_t>(base) % 64) % 64);
  Error err{};
  ASSERT_EQ(state_init(l->model, aligned, static_cast<size_t>(l->model.arena_bytes),
                       KernelChoice::kReference, &l->state, &err),
            Status::kOk)
      << err.message;
}

uint32_t graph(const Loaded& l, const char* name) {
  return model_find_graph(l.model, name);
}

// The policy's skill input of the test models: two elements at 2^-14.
SkillInput skill_input(std::vector<double> zero_point = {0, 0}) {
  SkillInput z;
  z.n = 2;
  z.q.scale = {1.0 / 16384, 1.0 / 16384};
  z.q.zero_point = std::move(zero_point);
  return z;
}

// Replies with the given raw p per motor (32767 for the rest) and v, t; allocates nothing.
std::array<mit::ReplyRaw, profile::kMaxMotors> replies(std::initializer_list<int> p, int v = 2047,
                                                       int t = 2047) {
  std::array<mit::ReplyRaw, profile::kMaxMotors> fb{};
  for (size_t i = 0; i < fb.size(); ++i) {
    fb[i].motor_id = static_cast<uint8_t>(i + 1);
    fb[i].p = static_cast<uint16_t>(i < p.size() ? p.begin()[i] : 32767);
    fb[i].v = static_cast<uint16_t>(v);
    fb[i].t = static_cast<uint16_t>(t);
  }
  return fb;
}

// ---- observation map ----

TEST(ObservationMap, KnownFeedbackGivesKnownCodes) {
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(load_bytes(testing::runner_test_model(false, 0.0f), &l));
  profile::RobotProfile prof = exact_profile();
  prof.motors[1].direction = -1;    // a mirrored motor: joint = -motor + offset
  prof.motors[1].offset_rad = 0.5;  // 4096 steps of 2^-13
  ObservationMap obs;
  std::string error;
  ASSERT_TRUE(obs.configure(l.model, prof, nullptr, &error)) << error;
  EXPECT_EQ(obs.size(), 12);  // the default layout: q of every motor, then qd
  EXPECT_EQ(obs.body_count(), 0);
  EXPECT_EQ(obs.body_fields(), 0);
  EXPECT_EQ(obs.field(0), Field::kQ);
  EXPECT_EQ(obs.field(6), Field::kQd);
  ObsInput in;
  ASSERT_TRUE(obs.bind(l.model, graph(l, "policy"), 0, 0, &in, &error)) << error;

  std::array<mit::ReplyRaw, profile::kMaxMotors> fb =
      replies({32767 + 1000, 40000, 0, 65535, 32767, 12345});
  const int v[6] = {2047, 4095, 0, 2047 + 300, 2047 - 300, 1};
  for (int i = 0; i < 6; ++i) fb[static_cast<size_t>(i)].v = static_cast<uint16_t>(v[i]);
  std::array<int16_t, kMaxObs> out{};
  obs.map({fb.data(), nullptr, nullptr}, in, out.data());
  // motor 1 (mirrored, offset 4096 steps): q = 36864 - p, qd = 2048 - v; 65535 clamps to 32767
  const int16_t want[12] = {1000, 36864 - 40000, -32767, 32767, 0,    12345 - 32767,
                            0,    2048 - 4095,   -2047,  300,   -300, 1 - 2047};
  for (int k = 0; k < 12; ++k) EXPECT_EQ(out[static_cast<size_t>(k)], want[k]) << "element " << k;
}

// Body-state fields and servo activations next to motor fields, each with its own map.
TEST(ObservationMap, BodyStateAndServoElements) {
  const std::vector<std::string> layout = {"q:bthigh", "act:s_front", "q:rootx",
                                           "qd:rootz", "tau:ffoot",   "qd:bshin"};
  const std::vector<float> scale = {1.0f / 8192, 1.0f / 65536, 1.0f / 1024,
                                    1.0f / 512,  1.0f / 128,   1.0f / 512};
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(
      load_bytes(testing::runner_test_model(false, 0.0f, 6, 6, 10000000,
                                            [&](ModelWriter& w) {
                                              w.set_array_string("runner.observation", layout);
                                              w.set_array_f32("policy.input0.scale", scale);
                                            }),
                 &l));
  const profile::RobotProfile prof = exact_profile();
  const std::vector<std::string> servos = {"s_back", "s_front"};
  ObservationMap obs;
  std::string error;
  ASSERT_TRUE(obs.configure(l.model, prof, &servos, &error)) << error;
  EXPECT_EQ(obs.body_count(), 2);
  EXPECT_EQ(obs.body_fields(), prof.body.field_count());
  EXPECT_EQ(obs.servo_count(), 2);
  EXPECT_EQ(obs.field(1), Field::kAct);
  EXPECT_EQ(obs.field(2), Field::kBody);
  EXPECT_EQ(obs.field(4), Field::kTau);
  ObsInput in;
  ASSERT_TRUE(obs.bind(l.model, graph(l, "policy"), 0, 0, &in, &error)) << error;

  std::array<mit::ReplyRaw, profile::kMaxMotors> fb = replies({32767 - 20}, 2047 + 7, 2047);
  fb[5].t = 2047 + 99;  // ffoot
  std::array<int16_t, body_state::kMaxFields> body{};
  body[static_cast<size_t>(prof.body.find_field("q:rootx"))] = -1234;
  body[static_cast<size_t>(prof.body.find_field("qd:rootz"))] = 32767;
  std::array<int32_t, kMaxServos> act{};
  act[1] = 1 << 18;  // s_front: 0.25 in Q20 -> 16384 steps of 2^-16
  std::array<int16_t, kMaxObs> out{};
  obs.map({fb.data(), body.data(), act.data()}, in, out.data());
  const int16_t want[6] = {-20, 16384, -1234, 32767, 99, 7};
  for (int k = 0; k < 6; ++k) EXPECT_EQ(out[static_cast<size_t>(k)], want[k]) << layout[k];
  act[1] = -(1 << 20);  // -1.0: -65536 steps, clamped to the s16 code
  obs.map({fb.data(), body.data(), act.data()}, in, out.data());
  EXPECT_EQ(out[1], INT16_MIN);
}

TEST(ObservationMap, RefusalsAreOneLineNamingTheElement) {
  const profile::RobotProfile prof = exact_profile();
  const auto refused = [&](const std::vector<std::string>& layout, const std::vector<float>& scale,
                           const std::string& want) {
    Loaded l;
    ASSERT_NO_FATAL_FAILURE(load_bytes(
        testing::runner_test_model(false, 0.0f, static_cast<uint32_t>(layout.size()), 6, 10000000,
                                   [&](ModelWriter& w) {
                                     w.set_array_string("runner.observation", layout);
                                     if (!scale.empty())
                                       w.set_array_f32("policy.input0.scale", scale);
                                   }),
        &l));
    ObservationMap obs;
    ObsInput in;
    std::string error;
    const bool ok = obs.configure(l.model, prof, nullptr, &error) &&
                    obs.bind(l.model, graph(l, "policy"), 0, 0, &in, &error);
    EXPECT_FALSE(ok) << want;
    EXPECT_NE(error.find(want), std::string::npos) << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  };
  refused({"q:bthigh", "xpos:torso:0"}, {},
          "runner.observation[1] 'xpos:torso:0': neither a motor's feedback");
  refused({"q:bthigh", "act:s_front"}, {}, "runner.observation[1] 'act:s_front': neither");
  // q:rootx holds +-32 m; a scale of 2^-9 m represents +-64 m
  refused({"q:bthigh", "q:rootx"}, {1.0f / 8192, 1.0f / 512},
          "runner.observation[1] 'q:rootx': body_state range +-31.999 m cannot hold "
          "policy.input0[1]'s calibrated range +-64 m");
}

// An input holding [s, s'] gets s' at its offset; the elements before it are not written.
TEST(ObservationMap, WriteFillsTheGraphInputFromItsOffset) {
  const std::vector<float> s = testing::runner_obs_scale(12);
  std::vector<float> ss = s;
  ss.insert(ss.end(), s.begin(), s.end());
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(load_bytes(
      testing::runner_test_model(false, 0.0f, 12, 6, 10000000,
                                 [&](ModelWriter& w) {
                                   testing::add_linear_graph(
                                       w, "safety", std::vector<int8_t>(24, 1), ss, {1.0f / 8192});
                                 }),
      &l));
  const profile::RobotProfile prof = exact_profile();
  ObservationMap obs;
  ObsInput second;
  std::string error;
  ASSERT_TRUE(obs.configure(l.model, prof, nullptr, &error)) << error;
  ASSERT_TRUE(obs.bind(l.model, graph(l, "safety"), 0, 12, &second, &error)) << error;
  EXPECT_EQ(second.offset, 12u);
  int16_t* input = static_cast<int16_t*>(graph_input(l.model, l.state, graph(l, "safety"), 0));
  for (int k = 0; k < 24; ++k) input[k] = 77;
  const auto fb = replies({32767 + 5, 32767 + 6, 32767 + 7, 32767 + 8, 32767 + 9, 32767 + 10});
  EXPECT_EQ(obs.write(l.model, l.state, {fb.data(), nullptr, nullptr}, second), input);
  for (int k = 0; k < 12; ++k) EXPECT_EQ(input[k], 77) << k;
  for (int k = 0; k < 6; ++k) EXPECT_EQ(input[12 + k], 5 + k) << k;
  for (int k = 6; k < 12; ++k) EXPECT_EQ(input[12 + k], 0) << k;
}

// ---- skill source ----

TEST(SkillSource, FixedSkillIsQuantisedOnceAndHeld) {
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(load_bytes(testing::runner_test_model(false, 0.0f), &l));
  const SkillInput z = skill_input({0, 10});
  SkillSource skills;
  NamedSkills named;
  std::string error;
  SkillOptions o;
  o.skill = {0.5, -0.25};
  ASSERT_TRUE(skills.configure(l.model, z, o, &named, &error)) << error;
  EXPECT_EQ(skills.mode(), SkillMode::kFixed);
  EXPECT_EQ(skills.size(), 2);
  EXPECT_EQ(skills.z()[0], 8192);
  EXPECT_EQ(skills.z()[1], -4096 + 10);
  EXPECT_EQ(named.names, (std::vector<std::string>{"forward", "stand"}));
  ObservationMap obs;  // a fixed skill reads no observation
  ASSERT_TRUE(skills.select(l.model, l.state, obs, {}, 0));
  EXPECT_EQ(skills.z()[0], 8192);

  o.skill.clear();
  o.skill_name = "forward";  // 0.7, -0.7: round(0.7 * 16384) = 11469
  ASSERT_TRUE(skills.configure(l.model, z, o, &named, &error)) << error;
  EXPECT_EQ(skills.z()[0], 11469);
  EXPECT_EQ(skills.z()[1], -11469 + 10);
  o.skill_name.clear();  // neither: zeros, the zero point's codes
  ASSERT_TRUE(skills.configure(l.model, z, o, &named, &error)) << error;
  EXPECT_EQ(skills.z()[0], 0);
  EXPECT_EQ(skills.z()[1], 10);

  o.skill_name = "moonwalk";
  EXPECT_FALSE(skills.configure(l.model, z, o, &named, &error));
  EXPECT_EQ(error, "--skill moonwalk: the model names no such skill (has: forward, stand)");
  o.skill_name.clear();
  o.skill = {1, 2, 3};
  EXPECT_FALSE(skills.configure(l.model, z, o, &named, &error));
  EXPECT_EQ(error, "--skill has 3 values, the policy's skill dimension is 2");
}

// phi_k = observation element k exactly (weight 16, then / 16; output scale = input scale), so
// z = normalise(g - x) over the goal indices 0, 1: a 3-4-5 triangle gives (0.6, 0.8).
std::vector<uint8_t> goal_model() {
  std::vector<int8_t> w(24, 0);
  w[0] = 16;
  w[12 + 1] = 16;
  return testing::runner_test_model(false, 0.0f, 12, 6, 10000000, [&](ModelWriter& mw) {
    testing::add_linear_graph(mw, "phi", w, testing::runner_obs_scale(12),
                              {1.0f / 8192, 1.0f / 8192});
  });
}

TEST(SkillSource, GoalIsTheNormalisedPhiDifference) {
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(load_bytes(goal_model(), &l));
  const profile::RobotProfile prof = exact_profile();
  ObservationMap obs;
  SkillSource skills;
  NamedSkills named;
  std::string error;
  SkillOptions o;
  o.mode = SkillMode::kGoal;
  o.goal = {4000.0 / 8192, 4000.0 / 8192};  // codes 4000, 4000
  const SkillInput z = skill_input();
  ASSERT_TRUE(obs.configure(l.model, prof, nullptr, &error)) << error;
  ASSERT_TRUE(skills.configure(l.model, z, o, &named, &error)) << error;
  ASSERT_TRUE(
      skills.configure_mode(l.model, obs, graph(l, "phi"), graph(l, "controller"), z, o, &error))
      << error;
  // x = (1000, 0): g - x = (3000, 4000), |.| = 5000 -> z = (0.6, 0.8) * 16384, rounded
  auto fb = replies({32767 + 1000, 32767});
  ASSERT_TRUE(skills.select(l.model, l.state, obs, {fb.data(), nullptr, nullptr}, 0));
  EXPECT_EQ(skills.z()[0], 9830);
  EXPECT_EQ(skills.z()[1], 13107);
  // x = (4000, 8000): (0, -4000) -> (0, -1)
  fb = replies({32767 + 4000, 32767 + 8000});
  ASSERT_TRUE(skills.select(l.model, l.state, obs, {fb.data(), nullptr, nullptr}, 1));
  EXPECT_EQ(skills.z()[0], 0);
  EXPECT_EQ(skills.z()[1], -16384);
  // at the goal phi(g) == phi(s): the previous z is kept
  fb = replies({32767 + 4000, 32767 + 4000});
  EXPECT_FALSE(skills.select(l.model, l.state, obs, {fb.data(), nullptr, nullptr}, 2));
  EXPECT_EQ(skills.z()[1], -16384);

  o.goal = {0.1, 0.2, 0.3};
  EXPECT_FALSE(skills.configure_mode(l.model, obs, graph(l, "phi"), format::kNone, z, o, &error));
  EXPECT_EQ(error, "--goal has 3 values, the model's runner.goal_indices 2");
  EXPECT_FALSE(skills.configure_mode(l.model, obs, format::kNone, format::kNone, z, o, &error));
  EXPECT_EQ(error, "--goal needs a 'phi' graph in the model");
}

// z_k = observation element k (output scale = the skill input's), chosen every K = 3 steps.
TEST(SkillSource, ControllerChoosesEveryKSteps) {
  std::vector<int8_t> w(24, 0);
  w[0] = 16;
  w[12 + 1] = 16;
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(load_bytes(
      testing::runner_test_model(false, 0.0f, 12, 6, 10000000,
                                 [&](ModelWriter& mw) {
                                   testing::add_linear_graph(mw, "controller", w,
                                                             testing::runner_obs_scale(12),
                                                             {1.0f / 16384, 1.0f / 16384});
                                   mw.set_u32("runner.controller_interval", 3);
                                 }),
      &l));
  const profile::RobotProfile prof = exact_profile();
  ObservationMap obs;
  SkillSource skills;
  NamedSkills named;
  std::string error;
  SkillOptions o;
  o.mode = SkillMode::kController;
  const SkillInput z = skill_input();
  ASSERT_TRUE(obs.configure(l.model, prof, nullptr, &error)) << error;
  ASSERT_TRUE(skills.configure(l.model, z, o, &named, &error)) << error;
  ASSERT_TRUE(
      skills.configure_mode(l.model, obs, format::kNone, graph(l, "controller"), z, o, &error))
      << error;
  for (int s = 0; s < 8; ++s) {
    const auto fb = replies({32767 + 100 * s, 32767 - 10 * s});
    ASSERT_TRUE(skills.select(l.model, l.state, obs, {fb.data(), nullptr, nullptr},
                              static_cast<uint64_t>(s)));
    const int chosen = s - s % 3;  // the last multiple of K
    EXPECT_EQ(skills.z()[0], 100 * chosen) << "step " << s;
    EXPECT_EQ(skills.z()[1], -10 * chosen) << "step " << s;
  }
  o.goal = {1, 2};
  EXPECT_FALSE(
      skills.configure_mode(l.model, obs, format::kNone, graph(l, "controller"), z, o, &error));
  EXPECT_EQ(error, "this controller takes no goal: --goal does not apply");
}

// ---- action map ----

// The commands the bridge's raw limiter would leave unchanged.
void expect_inside_the_limiter(const profile::RobotProfile& prof, const mit::CommandRaw* cmd) {
  for (int i = 0; i < prof.motor_count; ++i) {
    mit::CommandRaw c = cmd[i];
    EXPECT_EQ(bridge::enforce_raw(bridge::raw_limits(prof.motors[static_cast<size_t>(i)]), &c), 0u)
        << "motor " << i;
  }
}

TEST(ActionMap, PositionTargetsClampToTheLimiterCodes) {
  Loaded l;  // q_des = centre + 10 rad * a: a = +-1 is far outside every joint's limits
  ASSERT_NO_FATAL_FAILURE(load_bytes(testing::runner_test_model(false, 0.0f, 12, 6, 10000000,
                                                                [](ModelWriter& w) {
                                                                  w.set_array_f32(
                                                                      "runner.action_scale_rad",
                                                                      std::vector<float>(6, 10.0f));
                                                                }),
                                     &l));
  const profile::RobotProfile prof = load("cheetah.json");
  ActionSpec spec;
  ActionMap actions;
  std::string error;
  ASSERT_TRUE(read_action_spec(l.model, prof, &spec, &error)) << error;
  EXPECT_EQ(spec.mode, ActionMode::kPosition);
  ASSERT_TRUE(actions.configure(l.model, prof, spec, graph(l, "policy"), 10000000, &error))
      << error;
  EXPECT_EQ(actions.size(), 6);
  const auto fb = replies({});
  std::array<mit::CommandRaw, profile::kMaxMotors> out{};
  for (const int16_t a : {int16_t{INT16_MAX}, int16_t{INT16_MIN}}) {
    const std::array<int16_t, 6> action = {a, a, a, a, a, a};
    EXPECT_EQ(actions.apply(action.data(), fb.data(), out.data()), 6);  // every target clamped
    expect_inside_the_limiter(prof, out.data());
    for (int i = 0; i < 6; ++i) {
      const profile::MotorProfile& m = prof.motors[static_cast<size_t>(i)];
      const bridge::RawLimits rl = bridge::raw_limits(m);
      const mit::CommandRaw& c = out[static_cast<size_t>(i)];
      EXPECT_EQ(c.p, a > 0 ? rl.p_hi : rl.p_lo) << "motor " << i;  // the limit's own code
      EXPECT_EQ(c.v, 2047);                                        // v = 0
      EXPECT_EQ(c.t, 2047);                                        // t = 0
      const mit::Command real = mit::dequantize(m.ranges, c);
      EXPECT_NEAR(real.kp, m.default_kp, m.ranges.kp_max / 4095);  // the profile's gains
      EXPECT_NEAR(real.kd, m.default_kd, m.ranges.kd_max / 4095);
    }
  }
  const std::array<int16_t, 6> zero{};  // the centre of every joint's range: nothing clamped
  EXPECT_EQ(actions.apply(zero.data(), fb.data(), out.data()), 0);
  for (int i = 0; i < 6; ++i) {
    const profile::MotorProfile& m = prof.motors[static_cast<size_t>(i)];
    const double centre = 0.5 * (double{m.position_min_rad} + m.position_max_rad);
    EXPECT_NEAR(mit::dequantize(m.ranges, out[static_cast<size_t>(i)]).p, centre,
                2.0 * m.ranges.p_max / 65535)
        << "motor " << i;
  }
}

TEST(ActionMap, TorquesClampToTheTorqueLimitAndDampingHoldsTheMeasuredPosition) {
  Loaded l;  // t_ff = 1000 N m * a: beyond every motor's torque limit
  ASSERT_NO_FATAL_FAILURE(
      load_bytes(testing::runner_test_model(false, 0.0f, 12, 6, 10000000,
                                            [](ModelWriter& w) {
                                              w.set_string("runner.action_mode", "torque");
                                              w.set_array_f32("runner.action_scale_nm",
                                                              std::vector<float>(6, 1000.0f));
                                            }),
                 &l));
  const profile::RobotProfile prof = load("cheetah.json");
  ActionSpec spec;
  ActionMap actions;
  std::string error;
  ASSERT_TRUE(read_action_spec(l.model, prof, &spec, &error)) << error;
  ASSERT_TRUE(actions.configure(l.model, prof, spec, graph(l, "policy"), 10000000, &error))
      << error;
  EXPECT_EQ(actions.mode(), ActionMode::kTorque);
  const auto fb = replies({0, 65535, 32767, 30000, 35000, 1});  // some outside the joint limits
  std::array<mit::CommandRaw, profile::kMaxMotors> out{};
  const std::array<int16_t, 6> action = {INT16_MAX, INT16_MIN, INT16_MAX, 100, -100, 0};
  EXPECT_EQ(actions.apply(action.data(), fb.data(), out.data()), 3);
  expect_inside_the_limiter(prof, out.data());
  for (int i = 0; i < 6; ++i) {
    const bridge::RawLimits rl = bridge::raw_limits(prof.motors[static_cast<size_t>(i)]);
    const mit::CommandRaw& c = out[static_cast<size_t>(i)];
    EXPECT_EQ(c.kp, 0);
    EXPECT_EQ(c.kd, 0);
    EXPECT_EQ(c.p, std::clamp(fb[static_cast<size_t>(i)].p, rl.p_lo, rl.p_hi)) << "motor " << i;
  }
  EXPECT_EQ(out[0].t, bridge::raw_limits(prof.motors[0]).t_hi);
  EXPECT_EQ(out[1].t, bridge::raw_limits(prof.motors[1]).t_lo);

  actions.damp(fb.data(), out.data());
  expect_inside_the_limiter(prof, out.data());
  for (int i = 0; i < 6; ++i) {
    const mit::CommandRaw& c = out[static_cast<size_t>(i)];
    const mit::CommandRaw d = actions.damping(i, fb[static_cast<size_t>(i)]);
    EXPECT_EQ(std::memcmp(&c, &d, sizeof c), 0) << "motor " << i;
    EXPECT_EQ(c.kp, 0);
    EXPECT_GT(c.kd, 0);
    EXPECT_EQ(c.t, 2047);
  }
  EXPECT_EQ(actions.servo_tick(fb.data(), out.data()), 0);  // nothing outside servo mode
}

TEST(ActionMap, ServoTicksCommandTorquesUntilDamped) {
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(load_bytes(testing::runner_servo_model(), &l));
  const profile::RobotProfile prof = load("cheetah.json");
  ActionSpec spec;
  ActionMap actions;
  std::string error;
  ASSERT_TRUE(read_action_spec(l.model, prof, &spec, &error)) << error;
  EXPECT_EQ(spec.mode, ActionMode::kServo);
  EXPECT_EQ(spec.names.size(), 4u);
  ASSERT_TRUE(actions.configure(l.model, prof, spec, graph(l, "policy"), 10000000, &error))
      << error;
  const auto fb = replies({32767, 32767, 32767, 32767, 32767, 32767});
  std::array<mit::CommandRaw, profile::kMaxMotors> out{};
  const std::array<int16_t, 4> action = {INT16_MAX, 8000, -8000, INT16_MIN};
  // ctrl inside its range and the first torques (act = 0, q = 0) inside the limits
  EXPECT_EQ(actions.apply(action.data(), fb.data(), out.data()), 0);
  for (int t = 0; t < 4; ++t) {
    EXPECT_EQ(actions.servo_tick(fb.data(), out.data()), 0);
    expect_inside_the_limiter(prof, out.data());
    for (int i = 0; i < 6; ++i) EXPECT_EQ(out[static_cast<size_t>(i)].kd, 0) << "tick " << t;
  }
  EXPECT_GT(actions.servo_act()[0], 0);  // act follows ctrl
  EXPECT_NE(out[0].t, 2047);             // the servo's force
  actions.damp(fb.data(), out.data());
  const int32_t act = actions.servo_act()[0];
  EXPECT_EQ(actions.servo_tick(fb.data(), out.data()), 0);
  for (int i = 0; i < 6; ++i) EXPECT_GT(out[static_cast<size_t>(i)].kd, 0) << "damping";
  EXPECT_GT(actions.servo_act()[0], act);  // the servos' state still follows the last ctrl
  actions.apply(action.data(), fb.data(), out.data());
  actions.servo_tick(fb.data(), out.data());
  EXPECT_EQ(out[0].kd, 0);  // torques again after a decision
}

TEST(ActionMap, RefusalsAreOneLine) {
  const profile::RobotProfile prof = load("cheetah.json");
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(
      load_bytes(testing::runner_test_model(
                     false, 0.0f, 12, 6, 10000000,
                     [](ModelWriter& w) { w.set_string("runner.action_mode", "torque"); }),
                 &l));
  ActionSpec spec;
  ActionMap actions;
  std::string error;
  ASSERT_TRUE(read_action_spec(l.model, prof, &spec, &error)) << error;
  EXPECT_FALSE(actions.configure(l.model, prof, spec, graph(l, "policy"), 10000000, &error));
  EXPECT_EQ(error,
            "runner.action_mode 'torque' needs runner.action_scale_nm (N m per unit action, 6 "
            "entries)");
  Loaded v;
  ASSERT_NO_FATAL_FAILURE(
      load_bytes(testing::runner_test_model(
                     false, 0.0f, 12, 6, 10000000,
                     [](ModelWriter& w) { w.set_string("runner.action_mode", "velocity"); }),
                 &v));
  EXPECT_FALSE(read_action_spec(v.model, prof, &spec, &error));
  EXPECT_EQ(error, "runner.action_mode 'velocity': expected 'position', 'torque' or 'servo'");
}

// ---- safety stage ----

// A safety scorer on [s, s'] whose score is q:bthigh of s' (weight 16 / 16, output scale =
// input scale): score codes = p - 32767 on exact_profile(). Threshold 0, recover 0.1 (820 codes).
std::vector<uint8_t> safety_model(uint32_t window, const char* fallback = "stand") {
  const std::vector<float> s = testing::runner_obs_scale(12);
  std::vector<float> ss = s;
  ss.insert(ss.end(), s.begin(), s.end());
  std::vector<int8_t> w(24, 0);
  w[12] = 16;
  return testing::runner_test_model(false, 0.0f, 12, 6, 10000000, [&](ModelWriter& mw) {
    testing::add_linear_graph(mw, "safety", w, ss, {1.0f / 8192});
    mw.set_f32("runner.safety_threshold", 0.0f);
    mw.set_f32("runner.safety_recover", 0.1f);
    mw.set_u32("runner.safety_window", window);
    mw.set_string("runner.safety_fallback", fallback);
  });
}

struct SafetyRig {
  Loaded l;
  profile::RobotProfile prof = exact_profile();
  ObservationMap obs;
  SafetyStage safety;
  NamedSkills named;
  bool configure(const std::vector<uint8_t>& bytes, std::string* error) {
    load_bytes(bytes, &l);
    SkillSource skills;
    return obs.configure(l.model, prof, nullptr, error) &&
           skills.configure(l.model, skill_input(), SkillOptions{}, &named, error) &&
           safety.configure(l.model, graph(l, "safety"), obs, named, skill_input(), error);
  }
  // One update with q:bthigh's code x (the score of the transition into it).
  void update(int x, uint64_t step) {
    const auto fb = replies({32767 + x});
    safety.update(l.model, l.state, obs, {fb.data(), nullptr, nullptr}, step);
  }
};

TEST(SafetyStage, TripsAndRecoversWithTheMonitor) {
  SafetyRig rig;
  std::string error;
  ASSERT_TRUE(rig.configure(safety_model(4), &error)) << error;
  const SafetyStage& s = rig.safety;
  ASSERT_TRUE(s.enabled());
  EXPECT_EQ(s.monitor().config().window, 4);
  EXPECT_EQ(s.monitor().config().trip_q, 0);
  EXPECT_EQ(s.monitor().config().recover_q, 820);  // ceil(0.1 * 8192)
  EXPECT_FALSE(s.fallback_damps());
  EXPECT_EQ(s.fallback_skill()[0], 0);  // "stand": (0, 0)
  EXPECT_EQ(s.fallback_skill()[1], 0);
  DecisionRecord d;
  // the first update only keeps its sample; then four scores of -500 fill the window
  for (uint64_t k = 0; k < 4; ++k) {
    rig.update(-500, k);
    EXPECT_FALSE(s.fallback()) << k;
  }
  EXPECT_EQ(s.score(), -500);
  EXPECT_FALSE(rig.safety.pop_decision(&d));
  rig.update(-500, 4);
  EXPECT_TRUE(s.fallback());
  ASSERT_TRUE(rig.safety.pop_decision(&d));
  EXPECT_EQ(d.step, 4u);
  EXPECT_EQ(d.what, Decision::kTrip);
  EXPECT_EQ(d.mean_q, -500);
  // good scores: above the threshold is not enough, the window's mean must reach recover
  for (uint64_t k = 5; k < 8; ++k) {
    rig.update(1000, k);
    EXPECT_TRUE(s.fallback()) << k;
  }
  rig.update(1000, 8);
  EXPECT_FALSE(s.fallback());
  ASSERT_TRUE(rig.safety.pop_decision(&d));
  EXPECT_EQ(d.step, 8u);
  EXPECT_EQ(d.what, Decision::kRecover);
  EXPECT_EQ(d.mean_q, 1000);
  EXPECT_FALSE(rig.safety.pop_decision(&d));
}

TEST(SafetyStage, TheDecisionRingKeepsTheNewest) {
  SafetyRig rig;
  std::string error;
  ASSERT_TRUE(rig.configure(safety_model(1, "damp"), &error)) << error;
  EXPECT_TRUE(rig.safety.fallback_damps());
  // window 1: every update after the first flips the mode, 70 decisions at steps 1..70
  for (uint64_t k = 0; k <= 70; ++k) rig.update(k % 2 == 1 ? -500 : 1000, k);
  DecisionRecord d;
  std::vector<uint64_t> steps;
  while (rig.safety.pop_decision(&d)) steps.push_back(d.step);
  ASSERT_EQ(steps.size(), static_cast<size_t>(kDecisionCapacity));
  EXPECT_EQ(steps.front(), 70u - kDecisionCapacity + 1);  // the oldest six are lost
  EXPECT_EQ(steps.back(), 70u);
}

TEST(SafetyStage, WithoutAGraphItNeverFallsBack) {
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(load_bytes(testing::runner_test_model(false, 0.0f), &l));
  const profile::RobotProfile prof = exact_profile();
  ObservationMap obs;
  SafetyStage safety;
  std::string error;
  ASSERT_TRUE(obs.configure(l.model, prof, nullptr, &error)) << error;
  ASSERT_TRUE(safety.configure(l.model, format::kNone, obs, NamedSkills{}, skill_input(), &error))
      << error;
  EXPECT_FALSE(safety.enabled());
  const auto fb = replies({0});
  for (uint64_t k = 0; k < 50; ++k) safety.update(l.model, l.state, obs, {fb.data()}, k);
  EXPECT_FALSE(safety.fallback());
  DecisionRecord d;
  EXPECT_FALSE(safety.pop_decision(&d));
}

TEST(SafetyStage, RefusalsAreOneLine) {
  {
    SafetyRig rig;
    std::string error;
    EXPECT_FALSE(rig.configure(safety_model(4, "moonwalk"), &error));
    EXPECT_EQ(error, "runner.safety_fallback 'moonwalk' is neither 'damp' nor a named skill");
  }
  {
    SafetyRig rig;
    std::string error;
    EXPECT_FALSE(rig.configure(safety_model(0), &error));
    EXPECT_EQ(error, "runner.safety_window must be 1..256");
  }
}

// ---- step time allocates nothing ----

TEST(RunnerStages, StepTimeAllocatesNothing) {
#if !defined(DODONT_COUNT_ALLOCATIONS)
  GTEST_SKIP() << "allocation counting is off in sanitizer builds";
#else
  SafetyRig rig;
  std::string error;
  ASSERT_TRUE(rig.configure(safety_model(4), &error)) << error;
  Loaded g;
  ASSERT_NO_FATAL_FAILURE(load_bytes(goal_model(), &g));
  SkillSource skills;
  NamedSkills named;
  SkillOptions o;
  o.mode = SkillMode::kGoal;
  o.goal = {0.1, -0.1};
  ObservationMap obs;
  ObsInput in;
  ASSERT_TRUE(obs.configure(g.model, rig.prof, nullptr, &error)) << error;
  ASSERT_TRUE(obs.bind(g.model, graph(g, "policy"), 0, 0, &in, &error)) << error;
  ASSERT_TRUE(skills.configure(g.model, skill_input(), o, &named, &error)) << error;
  ASSERT_TRUE(
      skills.configure_mode(g.model, obs, graph(g, "phi"), format::kNone, skill_input(), o, &error))
      << error;
  Loaded sv;
  ASSERT_NO_FATAL_FAILURE(load_bytes(testing::runner_servo_model(), &sv));
  const profile::RobotProfile cheetah = load("cheetah.json");
  ActionSpec spec;
  ActionMap actions;
  ASSERT_TRUE(read_action_spec(sv.model, cheetah, &spec, &error)) << error;
  ASSERT_TRUE(actions.configure(sv.model, cheetah, spec, graph(sv, "policy"), 10000000, &error))
      << error;
  std::array<int16_t, kMaxObs> x{};
  std::array<mit::CommandRaw, profile::kMaxMotors> out{};
  const long before = dodont::testing::heap_allocations();
  for (int s = 0; s < 2000; ++s) {
    const auto fb = replies({32767 + (s * 37) % 2000 - 1000, 32767 - s % 500});
    const std::array<int16_t, 4> action = {static_cast<int16_t>(s * 13), 0, 0, 0};
    obs.map({fb.data()}, in, x.data());
    skills.select(g.model, g.state, obs, {fb.data()}, static_cast<uint64_t>(s));
    rig.update((s / 7) % 2 == 0 ? -500 : 1000, static_cast<uint64_t>(s));
    actions.apply(action.data(), fb.data(), out.data());
    actions.servo_tick(fb.data(), out.data());
    if (s % 100 == 0) actions.damp(fb.data(), out.data());
    DecisionRecord d;
    while (rig.safety.pop_decision(&d)) {
    }
  }
  EXPECT_EQ(dodont::testing::heap_allocations() - before, 0);
#endif
}

}  // namespace
}  // namespace dodont::runner
