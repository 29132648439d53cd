// Robot models: the MJCF files compile to the published DMC dimensions, masses, joints and
// actuators; the model search and every load error give one clear line.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include <unistd.h>

#include "envs/joint_table.h"
#include "envs/robot_model.h"

namespace dodont::envs {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

double total_mass(const mjModel* m) {
  double sum = 0.0;
  for (int b = 0; b < m->nbody; ++b) sum += m->body_mass[b];
  return sum;
}

// A scratch folder removed at the end of the test.
struct TempDir {
  TempDir() {
    path = std::filesystem::temp_directory_path() /
           ("dodont_envs_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  std::filesystem::path write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name) << text;
    return path / name;
  }
  std::filesystem::path path;
};

// Sets DODONT_MODELS_DIR for one scope, restoring the previous value.
struct ScopedModelsDir {
  explicit ScopedModelsDir(const std::filesystem::path& dir) {
    if (const char* old = std::getenv("DODONT_MODELS_DIR")) saved = old, had = true;
    ::setenv("DODONT_MODELS_DIR", dir.c_str(), 1);
  }
  ~ScopedModelsDir() {
    if (had) {
      ::setenv("DODONT_MODELS_DIR", saved.c_str(), 1);
    } else {
      ::unsetenv("DODONT_MODELS_DIR");
    }
  }
  std::string saved;
  bool had = false;
};

std::string load_error(Robot robot, const std::filesystem::path& path) {
  try {
    load_robot_file(robot, path);
  } catch (const EnvError& e) {
    return e.what();
  }
  return "";
}

TEST(RobotModel, CheetahHasDmcDimensionsMassesAndRates) {
  auto model = load_robot(Robot::kCheetah);
  const mjModel* m = model->mj();
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->nv, 9);
  EXPECT_EQ(m->nu, 6);
  EXPECT_EQ(m->na, 0);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.01);
  EXPECT_DOUBLE_EQ(model->spec().physics_timestep * model->spec().control_substeps, 0.01);
  EXPECT_DOUBLE_EQ(model->spec().env_step_seconds(), 0.02);
  // settotalmass 14 and the DMC per-body masses compiled by MuJoCo 2.2.2
  // (docs/facts/metra-dmc.md §2.3).
  EXPECT_NEAR(total_mass(m), 14.0, 1e-9);
  const std::pair<const char*, double> masses[] = {
      {"torso", 6.2502},  {"bthigh", 1.5435}, {"bshin", 1.5874}, {"bfoot", 1.0954},
      {"fthigh", 1.4381}, {"fshin", 1.2008},  {"ffoot", 0.8845}};
  for (const auto& [name, kg] : masses) {
    int id = mj_name2id(m, mjOBJ_BODY, name);
    ASSERT_GE(id, 0) << name;
    EXPECT_NEAR(m->body_mass[id], kg, 6e-5) << name;
  }
}

TEST(RobotModel, CheetahJointTableMatchesDmc) {
  auto joints = joint_table(*load_robot(Robot::kCheetah));
  struct Row {
    const char* name;
    JointKind kind;
    double lo_deg, hi_deg, stiffness, damping;
  };
  // DMC cheetah joint table (docs/facts/metra-dmc.md §2.3); root joints unlimited with no stiffness
  // or damping.
  const Row expected[] = {{"rootx", JointKind::kSlide, 0, 0, 0, 0},
                          {"rootz", JointKind::kSlide, 0, 0, 0, 0},
                          {"rooty", JointKind::kHinge, 0, 0, 0, 0},
                          {"bthigh", JointKind::kHinge, -30, 60, 240, 6},
                          {"bshin", JointKind::kHinge, -50, 50, 180, 4.5},
                          {"bfoot", JointKind::kHinge, -230, 50, 120, 3},
                          {"fthigh", JointKind::kHinge, -57, 0.4, 180, 4.5},
                          {"fshin", JointKind::kHinge, -70, 50, 120, 3},
                          {"ffoot", JointKind::kHinge, -28, 28, 60, 1.5}};
  ASSERT_EQ(joints.size(), std::size(expected));
  for (size_t i = 0; i < joints.size(); ++i) {
    SCOPED_TRACE(expected[i].name);
    EXPECT_EQ(joints[i].name, expected[i].name);
    EXPECT_EQ(joints[i].kind, expected[i].kind);
    EXPECT_EQ(joints[i].qpos_adr, static_cast<int>(i));
    EXPECT_EQ(joints[i].limited, i >= 3);
    EXPECT_NEAR(joints[i].range_lo, expected[i].lo_deg * kDeg, 1e-9);
    EXPECT_NEAR(joints[i].range_hi, expected[i].hi_deg * kDeg, 1e-9);
    EXPECT_DOUBLE_EQ(joints[i].stiffness, expected[i].stiffness);
    EXPECT_DOUBLE_EQ(joints[i].damping, expected[i].damping);
    EXPECT_DOUBLE_EQ(joints[i].armature, i >= 3 ? 0.1 : 0.0);
  }
}

