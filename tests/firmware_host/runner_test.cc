// Onboard skill runner: golden replay byte for byte, no allocation per step, commands inside the
// bridge limiter's bounds, one clear error for a profile that does not fit, monitor hysteresis.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>

#include "bridge/bridge.h"
#include "bridge/joint_map.h"
#include "can/inproc_bus.h"
#include "dodont/model_file.h"
#include "emulator/ideal_motors.h"
#include "profile/profile.h"
#include "runner/live.h"
#include "runner/replay.h"
#include "runner/runner.h"
#include "runner/safety_monitor.h"
#include "runner_fixtures.h"
#include "runner_models.h"

#if defined(DODONT_COUNT_ALLOCATIONS)
#include "support/allocation_counter.h"
#endif

namespace dodont::runner {
namespace {

using fixtures::load;
using fixtures::load_bytes;
using fixtures::Loaded;
using fixtures::source_dir;

std::string binary_dir() {
  const char* b = std::getenv("DODONT_BINARY_DIR");
  return b ? b : ".";
}
std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Configuring the model `bytes` on `prof` fails with one line that contains `want`.
void expect_refused(const std::vector<uint8_t>& bytes, const profile::RobotProfile& prof,
                    const std::string& want, const RunnerOptions& options = {}) {
  Loaded l;
  load_bytes(bytes, &l);
  Runner r;
  std::string error;
  EXPECT_FALSE(r.configure(l.model, prof, options, &error)) << want;
  EXPECT_NE(error.find(want), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
}

// The runner on `l` and `prof` with the model's "forward" skill.
void configure_forward(Runner* r, const Loaded& l, const profile::RobotProfile& prof) {
  RunnerOptions o;
  o.skill_name = "forward";
  std::string error;
  ASSERT_TRUE(r->configure(l.model, prof, o, &error)) << error;
}

// Feedback with every field moving, deterministic.
void feedback(int step, int motors, mit::ReplyRaw* fb) {
  for (int i = 0; i < motors; ++i) {
    fb[i].motor_id = static_cast<uint8_t>(i + 1);
    fb[i].p = static_cast<uint16_t>(1 + (step * 977 + i * 4099) % 65534);
    fb[i].v = static_cast<uint16_t>((step * 131 + i * 7) % 4096);
    fb[i].t = static_cast<uint16_t>((step * 71 + i * 13) % 4096);
  }
}

TEST(RunnerReplay, BitexactGoldenLog) {
  const std::string dir = source_dir() + "/tests/firmware_host/testdata/";
  for (const char* kernels : {"auto", "reference"}) {
    const std::string out = ::testing::TempDir() + "runner_out_" + kernels + ".log";
    const std::string cmd = binary_dir() + "/bin/dodont-run --model " + dir +
                            "runner_golden.ddnt --profile " + source_dir() +
                            "/models/profiles/cheetah.json --replay " + dir +
                            "runner_feedback.log --can can0,can1 --skill forward -q --kernels " +
                            kernels + " -o " + out + " 2>/dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const std::string want = slurp(dir + "runner_commands.log");
    ASSERT_FALSE(want.empty());
    EXPECT_TRUE(slurp(out) == want)
        << "command frames differ from the golden log (" << kernels << ")";
  }
}

// Servo action mode: the runner steps every 5th tick and the servos command every 2 ms tick in
// between, from the replies received up to it; the integer servo arithmetic gives the same
// frames on every platform (cross_host_test replays the same pair under qemu).
TEST(RunnerReplay, ServoModeGoldenLog) {
  const std::string dir = source_dir() + "/tests/firmware_host/testdata/";
  const std::string out = ::testing::TempDir() + "runner_servo_out.log";
  const std::string cmd =
      binary_dir() + "/bin/dodont-run --model " + dir + "runner_servo_golden.ddnt --profile " +
      source_dir() + "/models/profiles/cheetah.json --replay " + dir +
      "runner_feedback.log --can can0,can1 --skill forward -q -o " + out + " 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const std::string want = slurp(dir + "runner_servo_commands.log");
  ASSERT_FALSE(want.empty());
  EXPECT_TRUE(slurp(out) == want) << "servo command frames differ from the golden log";
  // one command per motor every 2 ms: 400 ticks x 6 motors
  EXPECT_EQ(std::count(want.begin(), want.end(), '\n'), 2400);
}

TEST(Runner, StepAllocatesNothing) {
#if !defined(DODONT_COUNT_ALLOCATIONS)
  GTEST_SKIP() << "allocation counting is off in sanitizer builds";
#else
  Loaded l;
  load_bytes(testing::runner_test_model(true, 0.0f), &l);
  const profile::RobotProfile prof = load("cheetah.json");
  Runner r;
  RunnerOptions o;
  o.skill_name = "forward";
  std::string error;
  ASSERT_TRUE(r.configure(l.model, prof, o, &error)) << error;
  std::array<mit::ReplyRaw, 6> fb{};
  std::array<mit::CommandRaw, 6> cmd{};
  const long before = dodont::testing::heap_allocations();
  for (int s = 0; s < 5000; ++s) {
    feedback(s, 6, fb.data());
    r.step(fb.data(), cmd.data());
  }
  EXPECT_EQ(dodont::testing::heap_allocations() - before, 0);
  EXPECT_EQ(r.counters().steps, 5000u);
  EXPECT_GT(r.counters().fallback_steps, 0u);  // the scorer trips on this feedback
#endif
}

TEST(Runner, CommandsStayInsideTheLimiterBounds) {
  Loaded l;
  load_bytes(testing::runner_test_model(false, 0.0f), &l);
  const profile::RobotProfile prof = load("cheetah.json");
  Runner r;
  RunnerOptions o;
  o.skill = {1.0, -1.0};
  std::string error;
  ASSERT_TRUE(r.configure(l.model, prof, o, &error)) << error;
  std::array<mit::ReplyRaw, 6> fb{};
  std::array<mit::CommandRaw, 6> cmd{};
  for (int s = 0; s < 2000; ++s) {
    feedback(s, 6, fb.data());
    r.step(fb.data(), cmd.data());
    for (int i = 0; i < 6; ++i) {
      const profile::MotorProfile& m = prof.motors[static_cast<size_t>(i)];
      const mit::Command c = mit::dequantize(m.ranges, cmd[static_cast<size_t>(i)]);
      const float q = bridge::to_joint(m, c.p, c.v, c.t).q;
      ASSERT_GE(q, m.position_min_rad - 1e-5f) << "motor " << i << " step " << s;
      ASSERT_LE(q, m.position_max_rad + 1e-5f) << "motor " << i << " step " << s;
      ASSERT_LE(c.kp, m.ranges.kp_max);
      ASSERT_LE(std::fabs(c.t), m.torque_limit_nm + 1e-2f);
    }
  }
}

TEST(Runner, ProfileThatDoesNotFitIsOneClearError) {
  Loaded l;
  load_bytes(testing::runner_test_model(false, 0.0f), &l);
  const profile::RobotProfile quad = load("quadruped.json");  // 16 motors, 32 observations
  Runner r;
  std::string error;
  EXPECT_FALSE(r.configure(l.model, quad, RunnerOptions{}, &error));
  EXPECT_NE(error.find("policy.input0 has 12 elements"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);

  Loaded l2;  // observation fits (32), actions do not (6 vs 16)
  load_bytes(testing::runner_test_model(false, 0.0f, 32, 6), &l2);
  EXPECT_FALSE(r.configure(l2.model, quad, RunnerOptions{}, &error));
  EXPECT_NE(error.find("6 actions but profile 'quadruped' has 16 motors"), std::string::npos)
      << error;

  RunnerOptions bad;
  bad.skill = {1, 2, 3};
  const profile::RobotProfile cheetah = load("cheetah.json");
  EXPECT_FALSE(r.configure(l.model, cheetah, bad, &error));
  EXPECT_NE(error.find("skill dimension is 2"), std::string::npos) << error;
  bad.skill.clear();
  bad.skill_name = "moonwalk";
  EXPECT_FALSE(r.configure(l.model, cheetah, bad, &error));
  EXPECT_NE(error.find("forward, stand"), std::string::npos) << error;
  bad.mode = SkillMode::kGoal;
  bad.goal = {1, 2};
  EXPECT_FALSE(r.configure(l.model, cheetah, bad, &error));
  EXPECT_NE(error.find("needs a 'phi' graph"), std::string::npos) << error;
}

// A runner key of the wrong type is refused, not silently replaced by its default.
TEST(Runner, MetadataOfTheWrongTypeIsOneClearError) {
  const profile::RobotProfile cheetah = load("cheetah.json");
  const struct {
    const char* key;
    std::function<void(ModelWriter&)> set;
  } cases[] = {
      {"runner.period_ns", [](ModelWriter& w) { w.set_f32("runner.period_ns", 0.01f); }},
      {"runner.skill_dim", [](ModelWriter& w) { w.set_string("runner.skill_dim", "2"); }},
      {"runner.safety_threshold",
       [](ModelWriter& w) { w.set_string("runner.safety_threshold", "0.5"); }},
      {"runner.safety_window", [](ModelWriter& w) { w.set_f32("runner.safety_window", 10); }},
  };
  for (const auto& c : cases) {
    Loaded l;
    load_bytes(testing::runner_test_model(true, 0.3f, 12, 6, 10000000, c.set), &l);
    Runner r;
    std::string error;
    EXPECT_FALSE(r.configure(l.model, cheetah, RunnerOptions{}, &error)) << c.key;
    EXPECT_NE(error.find(std::string("metadata ") + c.key + ": expected"), std::string::npos)
        << error;
  }
}

// Feedback inside the joint limits (q within 80% of the range, |qd| < 3 rad/s, torque moving).
void feedback_in_limits(int step, const profile::RobotProfile& prof, mit::ReplyRaw* fb) {
  for (int i = 0; i < prof.motor_count; ++i) {
    const profile::MotorProfile& m = prof.motors[static_cast<size_t>(i)];
    const double mid = 0.5 * (m.position_min_rad + m.position_max_rad);
    const double half = 0.5 * (m.position_max_rad - m.position_min_rad);
    const double q = mid + 0.8 * half * std::sin(0.37 * step + 1.3 * i);
    const double qd = 3.0 * std::cos(0.23 * step + 0.7 * i);
    const mit::Ranges& r = m.ranges;
    fb[i].motor_id = static_cast<uint8_t>(i + 1);
    fb[i].p = static_cast<uint16_t>(mit::float_to_uint(
        static_cast<float>(m.direction * (q - m.offset_rad)), -r.p_max, r.p_max, 16));
    fb[i].v = static_cast<uint16_t>(
        mit::float_to_uint(static_cast<float>(m.direction * qd), -r.v_max, r.v_max, 12));
    fb[i].t = static_cast<uint16_t>((step * 71 + i * 13) % 4096);
  }
}

// The real observation the runner sees (joint space, before quantisation): q of every motor,
// then qd (the default layout).
std::vector<double> real_obs(const profile::RobotProfile& prof, const mit::ReplyRaw* fb) {
  std::vector<double> x;
  for (int f = 0; f < 2; ++f) {
    for (int i = 0; i < prof.motor_count; ++i) {
      const profile::MotorProfile& m = prof.motors[static_cast<size_t>(i)];
      const double range = f == 0 ? m.ranges.p_max : m.ranges.v_max;
      const int bits = f == 0 ? 16 : 12;
      const double u = f == 0 ? fb[i].p : fb[i].v;
      const double motor = u * 2 * range / (std::ldexp(1.0, bits) - 1) - range;
      x.push_back(m.direction * motor + (f == 0 ? m.offset_rad : 0.0));
    }
  }
  return x;
}

// y = W x in real units for add_linear_graph's map.
std::vector<double> linear_real(const std::vector<int8_t>& w, const std::vector<float>& in_scale,
                                const std::vector<float>& out_scale, const std::vector<double>& x) {
  std::vector<double> y(out_scale.size(), 0.0);
  for (size_t k = 0; k < y.size(); ++k) {
    for (size_t j = 0; j < x.size(); ++j)
      y[k] += w[k * x.size() + j] / 16.0 * out_scale[k] / in_scale[j] * x[j];
  }
  return y;
}

const std::vector<int8_t> kPhiW = {20, -10, 0,  5, 0,  0, 1, 0, 0, 0, 0, 0,   // phi_0
                                   0,  15,  10, 0, -5, 0, 0, 1, 0, 0, 0, 0};  // phi_1
const std::vector<float> kPhiOutScale = {1.0f / 1024, 1.0f / 2048};
const std::vector<int8_t> kCtrlW = {12, 0,   -3, 0, 6, 0,  0, 2, 0, 0, 0, 0,  // z stays inside +-2
                                    0,  -10, 0,  8, 0, 10, 0, 0, 0, 3, 0, 0};
const std::vector<float> kCtrlOutScale = {1.0f / 16384, 1.0f / 16384};
constexpr double kZScale = 1.0 / 16384;  // runner_test_model's policy.input1 scale

std::vector<uint8_t> goal_controller_model(uint32_t controller_interval) {
  return testing::runner_test_model(false, 0.0f, 12, 6, 10000000, [&](ModelWriter& w) {
    testing::add_linear_graph(w, "phi", kPhiW, testing::runner_obs_scale(12), kPhiOutScale);
    testing::add_linear_graph(w, "controller", kCtrlW, testing::runner_obs_scale(12),
                              kCtrlOutScale);
    w.set_u32("runner.controller_interval", controller_interval);
  });
}

TEST(RunnerGoal, SkillIsNormalisedPhiDifferenceEveryStep) {
  Loaded l;
  load_bytes(goal_controller_model(5), &l);
  const profile::RobotProfile prof = load("cheetah.json");
  Runner r;
  RunnerOptions o;
  o.mode = SkillMode::kGoal;
  o.goal = {0.6, -0.4};  // observation elements 0, 1 (runner.goal_indices default)
  std::string error;
  ASSERT_TRUE(r.configure(l.model, prof, o, &error)) << error;
  const std::vector<float> in_scale = testing::runner_obs_scale(12);
  std::array<mit::ReplyRaw, 6> fb{};
  std::array<mit::CommandRaw, 6> cmd{};
  int changes = 0;
  std::array<int16_t, 2> prev{};
  for (int s = 0; s < 200; ++s) {
    feedback_in_limits(s, prof, fb.data());
    r.step(fb.data(), cmd.data());
    const std::vector<double> x = real_obs(prof, fb.data());
    std::vector<double> g = x;
    g[0] = o.goal[0];
    g[1] = o.goal[1];
    const std::vector<double> ps = linear_real(kPhiW, in_scale, kPhiOutScale, x);
    const std::vector<double> pg = linear_real(kPhiW, in_scale, kPhiOutScale, g);
    const double e0 = pg[0] - ps[0], e1 = pg[1] - ps[1];
    const double norm = std::hypot(e0, e1);
    ASSERT_GT(norm, 0.05) << "step " << s;  // the goal is never reached on this feedback
    EXPECT_NEAR(r.skill()[0] * kZScale, e0 / norm, 0.01) << "step " << s;
    EXPECT_NEAR(r.skill()[1] * kZScale, e1 / norm, 0.01) << "step " << s;
    if (s > 0 && (r.skill()[0] != prev[0] || r.skill()[1] != prev[1])) ++changes;
    prev = {r.skill()[0], r.skill()[1]};
  }
  EXPECT_GT(changes, 150);  // re-chosen every step, so it follows the moving state
  EXPECT_EQ(r.counters().goal_reached, 0u);

  RunnerOptions bad = o;
  bad.goal = {1.0};
  EXPECT_FALSE(r.configure(l.model, prof, bad, &error));
  EXPECT_NE(error.find("--goal has 1 values"), std::string::npos) << error;
}

// The trainer's controller takes the observation and then the goal (x, y): --goal feeds it.
TEST(RunnerController, GoalConditionedControllerSteersToTheGivenGoal) {
  std::vector<int8_t> w;  // 2 x 14: kCtrlW's observation weights, then the goal's
  for (int k = 0; k < 2; ++k) {
    w.insert(w.end(), kCtrlW.begin() + 12 * k, kCtrlW.begin() + 12 * (k + 1));
    w.push_back(k == 0 ? 20 : -8);
    w.push_back(k == 0 ? 4 : 16);
  }
  std::vector<float> in_scale = testing::runner_obs_scale(12);
  in_scale.push_back(1.0f / 2048);  // goal x, y in metres
  in_scale.push_back(1.0f / 2048);
  const auto bytes = testing::runner_test_model(false, 0.0f, 12, 6, 10000000, [&](ModelWriter& mw) {
    testing::add_linear_graph(mw, "controller", w, in_scale, kCtrlOutScale);
    mw.set_u32("runner.controller_interval", 1);
  });
  Loaded l;
  load_bytes(bytes, &l);
  const profile::RobotProfile prof = load("cheetah.json");
  std::array<mit::ReplyRaw, 6> fb{};
  std::array<mit::CommandRaw, 6> cmd{};
  std::vector<std::vector<int16_t>> chosen;
  for (const std::vector<double>& goal : {std::vector<double>{1.5, -2.0}, {-3.0, 0.5}}) {
    Runner r;
    RunnerOptions o;
    o.mode = SkillMode::kController;
    o.goal = goal;
    std::string error;
    ASSERT_TRUE(r.configure(l.model, prof, o, &error)) << error;
    for (int s = 0; s < 20; ++s) {
      feedback_in_limits(s, prof, fb.data());
      r.step(fb.data(), cmd.data());
      std::vector<double> x = real_obs(prof, fb.data());
      x.insert(x.end(), goal.begin(), goal.end());
      const std::vector<double> z = linear_real(w, in_scale, kCtrlOutScale, x);
      EXPECT_NEAR(r.skill()[0] * kZScale, z[0], 0.003) << "step " << s;
      EXPECT_NEAR(r.skill()[1] * kZScale, z[1], 0.003) << "step " << s;
    }
    chosen.push_back({r.skill()[0], r.skill()[1]});
  }
  EXPECT_NE(chosen[0], chosen[1]);  // the goal reaches the controller

  Runner r;
  RunnerOptions o;
  o.mode = SkillMode::kController;
  std::string error;
  EXPECT_FALSE(r.configure(l.model, prof, o, &error));
  EXPECT_NE(error.find("pass --goal with 2 values"), std::string::npos) << error;
  Loaded plain;  // an observation-only controller refuses a goal
  load_bytes(goal_controller_model(5), &plain);
  o.goal = {1, 2};
  EXPECT_FALSE(r.configure(plain.model, prof, o, &error));
  EXPECT_NE(error.find("takes no goal"), std::string::npos) << error;
}

TEST(RunnerController, ChoosesTheSkillEveryKSteps) {
  constexpr int kK = 5;
  Loaded l;
  load_bytes(goal_controller_model(kK), &l);
  const profile::RobotProfile prof = load("cheetah.json");
  Runner r;
  RunnerOptions o;
  o.mode = SkillMode::kController;
  std::string error;
  ASSERT_TRUE(r.configure(l.model, prof, o, &error)) << error;
  const std::vector<float> in_scale = testing::runner_obs_scale(12);
  std::array<mit::ReplyRaw, 6> fb{};
  std::array<mit::CommandRaw, 6> cmd{};
  std::array<int16_t, 2> held{};
  int chosen_changes = 0;
  for (int s = 0; s < 100; ++s) {
    feedback_in_limits(s, prof, fb.data());
    r.step(fb.data(), cmd.data());
    if (s % kK == 0) {
      const std::vector<double> z =
          linear_real(kCtrlW, in_scale, kCtrlOutScale, real_obs(prof, fb.data()));
      EXPECT_NEAR(r.skill()[0] * kZScale, z[0], 0.002) << "step " << s;
      EXPECT_NEAR(r.skill()[1] * kZScale, z[1], 0.002) << "step " << s;
      if (s > 0 && (r.skill()[0] != held[0] || r.skill()[1] != held[1])) ++chosen_changes;
      held = {r.skill()[0], r.skill()[1]};
    } else {
      EXPECT_EQ(r.skill()[0], held[0]) << "step " << s << ": z changed between controller steps";
      EXPECT_EQ(r.skill()[1], held[1]) << "step " << s;
    }
  }
  EXPECT_GT(chosen_changes, 15);
}

// dodont-run's --goal and --controller flags reach these paths (replay of the golden feedback).
TEST(RunnerGoal, DodontRunGoalAndControllerReplay) {
  const std::vector<uint8_t> bytes = goal_controller_model(5);
  const std::string model = ::testing::TempDir() + "runner_goal_model.ddnt";
  {
    std::ofstream out(model, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  }
  const std::string dir = source_dir() + "/tests/firmware_host/testdata/";
  for (const std::string mode : {"--goal 0.6,-0.4", "--controller"}) {
    const std::string out = ::testing::TempDir() + "runner_goal_out.log";
    const std::string err = ::testing::TempDir() + "runner_goal_err.txt";
    const std::string cmd = binary_dir() + "/bin/dodont-run --model " + model + " --profile " +
                            source_dir() + "/models/profiles/cheetah.json --replay " + dir +
                            "runner_feedback.log --can can0,can1 " + mode + " -q -o " + out +
                            " 2>" + err;
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd << "\n" << slurp(err);
    EXPECT_NE(slurp(err).find(mode == "--controller" ? "(controller)" : "(goal)"),
              std::string::npos)
        << slurp(err);
    EXPECT_GT(slurp(out).size(), 1000u) << mode;
  }
  const std::string bad = binary_dir() + "/bin/dodont-run --model " + model + " --profile " +
                          source_dir() + "/models/profiles/cheetah.json --replay " + dir +
                          "runner_feedback.log --goal 0.6,x 2>/dev/null";
  EXPECT_NE(std::system(bad.c_str()), 0);
}

std::vector<uint8_t> torque_model(const std::function<void(ModelWriter&)>& meta) {
  return testing::runner_test_model(false, 0.0f, 12, 6, 10000000, meta);
}

TEST(RunnerTorque, FeedForwardTorqueClampedToTheProfileLimits) {
  const std::vector<float> off = {0.5f, -1.0f, 0.0f, 2.0f, 0.0f, -0.25f};
  const std::vector<float> scale = {30.0f, 40.0f, 12.0f, 80.0f, 5.0f, 20.0f};  // some exceed
  Loaded l;
  load_bytes(torque_model([&](ModelWriter& w) {
               w.set_string("runner.action_mode", "torque");
               w.set_array_f32("runner.action_offset_nm", off);
               w.set_array_f32("runner.action_scale_nm", scale);
             }),
             &l);
  profile::RobotProfile prof = load("cheetah.json");
  // Motors weaker than the policy's scales (the cheetah profile's own limits are its gears).
  const float limits[6] = {48, 17, 12, 48, 17, 12};
  for (int i = 0; i < 6; ++i) prof.motors[static_cast<size_t>(i)].torque_limit_nm = limits[i];
  prof.motors[1].direction = -1;  // a mirrored motor: motor torque = -joint torque
  prof.motors[1].offset_rad = 0.1f;
  ASSERT_EQ(profile::validate_profile(prof), "");
  Runner r;
  RunnerOptions o;
  o.skill = {1.0, -1.0};
  std::string error;
  ASSERT_TRUE(r.configure(l.model, prof, o, &error)) << error;
  EXPECT_EQ(r.action_mode(), ActionMode::kTorque);
  EXPECT_NE(r.describe().find("(torque)"), std::string::npos) << r.describe();
  std::array<mit::ReplyRaw, 6> fb{};
  std::array<mit::CommandRaw, 6> cmd{};
  int limited = 0;
  for (int s = 0; s < 500; ++s) {
    feedback(s, 6, fb.data());
    r.step(fb.data(), cmd.data());
    for (int i = 0; i < 6; ++i) {
      const profile::MotorProfile& m = prof.motors[static_cast<size_t>(i)];
      const mit::CommandRaw& c = cmd[static_cast<size_t>(i)];
      const bridge::RawLimits rl = bridge::raw_limits(m);
      ASSERT_EQ(c.kp, 0) << "motor " << i;
      ASSERT_EQ(c.kd, 0) << "motor " << i;
      ASSERT_EQ(c.v, 2047) << "motor " << i;  // v = 0
      ASSERT_GE(c.p, rl.p_lo);
      ASSERT_LE(c.p, rl.p_hi);
      ASSERT_GE(c.t, rl.t_lo) << "motor " << i << " step " << s;
      ASSERT_LE(c.t, rl.t_hi) << "motor " << i << " step " << s;
      // expected: t_ff = off + scale * a (joint), limited to +-torque_limit, into motor space
      const double a = r.action()[i] / 32768.0;  // policy.output0 scale 2^-15, zero point 0
      const double t_ff = off[static_cast<size_t>(i)] + scale[static_cast<size_t>(i)] * a;
      const double t_max = m.ranges.t_max;
      const double want =
          std::clamp(std::floor((m.direction * t_ff + t_max) * 4095.0 / (2 * t_max) + 0.5),
                     static_cast<double>(rl.t_lo), static_cast<double>(rl.t_hi));
      ASSERT_NEAR(c.t, want, 1.0) << "motor " << i << " step " << s << " t_ff " << t_ff;
      if (std::fabs(t_ff) > m.torque_limit_nm) ++limited;
      const float t = mit::dequantize(m.ranges, c).t;
      ASSERT_LE(std::fabs(t), m.torque_limit_nm + 1e-3f);
    }
  }
  EXPECT_GT(limited, 100);  // scales of 30..80 N m drive several joints into their limits
  EXPECT_GT(r.counters().clamped, 100u);
}

TEST(RunnerTorque, RefusalsAreOneClearLine) {
  const profile::RobotProfile prof = load("cheetah.json");
  struct Case {
    std::function<void(ModelWriter&)> meta;
    std::string want;
  };
  const std::vector<float> six(6, 10.0f);
  const std::vector<Case> cases = {
      {[](ModelWriter& w) { w.set_string("runner.action_mode", "velocity"); },
       "runner.action_mode 'velocity': expected 'position', 'torque' or 'servo'"},
      {[](ModelWriter& w) { w.set_string("runner.action_mode", "torque"); },
       "runner.action_mode 'torque' needs runner.action_scale_nm"},
      {[](ModelWriter& w) {
         w.set_string("runner.action_mode", "torque");
         w.set_array_f32("runner.action_scale_nm", {1, 2, 3, 4, 5});
       },
       "runner.action_offset_nm / runner.action_scale_nm have 0 / 5 entries, need one per "
       "action (6)"},
      {[&](ModelWriter& w) {
         w.set_string("runner.action_mode", "torque");
         w.set_array_f32("runner.action_scale_nm", six);
         w.set_array_f32("runner.action_offset_nm", {0, 0, 0, 0, 0, 0, 0});
       },
       "have 7 / 6 entries"},
      {[&](ModelWriter& w) {
         w.set_string("runner.action_mode", "torque");
         w.set_array_f32("runner.action_scale_nm", six);
         w.set_array_f32("runner.action_scale_rad", six);
       },
       "runner.action_scale_rad belongs to action mode 'position'"},
      {[&](ModelWriter& w) { w.set_array_f32("runner.action_scale_nm", six); },
       "runner.action_scale_nm belongs to action mode 'torque'"},
      {[](ModelWriter& w) {
         w.set_array_f32("runner.action_scale_rad", {1, 1, 1});
       },
       "runner.action_offset_rad / runner.action_scale_rad have 0 / 3 entries"},
      {[](ModelWriter& w) {
         w.set_array_string(
             "runner.observation",
             {"q:rooty_typo", "q:bthigh", "q:bshin", "q:bfoot", "q:fthigh", "q:fshin", "qd:bthigh",
              "qd:bshin", "qd:bfoot", "qd:fthigh", "qd:fshin", "qd:ffoot"});
       },
       "runner.observation[0] 'q:rooty_typo': neither a motor's feedback"},
      {[](ModelWriter& w) {
         w.set_array_string(
             "runner.observation",
             {"q:bthigh", "q:bshin", "q:bfoot", "q:fthigh", "q:fshin", "q:ffoot", "qd:bthigh",
              "qd:bshin", "xpos:torso:0", "qd:fthigh", "qd:fshin", "qd:ffoot"});
       },
       "runner.observation[8] 'xpos:torso:0': neither a motor's feedback (q, qd, tau of profile "
       "'cheetah''s motors) nor a field of its body_state node, so the runner cannot source it"},
      {[](ModelWriter& w) {
         w.set_array_string(
             "runner.observation",
             {"q:bthigh", "q:bshin", "q:bfoot", "q:fthigh", "q:fshin", "q:ffoot", "qd:bthigh",
              "qd:bshin", "qd:bfoot", "qd:fthigh", "qd:fshin", "tau:ffoot"});
         w.set_array_string("runner.observation_unit",
                            {"rad", "rad", "rad", "deg", "rad", "rad", "rad/s", "rad/s", "rad/s",
                             "rad/s", "rad/s", "N m"});
       },
       "runner.observation[3] 'q:fthigh': runner.observation_unit says 'deg', motor feedback "
       "gives 'rad'"},
      {[](ModelWriter& w) { w.set_array_string("runner.observation_unit", {"rad"}); },
       "runner.observation_unit has 1 entries, runner.observation 12"},
  };
  for (const Case& c : cases) expect_refused(torque_model(c.meta), prof, c.want);
  // The explicit default and a complete, unit-annotated layout configure.
  Loaded ok;
  load_bytes(torque_model([](ModelWriter& w) {
               w.set_string("runner.action_mode", "position");
               w.set_array_string("runner.observation_unit",
                                  {"rad", "rad", "rad", "rad", "rad", "rad", "rad/s", "rad/s",
                                   "rad/s", "rad/s", "rad/s", "rad/s"});
             }),
             &ok);
  Runner r;
  std::string error;
  EXPECT_TRUE(r.configure(ok.model, prof, RunnerOptions{}, &error)) << error;
  EXPECT_EQ(r.action_mode(), ActionMode::kPosition);
}

// run_live over the in-process bus with ideal servo motors and a simulated clock.
struct LiveRig final : LiveHost {
  profile::RobotProfile prof;
  std::vector<std::unique_ptr<can::InprocBus>> bus;
  std::vector<can::CanTransport*> host_ports, motor_ports;
  std::vector<emulator::IdealMotors> motors;
  int64_t t = 1000000000;
  int64_t estop_at = INT64_MAX;

  // The body-state node (profile body_state): one sample per sleep while t < node_stop_at.
  can::InprocPort* node = nullptr;
  int64_t node_stop_at = INT64_MAX;
  uint8_t node_counter = 0;

  explicit LiveRig(const profile::RobotProfile& p, bool with_node = false) : prof(p) {
    for (int b = 0; b < prof.bus_count; ++b) {
      bus.push_back(std::make_unique<can::InprocBus>("inproc" + std::to_string(b)));
      host_ports.push_back(bus.back()->add_port("host"));
      motor_ports.push_back(bus.back()->add_port("motors"));
    }
    if (with_node) node = bus[static_cast<size_t>(prof.body.bus)]->add_port("node");
    motors = emulator::ideal_robot(prof, motor_ports, 0.004f);
    set_time();
  }
  void set_time() {
    for (auto& b : bus) b->set_time_ns(t);
  }
  int64_t now_ns() override { return t; }
  // sent frames are logged on the in-process bus's wall clock, as received ones carry it
  int64_t wall_ns() override { return t + can::InprocBus::kWallEpochNs; }
  int64_t sleep_until(int64_t deadline) override {
    for (auto& m : motors) m.service(t);  // replies to this tick's commands
    t = std::max(t, deadline);
    set_time();
    if (node != nullptr && t < node_stop_at) {
      body_state::Sample smp;
      smp.counter = node_counter;
      node_counter = static_cast<uint8_t>((node_counter + 1) % body_state::kCounterModulo);
      for (int f = 0; f < 6; ++f) smp.value[static_cast<size_t>(f)] = kBodyLive[f];
      can::CanFrame fr[2];
      body_state::pack(prof.body.layout, smp, fr);
      for (const auto& x : fr) node->send(x);
    }
    return t;
  }
  static constexpr int16_t kBodyLive[6] = {246, -419, 197, 2458, -1311, -1638};
  bool estop_requested() override { return t >= estop_at; }
};

int live_status(LiveRig& rig, int64_t duration_ns, LiveResult* res) {
  Loaded l;
  load_bytes(testing::runner_test_model(false, 0.0f), &l);
  Runner r;
  RunnerOptions o;
  o.skill_name = "forward";
  std::string error;
  EXPECT_TRUE(r.configure(l.model, rig.prof, o, &error)) << error;
  LiveOptions lo;
  lo.duration_ns = duration_ns;
  lo.diag = std::fopen("/dev/null", "w");
  LoopStats stats;
  const int rc = run_live(r, rig.prof, rig.host_ports, rig, lo, &stats, res, &error);
  std::fclose(lo.diag);
  EXPECT_GE(rc, 0) << error;
  return live_exit_status(rc, *res);
}

// dodont-run's exit status: the convention of bridge/exit_status.h, shared with dodont-bridge.
TEST(RunnerLive, ExitStatusIsTheBridgeConvention) {
  const profile::RobotProfile prof = load("cheetah.json");
  {
    LiveRig rig(prof);
    rig.estop_at = rig.t + 2000000000;  // SIGINT after 2 s
    LiveResult res;
    EXPECT_EQ(live_status(rig, 0, &res), bridge::kExitStopped);
    EXPECT_EQ(res.final_state, bridge::State::kEstop);
    EXPECT_GT(res.steps, 150u);  // it ran (10 ms runner period) before the stop
  }
  {
    LiveRig rig(prof);
    LiveResult res;
    EXPECT_EQ(live_status(rig, 1000000000, &res), bridge::kExitOk);  // --duration 1
    EXPECT_EQ(res.final_state, bridge::State::kInactive);
    EXPECT_GT(res.steps, 50u);
  }
  {
    LiveRig rig(prof);
    rig.motors[1].motor(0).silent = true;  // one motor never answers: enable fails
    LiveResult res;
    EXPECT_EQ(live_status(rig, 1000000000, &res), bridge::kExitFault);
    EXPECT_EQ(res.steps, 0u);
  }
  LiveResult none;
  EXPECT_EQ(live_exit_status(-1, none), bridge::kExitUsage);
}

// Records the time and fields of every command frame the live loop sends.
struct CommandTap final : bridge::FrameSink {
  const LiveRig* rig;
  struct Sent {
    int64_t t;
    int bus;
    uint32_t id;
    mit::CommandRaw c;
  };
  std::vector<Sent> sent;
  explicit CommandTap(const LiveRig* r) : rig(r) { sent.reserve(20000); }
  void on_frame(int bus, const can::CanFrame& f, bool transmitted) override {
    if (transmitted && mit::classify_frame(f.data, f.len) == mit::FrameKind::kCommand) {
      sent.push_back({rig->t, bus, f.raw_id(), mit::unpack_command(f.data)});
    }
  }
};

// The live loop with the body node: the policy steps on its samples, the candump log holds its
// frames, its silence damps every motor within the silent-motor bound, and the log replays.
TEST(RunnerLive, BodyStateNodeFeedsThePolicyAndItsSilenceDamps) {
  const profile::RobotProfile prof = load("cheetah.json");
  LiveRig rig(prof, true);
  const int64_t t0 = rig.t;
  rig.node_stop_at = t0 + 500000000;  // the node goes silent after 0.5 s
  Loaded l;
  load_bytes(testing::runner_body_model(false, 0.0f), &l);
  Runner r;
  RunnerOptions o;
  o.skill_name = "forward";
  std::string error;
  ASSERT_TRUE(r.configure(l.model, prof, o, &error)) << error;
  const std::string log_path = ::testing::TempDir() + "runner_live_body.log";
  can::CandumpWriter log;
  ASSERT_TRUE(log.open(log_path, &error)) << error;
  CommandTap tap(&rig);
  LiveOptions lo;
  lo.duration_ns = 1000000000;
  lo.log = &log;
  lo.ifaces = {"can0", "can1"};
  lo.tap = &tap;
  lo.diag = std::fopen("/dev/null", "w");
  LoopStats stats;
  LiveResult res;
  const int rc = run_live(r, prof, rig.host_ports, rig, lo, &stats, &res, &error);
  std::fclose(lo.diag);
  ASSERT_TRUE(log.close(&error)) << error;
  ASSERT_EQ(rc, 0) << error;
  EXPECT_GT(res.steps, 30u);
  EXPECT_EQ(res.bridge.body_trips, 1u);
  EXPECT_GT(res.body.samples, 200u);
  EXPECT_EQ(res.body.faults(), 0u);
  EXPECT_EQ(res.feedback.unknown_ids, 0u);
  EXPECT_GT(res.feedback.body_frames, 400u);
  // The policy saw the node's sample: q:rootx of the last step is its value in model units.
  const double rootx = 246 * 200.0 / 32767;
  EXPECT_NEAR(r.observation()[0], rootx / testing::runner_body_obs_scale()[0], 1.0);

  // Damping on every motor from the first write past the node's timeout, within
  // reply_timeout_us + one period of its last sample.
  const int64_t last_sample = rig.node_stop_at - prof.timing.period_ns;
  int64_t damped_at = -1;
  for (size_t k = 0; k + 6 <= tap.sent.size() && damped_at < 0; ++k) {
    if (tap.sent[k].t <= last_sample) continue;
    bool all = true;
    for (size_t j = k; j < k + 6; ++j) {
      all = all && tap.sent[j].t == tap.sent[k].t && tap.sent[j].c.kp == 0 && tap.sent[j].c.kd > 0;
    }
    if (all) damped_at = tap.sent[k].t;
  }
  ASSERT_GT(damped_at, 0);
  EXPECT_LE(damped_at - last_sample, prof.timing.reply_timeout_ns + prof.timing.period_ns);
  for (const auto& c : tap.sent) {
    if (c.t >= damped_at) {
      ASSERT_EQ(c.c.kp, 0) << "undamped command after the body trip";
    }
  }

  // The live log holds the node's frames and replays through the same rules.
  std::ifstream in(log_path);
  std::string line;
  int node_frames = 0;
  while (std::getline(in, line)) {
    if (line.find(" can0 100#") != std::string::npos ||
        line.find(" can0 101#") != std::string::npos) {
      ++node_frames;
    }
  }
  EXPECT_GT(node_frames, 400);
  ReplayLog rl;
  ASSERT_TRUE(read_replay_log(log_path, &rl, stderr, &error)) << error;
  EXPECT_EQ(rl.bad_lines, 0u);
  Runner r2;
  ASSERT_TRUE(r2.configure(l.model, prof, o, &error)) << error;
  can::CandumpWriter out;
  const std::string replay_path = ::testing::TempDir() + "runner_live_body_replay.log";
  ASSERT_TRUE(out.open(replay_path, &error)) << error;
  ReplayResult rr;
  std::FILE* quiet = std::fopen("/dev/null", "w");
  ASSERT_TRUE(run_replay(r2, prof, rl, {"can0", "can1"}, &out, quiet, nullptr, &rr, &error))
      << error;
  std::fclose(quiet);
  ASSERT_TRUE(out.close(&error));
  EXPECT_GT(rr.steps, 30u);
  EXPECT_GT(rr.body_damped, 0u);
  EXPECT_EQ(rr.body_fault, body_state::Fault::kStale);
  EXPECT_EQ(rr.body.samples, res.body.samples);
}

TEST(SafetyMonitor, WindowAndHysteresis) {
  SafetyMonitor m;
  m.configure({4, 100, 200});
  for (int k = 0; k < 3; ++k) EXPECT_FALSE(m.update(-1000));  // window not full yet
  EXPECT_TRUE(m.update(-1000));
  EXPECT_EQ(m.mode(), MonitorMode::kFallback);
  // mean 150: above trip, below recover -> stays in fallback
  for (int k = 0; k < 4; ++k) EXPECT_FALSE(m.update(150));
  EXPECT_EQ(m.mode(), MonitorMode::kFallback);
  bool changed = false;
  for (int k = 0; k < 4; ++k) changed = m.update(200) || changed;
  EXPECT_TRUE(changed);
  EXPECT_EQ(m.mode(), MonitorMode::kNormal);
  EXPECT_FALSE(m.update(101));  // mean still >= trip
  EXPECT_EQ(m.mode(), MonitorMode::kNormal);
}

}  // namespace
}  // namespace dodont::runner

namespace dodont::runner {
namespace {

// The BODY_STATE.md 6.2 sample, raw, in cheetah.json's field order (q:rootx, q:rootz, q:rooty,
// qd:rootx, qd:rootz, qd:rooty).
constexpr int16_t kBody[6] = {246, -419, 197, 2458, -1311, -1638};

TEST(RunnerBody, SourcesTheRootJointsFromTheBodyNode) {
  Loaded l;
  load_bytes(testing::runner_body_model(false, 0.0f), &l);
  const profile::RobotProfile prof = load("cheetah.json");
  Runner r;
  std::string error;
  ASSERT_TRUE(r.configure(l.model, prof, RunnerOptions{}, &error)) << error;
  EXPECT_TRUE(r.needs_body());
  EXPECT_EQ(r.obs_size(), 18);
  std::array<mit::ReplyRaw, 6> fb{};
  feedback(3, 6, fb.data());
  std::array<mit::CommandRaw, 6> cmd{};
  r.step(fb.data(), kBody, cmd.data());
  const std::vector<float> scale = testing::runner_body_obs_scale();
  // observation element -> body field: q:rootx 0, q:rootz 1, q:rooty 2, qd:* 9.. -> 3..
  const int element[6] = {0, 1, 2, 9, 10, 11};
  for (int f = 0; f < 6; ++f) {
    const profile::BodyField& bf = prof.body.fields[static_cast<size_t>(f)];
    const double real = kBody[f] * static_cast<double>(bf.range) / 32767;
    EXPECT_NEAR(r.observation()[element[f]], real / scale[static_cast<size_t>(element[f])], 1.0)
        << bf.name;
  }
  // A motor element keeps its feedback map: q:bthigh is observation 3, motor 0.
  Loaded motors_only;
  load_bytes(testing::runner_test_model(false, 0.0f), &motors_only);
  Runner m;
  ASSERT_TRUE(m.configure(motors_only.model, prof, RunnerOptions{}, &error)) << error;
  EXPECT_FALSE(m.needs_body());
  m.step(fb.data(), cmd.data());
  EXPECT_EQ(r.observation()[3], m.observation()[0]);
  EXPECT_EQ(r.observation()[9 + 3 + 5], m.observation()[6 + 5]);  // qd:ffoot
}

// The safety scorer's [s, s'] inputs are quantised with one scale for all their elements (the
// widest element's: rootx), which says nothing of the range each element needs; the runner checks
// a body field against the policy's per-element scale instead, and refuses only what that needs.
TEST(RunnerBody, AnInputWithOneScaleIsCheckedAgainstThePolicysElementRanges) {
  const profile::RobotProfile prof = load("cheetah.json");
  const std::vector<float> uniform(18, 100.0f / 32768);
  Loaded l;
  load_bytes(testing::runner_body_model(true, 0.0f,
                                        [&](ModelWriter& w) {
                                          w.set_array_f32("safety.input0.scale", uniform);
                                          w.set_array_f32("safety.input1.scale", uniform);
                                        }),
             &l);
  Runner r;
  std::string error;
  EXPECT_TRUE(r.configure(l.model, prof, RunnerOptions{}, &error)) << error;
  // The same one scale on the policy's input: nothing gives q:rootz's own range, so its field
  // (+-5 m) must hold the whole +-100 m.
  Loaded both;
  load_bytes(testing::runner_body_model(true, 0.0f,
                                        [&](ModelWriter& w) {
                                          w.set_array_f32("policy.input0.scale", uniform);
                                          w.set_array_f32("safety.input0.scale", uniform);
                                          w.set_array_f32("safety.input1.scale", uniform);
                                        }),
             &both);
  Runner refused;
  EXPECT_FALSE(refused.configure(both.model, prof, RunnerOptions{}, &error));
  EXPECT_NE(error.find("runner.observation[1] 'q:rootz': body_state range +-5 m cannot hold "
                       "policy.input0[1]'s calibrated range +-100 m"),
            std::string::npos)
      << error;
}

TEST(RunnerBody, RefusalsNameTheElement) {
  const profile::RobotProfile cheetah = load("cheetah.json");
  struct Case {
    std::function<void(ModelWriter&)> meta;
    std::function<void(profile::RobotProfile&)> prof;
    std::string want;
  };
  const std::vector<Case> cases = {
      {[](ModelWriter& w) {
         std::vector<std::string> units(18, "rad/s");
         for (int k = 0; k < 9; ++k) units[static_cast<size_t>(k)] = "rad";
         w.set_array_string("runner.observation_unit", units);
       },
       nullptr,
       "runner.observation[0] 'q:rootx': runner.observation_unit says 'rad', the profile's "
       "body_state field gives 'm'"},
      {nullptr, [](profile::RobotProfile& p) { p.body.fields[3].range = 20; },
       "runner.observation[9] 'qd:rootx': body_state range +-20 m/s cannot hold "
       "policy.input0[9]'s calibrated range +-32 m/s (widen the field's range in the profile)"},
      {nullptr, [](profile::RobotProfile& p) { p.body.present = false; },
       "runner.observation[0] 'q:rootx': neither a motor's feedback (q, qd, tau of profile "
       "'cheetah''s motors) nor a field of its body_state node (the profile has none), so the "
       "runner cannot source it"},
      {nullptr,
       [](profile::RobotProfile& p) {
         std::snprintf(p.body.fields[2].name, sizeof p.body.fields[2].name, "q:root_pitch");
       },
       "runner.observation[2] 'q:rooty': neither a motor's feedback"},
  };
  for (const Case& c : cases) {
    Loaded l;
    load_bytes(testing::runner_body_model(true, 0.0f, c.meta), &l);
    profile::RobotProfile p = cheetah;
    if (c.prof) c.prof(p);
    Runner r;
    std::string error;
    EXPECT_FALSE(r.configure(l.model, p, RunnerOptions{}, &error)) << c.want;
    EXPECT_NE(error.find(c.want), std::string::npos) << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  }
  // dodont-run says the same, in one line, and sends nothing (replay: no output file written).
  const std::string model = ::testing::TempDir() + "runner_body_refused.ddnt";
  {
    const std::vector<uint8_t> bytes = testing::runner_body_model(false, 0.0f, [](ModelWriter& w) {
      w.set_array_string("runner.observation_unit", std::vector<std::string>(18, "rad"));
    });
    std::FILE* f = std::fopen(model.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    ASSERT_EQ(std::fwrite(bytes.data(), 1, bytes.size(), f), bytes.size());
    std::fclose(f);
  }
  const std::string out = ::testing::TempDir() + "runner_body_refused.log";
  std::remove(out.c_str());
  const std::string err = ::testing::TempDir() + "runner_body_refused.err";
  const std::string cmd = binary_dir() + "/bin/dodont-run --model " + model + " --profile " +
                          source_dir() + "/models/profiles/cheetah.json --replay " + source_dir() +
                          "/tests/firmware_host/testdata/runner_body_feedback.log" + " -o " + out +
                          " 2>" + err;
  const int rc = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 1) << cmd;
  const std::string text = slurp(err);
  EXPECT_NE(text.find("'q:rootx': runner.observation_unit says 'rad'"), std::string::npos) << text;
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  EXPECT_FALSE(std::ifstream(out).good());
}

// The quadruped's torso position comes from its body node and its hinges from their motors; a
// servo activation in a model that has no servos (position actions) is the first element the
// runner cannot source, and the refusal names it.
TEST(RunnerBody, QuadrupedRefusalNamesTheFirstUnsourceableElement) {
  const profile::RobotProfile quad = load("quadruped.json");
  std::vector<std::string> names = {"xpos:torso:0",       "xpos:torso:1",       "xpos:torso:2",
                                    "q:yaw_front_left",   "q:pitch_front_left", "q:knee_front_left",
                                    "q:ankle_front_left", "act:yaw_front_left"};
  std::vector<std::string> units = {"m", "m", "m", "rad", "rad", "rad", "rad", "rad"};
  while (names.size() < 81) {
    names.push_back("upright:torso");
    units.push_back("1");
  }
  Loaded l;
  load_bytes(testing::runner_test_model(false, 0.0f, 81, 16, 10000000,
                                        [&](ModelWriter& w) {
                                          w.set_array_string("runner.observation", names);
                                          w.set_array_string("runner.observation_unit", units);
                                        }),
             &l);
  Runner r;
  std::string error;
  EXPECT_FALSE(r.configure(l.model, quad, RunnerOptions{}, &error));
  EXPECT_EQ(error,
            "runner.observation[7] 'act:yaw_front_left': neither a motor's feedback (q, qd, tau of "
            "profile 'quadruped''s motors) nor a field of its body_state node, so the runner "
            "cannot source it");
}

TEST(RunnerBody, NoSampleMeansDamping) {
  Loaded l;
  load_bytes(testing::runner_body_model(false, 0.0f), &l);
  const profile::RobotProfile prof = load("cheetah.json");
  Runner r;
  std::string error;
  ASSERT_TRUE(r.configure(l.model, prof, RunnerOptions{}, &error)) << error;
  std::array<mit::ReplyRaw, 6> fb{};
  feedback(7, 6, fb.data());
  std::array<mit::CommandRaw, 6> cmd{};
  r.step(fb.data(), nullptr, cmd.data());
  for (int i = 0; i < 6; ++i) {
    const mit::CommandRaw d = r.damping(i, fb[static_cast<size_t>(i)]);
    EXPECT_EQ(cmd[static_cast<size_t>(i)].p, d.p);
    EXPECT_EQ(cmd[static_cast<size_t>(i)].kp, 0);
    EXPECT_EQ(cmd[static_cast<size_t>(i)].kd, d.kd);
    EXPECT_GT(d.kd, 0);
  }
  EXPECT_EQ(r.counters().body_missing, 1u);
}

TEST(RunnerBody, StepAllocatesNothing) {
#if !defined(DODONT_COUNT_ALLOCATIONS)
  GTEST_SKIP() << "allocation counting is off in sanitizer builds";
#else
  Loaded l;
  load_bytes(testing::runner_body_model(true, 0.0f), &l);
  const profile::RobotProfile prof = load("cheetah.json");
  Runner r;
  std::string error;
  ASSERT_TRUE(r.configure(l.model, prof, RunnerOptions{}, &error)) << error;
  std::array<mit::ReplyRaw, 6> fb{};
  std::array<int16_t, 6> body{};
  std::array<mit::CommandRaw, 6> cmd{};
  const long before = dodont::testing::heap_allocations();
  for (int s = 0; s < 5000; ++s) {
    feedback(s, 6, fb.data());
    for (int f = 0; f < 6; ++f) body[static_cast<size_t>(f)] = static_cast<int16_t>(s * 13 - f);
    r.step(fb.data(), body.data(), cmd.data());
  }
  EXPECT_EQ(dodont::testing::heap_allocations() - before, 0);
  EXPECT_EQ(r.counters().steps, 5000u);
#endif
}

// Replay of a log with the body node's frames (a late start, a lost sample, then a repeated
// counter): the same command frames byte for byte, and damping from the repeat on.
TEST(RunnerReplay, BodyStateGoldenLog) {
  const std::string dir = source_dir() + "/tests/firmware_host/testdata/";
  for (const char* kernels : {"auto", "reference"}) {
    const std::string out = ::testing::TempDir() + "runner_body_out_" + kernels + ".log";
    const std::string err = ::testing::TempDir() + "runner_body_out_" + kernels + ".err";
    const std::string cmd = binary_dir() + "/bin/dodont-run --model " + dir +
                            "runner_body_golden.ddnt --profile " + source_dir() +
                            "/models/profiles/cheetah.json --replay " + dir +
                            "runner_body_feedback.log --can can0,can1 --skill forward -q "
                            "--kernels " +
                            kernels + " -o " + out + " 2>" + err;
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    const std::string want = slurp(dir + "runner_body_commands.log");
    ASSERT_FALSE(want.empty());
    EXPECT_TRUE(slurp(out) == want)
        << "command frames differ from the golden log (" << kernels << ")";
    const std::string text = slurp(err);
    EXPECT_NE(text.find("body state repeated counter -> damping"), std::string::npos) << text;
    EXPECT_NE(text.find("body-state samples 393 frames 788 lost 1 faults 1"), std::string::npos)
        << text;
  }
}

// ---- servo action mode (runner/servo_model.h): the host computes position servos ----

// One runner step then four servo ticks (one 10 ms runner period at the 2 ms bridge period): every
// motor's torque is the servos' (recomputed in double from the feedback and the filtered act),
// in torque commands (kp = kd = 0), the observation's act elements are the host's state, and
// nothing is allocated.
TEST(RunnerServo, HingeTorquesAreTheServosForcesThroughTheTransmission) {
  using testing::kServoJoints, testing::kServoKp, testing::kServoOff, testing::kServoScale,
      testing::kServoT, testing::kServoTau;
  Loaded l;
  load_bytes(testing::runner_servo_model(), &l);
  const profile::RobotProfile prof = load("cheetah.json");
  Runner r;
  ASSERT_NO_FATAL_FAILURE(configure_forward(&r, l, prof));
  ASSERT_TRUE(r.has_servo());
  std::array<mit::ReplyRaw, 6> fb{};
  feedback_in_limits(3, prof, fb.data());
  std::vector<double> q(6);
  for (int i = 0; i < 6; ++i) {
    const profile::MotorProfile& m = prof.motors[static_cast<size_t>(i)];
    // a fifth of a pose inside the limits keeps every servo torque inside the profile's limits
    q[static_cast<size_t>(i)] =
        0.2 * (m.direction * mit::uint_to_float(fb[static_cast<size_t>(i)].p, -m.ranges.p_max,
                                                m.ranges.p_max, 16) +
               m.offset_rad);
    fb[static_cast<size_t>(i)].p = static_cast<uint16_t>(mit::float_to_uint(
        static_cast<float>(m.direction * (q[static_cast<size_t>(i)] - m.offset_rad)),
        -m.ranges.p_max, m.ranges.p_max, 16));
    q[static_cast<size_t>(i)] =
        m.direction *
            mit::uint_to_float(fb[static_cast<size_t>(i)].p, -m.ranges.p_max, m.ranges.p_max, 16) +
        m.offset_rad;
  }
  std::array<mit::CommandRaw, 6> cmd{};
#if defined(DODONT_COUNT_ALLOCATIONS)
  const long before = dodont::testing::heap_allocations();
#endif
  r.step(fb.data(), cmd.data());
  for (int t = 0; t < 4; ++t) r.servo_tick(fb.data(), cmd.data());
#if defined(DODONT_COUNT_ALLOCATIONS)
  EXPECT_EQ(dodont::testing::heap_allocations() - before, 0);
#endif
  // the act the last tick's torques used: three Euler steps of h = 2 ms from 0 (tau 0: ctrl)
  const double h = 0.002;
  std::vector<double> act(4);
  for (int a = 0; a < 4; ++a) {
    const double u = std::clamp(r.action()[a] / 32768.0, -1.0, 1.0);
    const double ctrl = kServoOff[static_cast<size_t>(a)] + kServoScale[static_cast<size_t>(a)] * u;
    double x = 0;
    for (int k = 0; k < 4; ++k)
      x = kServoTau[static_cast<size_t>(a)] > 0
              ? x + h * (ctrl - x) / kServoTau[static_cast<size_t>(a)]
              : ctrl;
    act[static_cast<size_t>(a)] = x;
  }
  for (int j = 0; j < 6; ++j) {
    double tau = 0;
    for (int a = 0; a < 4; ++a) {
      double len = 0;
      for (int k = 0; k < 6; ++k)
        len += kServoT[static_cast<size_t>(a * 6 + k)] * q[static_cast<size_t>(k)];
      tau += kServoT[static_cast<size_t>(a * 6 + j)] * kServoKp[static_cast<size_t>(a)] *
             (act[static_cast<size_t>(a)] - len);
    }
    const profile::MotorProfile& m = prof.motors[static_cast<size_t>(j)];
    const mit::CommandRaw& c = cmd[static_cast<size_t>(j)];
    EXPECT_EQ(c.kp, 0);
    EXPECT_EQ(c.kd, 0);
    ASSERT_LT(std::fabs(tau), m.torque_limit_nm) << j;
    const double got =
        m.direction * mit::uint_to_float(c.t, -m.ranges.t_max, m.ranges.t_max, mit::kTorqueBits);
    EXPECT_NEAR(got, tau, 2 * m.ranges.t_max / 4095.0 + 1e-3)
        << kServoJoints[static_cast<size_t>(j)];
  }
  EXPECT_EQ(r.counters().steps, 1u);
}

TEST(RunnerServo, ServoMetadataThatDoesNotFitIsOneLine) {
  const profile::RobotProfile prof = load("cheetah.json");
  struct Case {
    std::function<void(ModelWriter&)> edit;
    const char* want;
  };
  const std::vector<Case> cases = {
      {[](ModelWriter& w) {
         w.set_array_f32("runner.servo_kp", {1, 2, 3});
       },
       "runner.servo_kp has 3 entries, runner.action 4"},
      {[](ModelWriter& w) {
         w.set_array_string("runner.servo_joints",
                            {"bthigh", "bshin", "bfoot", "fthigh", "fshin", "tail"});
       },
       "runner.servo_joints[5] 'tail': not a motor of profile 'cheetah'"},
      {[](ModelWriter& w) {
         w.set_array_string("runner.servo_joints", {"bthigh", "bshin", "bfoot", "fthigh", "fshin"});
         w.set_array_f32("runner.servo_transmission", std::vector<float>(20, 0.5f));
       },
       "motor 'ffoot' is in no servo's transmission"},
      {[](ModelWriter& w) {
         w.set_array_f32("runner.action_scale_rad", {1, 1, 1, 1});
       },
       "runner.action_scale_rad does not apply to runner.action_mode 'servo'"},
      {[](ModelWriter& w) { w.set_u32("runner.period_ns", 3000000); },
       "runner.period_ns 3000000 is not a multiple of the profile period 2000000"},
      {[](ModelWriter& w) {
         w.set_array_string("runner.observation",
                            {"q:bthigh", "q:bshin", "q:bfoot", "q:fthigh", "q:fshin", "q:ffoot",
                             "qd:bthigh", "qd:bshin", "qd:bfoot", "qd:fthigh", "qd:fshin",
                             "qd:ffoot", "act:s_bthigh", "act:s_back", "act:s_front", "act:nope"});
       },
       "runner.observation[15] 'act:nope': no servo of that name in runner.action"},
      // found by runner_config_fuzz: a huge output scale once overflowed the ctrl map
      {[](ModelWriter& w) {
         w.set_array_f32("policy.output0.scale", {1e30f, 1e30f, 1e30f, 1e30f});
       },
       "policy.output0 scale of 's_bthigh' gives no integer ctrl map"},
      // and a huge transmission once made inf - inf = NaN torque coefficients
      {[](ModelWriter& w) {
         std::vector<float> t = testing::kServoT;
         t[0] = 3e38f;
         w.set_array_f32("runner.servo_transmission", t);
       },
       "runner.servo_transmission has an entry that is not finite or above 1000"},
  };
  for (const Case& c : cases) expect_refused(testing::runner_servo_model(c.edit), prof, c.want);
}

// ---- hostile model files: each is one clear line at configure time, nothing is stepped ----

// Values a damaged or hostile file can carry that once crashed the host (a NaN goal index became
// INT_MIN and the goal write went far outside its buffer), disarmed the safety monitor without a
// word (a NaN or -2^31 score zero point, a -inf threshold), or reached undefined float-to-int casts
// (NaN skills, a NaN goal).
TEST(RunnerHostile, ValuesThatWouldCrashOrDisarmTheRunnerAreRefused) {
  const profile::RobotProfile prof = load("cheetah.json");
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  RunnerOptions goal;
  goal.mode = SkillMode::kGoal;
  goal.goal = {0.6, -0.4};
  const auto with_phi = [&](const std::function<void(ModelWriter&)>& edit) {
    return testing::runner_test_model(false, 0.0f, 12, 6, 10000000, [&](ModelWriter& w) {
      testing::add_linear_graph(w, "phi", kPhiW, testing::runner_obs_scale(12), kPhiOutScale);
      edit(w);
    });
  };
  expect_refused(with_phi([&](ModelWriter& w) {
                   w.set_array_f32("runner.goal_indices", {nan, 1});
                 }),
                 prof, "runner.goal_indices[0] is not an index into the observation", goal);
  expect_refused(with_phi([&](ModelWriter& w) {
                   w.set_array_f32("runner.goal_indices", {0.5f, 1});
                 }),
                 prof, "runner.goal_indices[0] is not an index into the observation", goal);
  {  // more goal indices than observation elements: refused before its arrays are written
    RunnerOptions long_goal = goal;
    long_goal.goal.assign(300, 0.0);
    const std::vector<float> many(300, 0.0f);
    expect_refused(with_phi([&](ModelWriter& w) { w.set_array_f32("runner.goal_indices", many); }),
                   prof, "runner.goal_indices has 300 entries, more than 256", long_goal);
  }
  RunnerOptions nan_goal = goal;
  nan_goal.goal = {std::nan(""), 0.1};
  expect_refused(with_phi([](ModelWriter&) {}), prof, "--goal has a non-finite value", nan_goal);
  const auto safety = [&](const std::function<void(ModelWriter&)>& edit) {
    return testing::runner_test_model(true, 0.5f, 12, 6, 10000000, edit);
  };
  expect_refused(
      safety([&](ModelWriter& w) { w.set_array_f32("safety.output0.zero_point", {nan}); }), prof,
      "safety.output0.zero_point has an entry that is not finite");
  expect_refused(safety([](ModelWriter& w) {
                   w.set_array_f32("safety.output0.zero_point", {-2147483648.0f});
                 }),
                 prof, "safety.output0.zero_point has an entry that is not finite or outside");
  expect_refused(safety([&](ModelWriter& w) { w.set_f32("runner.safety_threshold", -inf); }), prof,
                 "the monitor could never trip");
  expect_refused(safety([](ModelWriter& w) { w.set_f32("runner.safety_threshold", -5.0f); }), prof,
                 "the monitor could never trip");
  expect_refused(safety([&](ModelWriter& w) {
                   w.set_array_f32("runner.skills", {nan, 0.1f, 0.0f, 0.0f});
                 }),
                 prof, "runner.skills has a non-finite value");
  RunnerOptions nan_skill;
  nan_skill.skill = {std::nan(""), 0.0};
  expect_refused(testing::runner_test_model(false, 0.0f), prof, "--skill has a non-finite value",
                 nan_skill);
  // The original of each configures: the refusals are the values, not the models.
  Loaded ok;
  load_bytes(safety([](ModelWriter&) {}), &ok);
  Runner r;
  std::string error;
  EXPECT_TRUE(r.configure(ok.model, prof, RunnerOptions{}, &error)) << error;
}

// arena_bytes edited to 4 GiB with the CRC recomputed: dodont-run's model reader refuses it in one
// line (the plan needs kilobytes) before anything is allocated.
TEST(RunnerHostile, AnArenaLargerThanThePlanIsRefused) {
  std::vector<uint8_t> bytes = testing::runner_test_model(true, 0.0f);
  format::store_u64(bytes.data() + 40, uint64_t{1} << 32);
  format::store_u32(bytes.data() + 32, 0);
  format::store_u32(bytes.data() + 32, format::crc32c(bytes.data(), bytes.size()));
  const std::string path = ::testing::TempDir() + "runner_big_arena.ddnt";
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  FileStorage storage;
  Model m{};
  std::string error;
  EXPECT_FALSE(load_model_file(path, &storage, &m, &error));
  EXPECT_NE(error.find("arena_bytes 4294967296 is more than the plan needs"), std::string::npos)
      << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);
}

// dodont-run --model DIR used to abort on an uncaught std::length_error.
TEST(RunnerHostile, ADirectoryAsTheModelIsOneLine) {
  FileStorage storage;
  Model m{};
  std::string error;
  EXPECT_FALSE(load_model_file(::testing::TempDir(), &storage, &m, &error));
  EXPECT_NE(error.find("not a regular file"), std::string::npos) << error;
}

// A replay log whose timestamps jump (a day's gap, a damaged stamp) is not one run: refused before
// a frame is written, instead of ticking through the whole gap.
TEST(RunnerHostile, AReplayLogWithAGapIsRefused) {
  const std::string dir = source_dir() + "/tests/firmware_host/testdata/";
  std::ifstream in(dir + "runner_feedback.log");
  const std::string path = ::testing::TempDir() + "runner_gap.log";
  std::ofstream out(path);
  std::string line;
  for (int k = 0; std::getline(in, line); ++k) {
    if (k == 100) line.replace(1, 10, "1704153600");  // one day later
    out << line << "\n";
  }
  out.close();
  ReplayLog rl;
  std::string error;
  ASSERT_TRUE(read_replay_log(path, &rl, stderr, &error)) << error;
  const profile::RobotProfile prof = load("cheetah.json");
  Loaded l;
  load_bytes(testing::runner_test_model(true, 0.0f), &l);
  Runner r;
  ASSERT_NO_FATAL_FAILURE(configure_forward(&r, l, prof));
  can::CandumpWriter cmds;
  const std::string cmd_path = ::testing::TempDir() + "runner_gap_out.log";
  ASSERT_TRUE(cmds.open(cmd_path, &error)) << error;
  ReplayResult rr;
  EXPECT_FALSE(run_replay(r, prof, rl, {"can0", "can1"}, &cmds, stderr, nullptr, &rr, &error));
  EXPECT_NE(error.find("record 101 is 86400"), std::string::npos) << error;
  EXPECT_NE(error.find("not one continuous run"), std::string::npos) << error;
  EXPECT_EQ(rr.frames_out, 0u);
  ASSERT_TRUE(cmds.close(&error));
}

}  // namespace
}  // namespace dodont::runner
