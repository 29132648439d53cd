// Onboard skill runner: golden replay byte for byte, no allocation per step, commands inside the
// bridge limiter's bounds, one clear error for a profile that does not fit, monitor hysteresis.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <new>
#include <sstream>
#include <string>

#include "bridge/joint_map.h"
#include "profile/profile.h"
#include "runner/runner.h"
#include "runner/safety_monitor.h"
#include "runner_models.h"

namespace {
std::atomic<uint64_t> g_allocs{0};
}  // namespace

// Counting operator new; the sanitizers replace the allocator themselves, so sanitizer builds
// leave it out (and skip the allocation test).
#if defined(DODONT_COUNT_ALLOCATIONS)
void* operator new(size_t n) {
  ++g_allocs;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, size_t) noexcept {
  std::free(p);
}
#endif

namespace dodont::runner {
namespace {

std::string source_dir() {
  const char* s = std::getenv("DODONT_SOURCE_DIR");
  return s ? s : ".";
}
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

profile::RobotProfile load(const char* name) {
  profile::RobotProfile p;
  std::string error;
  EXPECT_TRUE(profile::load_profile(source_dir() + "/models/profiles/" + name, &p, &error))
      << error;
  return p;
}

struct Loaded {
  std::vector<uint64_t> storage;
  Model model{};
};
void load_bytes(const std::vector<uint8_t>& bytes, Loaded* l) {
  l->storage.assign(bytes.size() / 8 + 1, 0);
  std::memcpy(l->storage.data(), bytes.data(), bytes.size());
  Error err{};
  ASSERT_EQ(model_load(reinterpret_cast<const uint8_t*>(l->storage.data()), bytes.size(), &l->model,
                       &err),
            Status::kOk)
      << err.message;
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

TEST(Runner, StepAllocatesNothing) {
#if !defined(DODONT_COUNT_ALLOCATIONS)
  GTEST_SKIP() << "allocation counting is off in sanitizer builds";
#endif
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
  const uint64_t before = g_allocs.load();
  for (int s = 0; s < 5000; ++s) {
    feedback(s, 6, fb.data());
    r.step(fb.data(), cmd.data());
  }
  EXPECT_EQ(g_allocs.load() - before, 0u);
  EXPECT_EQ(r.counters().steps, 5000u);
  EXPECT_GT(r.counters().fallback_steps, 0u);  // the scorer trips on this feedback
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
  const profile::RobotProfile quad = load("quadruped.json");  // 12 motors, 24 observations
  Runner r;
  std::string error;
  EXPECT_FALSE(r.configure(l.model, quad, RunnerOptions{}, &error));
  EXPECT_NE(error.find("policy.input0 has 12 elements"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos);

  Loaded l2;  // observation fits (24), actions do not (6 vs 12)
  load_bytes(testing::runner_test_model(false, 0.0f, 24, 6), &l2);
  EXPECT_FALSE(r.configure(l2.model, quad, RunnerOptions{}, &error));
  EXPECT_NE(error.find("6 actions but profile 'quadruped' has 12 motors"), std::string::npos)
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