TEST(RobotModel, CheetahMotorsHaveDmcGearsAndUnitRange) {
  auto acts = actuator_table(*load_robot(Robot::kCheetah));
  const char* names[] = {"bthigh", "bshin", "bfoot", "fthigh", "fshin", "ffoot"};
  const double gears[] = {120, 90, 60, 90, 60, 30};
  ASSERT_EQ(acts.size(), 6u);
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(acts[i].target, names[i]);
    EXPECT_EQ(acts[i].kind, ActuatorKind::kMotor);
    EXPECT_FALSE(acts[i].on_tendon);
    EXPECT_DOUBLE_EQ(acts[i].ctrl_lo, -1.0);
    EXPECT_DOUBLE_EQ(acts[i].ctrl_hi, 1.0);
    EXPECT_DOUBLE_EQ(acts[i].gear, gears[i]);
  }
}

TEST(RobotModel, QuadrupedHasDmcDimensionsMassesAndRates) {
  auto model = load_robot(Robot::kQuadruped);
  const mjModel* m = model->mj();
  EXPECT_EQ(m->nq, 23);
  EXPECT_EQ(m->nv, 22);
  EXPECT_EQ(m->nu, 12);
  EXPECT_EQ(m->na, 12);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.005);
  EXPECT_EQ(model->spec().control_substeps, 4);
  EXPECT_DOUBLE_EQ(model->spec().physics_timestep * model->spec().control_substeps, 0.02);
  EXPECT_DOUBLE_EQ(model->spec().env_step_seconds(), 0.04);
  EXPECT_NEAR(total_mass(m), 107.118, 1e-3);
  EXPECT_NEAR(m->body_mass[mj_name2id(m, mjOBJ_BODY, "torso")], 67.858, 1e-3);
  // 36 sensor values: accel, gyro, velocimeter (3 each), 4 forces, 4 torques, COM
  // (docs/facts/metra-dmc.md §2.4).
  EXPECT_EQ(m->nsensordata, 36);
  EXPECT_EQ(m->ntendon, 12);
  EXPECT_EQ(m->neq, 4);
}

TEST(RobotModel, QuadrupedJointAndServoTablesMatchDmc) {
  auto model = load_robot(Robot::kQuadruped);
  auto joints = joint_table(*model);
  ASSERT_EQ(joints.size(), 17u);
  EXPECT_EQ(joints[0].kind, JointKind::kFree);
  const char* legs[] = {"front_left", "front_right", "back_right", "back_left"};
  const char* parts[] = {"yaw", "pitch", "knee", "ankle"};
  const double lo[] = {-50, -20, -60, -45}, hi[] = {50, 60, 50, 55};
  for (int l = 0; l < 4; ++l) {
    for (int p = 0; p < 4; ++p) {
      const JointInfo& j = joints[static_cast<size_t>(1 + 4 * l + p)];
      SCOPED_TRACE(j.name);
      EXPECT_EQ(j.name, std::string(parts[p]) + "_" + legs[l]);
      EXPECT_EQ(j.qpos_adr, 7 + 4 * l + p);
      EXPECT_TRUE(j.limited);
      EXPECT_NEAR(j.range_lo, lo[p] * kDeg, 1e-9);
      EXPECT_NEAR(j.range_hi, hi[p] * kDeg, 1e-9);
      EXPECT_DOUBLE_EQ(j.damping, 30.0);
    }
  }
  auto acts = actuator_table(*model);
  ASSERT_EQ(acts.size(), 12u);
  const char* kinds[] = {"yaw", "lift", "extend"};
  const double clo[] = {-1, -1, -0.8}, chi[] = {1, 1.1, 0.8};
  for (int l = 0; l < 4; ++l) {
    for (int k = 0; k < 3; ++k) {
      const ActuatorInfo& a = acts[static_cast<size_t>(3 * l + k)];
      SCOPED_TRACE(a.name);
      EXPECT_EQ(a.target, std::string(kinds[k]) + "_" + legs[l]);
      EXPECT_EQ(a.on_tendon, k != 0);
      EXPECT_EQ(a.kind, ActuatorKind::kPositionServo);
      EXPECT_DOUBLE_EQ(a.kp, 1000.0);
      EXPECT_DOUBLE_EQ(a.time_constant, 0.1);
      EXPECT_DOUBLE_EQ(a.ctrl_lo, clo[k]);
      EXPECT_DOUBLE_EQ(a.ctrl_hi, chi[k]);
    }
  }
}

TEST(RobotModel, PointMassIsTwoSlidesAndTwoMotors) {
  auto model = load_robot(Robot::kPointMass);
  auto joints = joint_table(*model);
  ASSERT_EQ(joints.size(), 2u);
  EXPECT_EQ(joints[0].name, "x");
  EXPECT_EQ(joints[1].name, "y");
  EXPECT_EQ(joints[0].kind, JointKind::kSlide);
  EXPECT_EQ(actuator_table(*model).size(), 2u);
  EXPECT_DOUBLE_EQ(model->mj()->opt.timestep, 0.01);
}

TEST(RobotModel, ModelsDirVariableIsSearchedFirstAndOnly) {
  TempDir dir;
  std::filesystem::copy_file(find_model_file("point_mass.xml"), dir.path / "point_mass.xml");
  ScopedModelsDir scoped(dir.path);
  EXPECT_EQ(find_model_file("point_mass.xml"), dir.path / "point_mass.xml");
  EXPECT_EQ(load_robot(Robot::kPointMass)->path(), dir.path / "point_mass.xml");
  // The cheetah exists in the source tree, but a set variable is never a fallback.
  try {
    load_robot(Robot::kCheetah);
    FAIL() << "expected EnvError";
  } catch (const EnvError& e) {
    std::string msg = e.what();
    EXPECT_NE(msg.find("'cheetah.xml' not found in DODONT_MODELS_DIR="), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos);
  }
}

TEST(RobotModel, MissingFileIsOneClearError) {
  std::string msg = load_error(Robot::kCheetah, "/nonexistent/cheetah.xml");
  EXPECT_EQ(msg, "model file '/nonexistent/cheetah.xml' does not exist");
}

TEST(RobotModel, BadMjcfIsOneClearError) {
  TempDir dir;
  auto path = dir.write("broken.xml", "<mujoco>\n  <worldbody>\n    <geom type=\"sphere\"/>\n");
  std::string msg = load_error(Robot::kPointMass, path);
  EXPECT_EQ(msg.rfind(path.string() + ": MJCF does not compile: ", 0), 0u) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;

  auto unknown = dir.write("unknown.xml", "<mujoco><worldbody><blob/></worldbody></mujoco>");
  msg = load_error(Robot::kPointMass, unknown);
  EXPECT_NE(msg.find("MJCF does not compile"), std::string::npos) << msg;
  EXPECT_NE(msg.find("blob"), std::string::npos) << msg;
}

TEST(RobotModel, ModelOfAnotherRobotIsRefusedWithTheMismatch) {
  std::string msg = load_error(Robot::kCheetah, find_model_file("point_mass.xml"));
  EXPECT_NE(msg.find("nq is 2, the cheetah env needs 9"), std::string::npos) << msg;
}

TEST(RobotModel, WrongTimestepIsRefused) {
  TempDir dir;
  std::ifstream in(find_model_file("point_mass.xml"));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto at = text.find("timestep=\"0.01\"");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 15, "timestep=\"0.02\"");
  std::string msg = load_error(Robot::kPointMass, dir.write("point_mass.xml", text));
  EXPECT_NE(msg.find("timestep is 0.02"), std::string::npos) << msg;
}

TEST(RobotModelDeathTest, MujocoErrorPrintsOneLineAndExits) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        install_mujoco_handlers();
        mju_error("simulated failure\nsecond line");
      },
      ::testing::ExitedWithCode(1), "dodont: mujoco error: simulated failure; second line\n");
}

TEST(RobotModel, HandlersAreInstalledByLoading) {
  load_robot(Robot::kPointMass);
  EXPECT_NE(mju_user_error, nullptr);
  EXPECT_NE(mju_user_warning, nullptr);
}

}  // namespace
}  // namespace dodont::envs
