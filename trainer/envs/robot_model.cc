// Finding, loading and checking robot MJCF files; MuJoCo's error and warning handlers.
#include "envs/robot_model.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string_view>
#include <system_error>

#ifndef DODONT_MJCF_SOURCE_DIR
#error "DODONT_MJCF_SOURCE_DIR must be defined by the build (trainer/envs/CMakeLists.txt)"
#endif
#ifndef DODONT_MJCF_INSTALL_DIR
#error "DODONT_MJCF_INSTALL_DIR must be defined by the build (trainer/envs/CMakeLists.txt)"
#endif

namespace dodont::envs {
namespace {

// MuJoCo messages may span lines ("XML Error: ...\nElement 'x', line 3"); we print one.
std::string one_line(std::string_view text) {
  std::string out;
  for (char c : text) {
    if (c == '\n' || c == '\r') {
      if (!out.empty() && out.back() == ':') {
        out += ' ';
      } else if (!out.empty() && out.back() != ' ') {
        out += "; ";
      }
    } else {
      out += c;
    }
  }
  while (!out.empty() && (out.back() == ' ' || out.back() == ';')) out.pop_back();
  return out;
}

// A MuJoCo error leaves mjData unusable and the handler must not return into MuJoCo, so the
// process ends here with one line instead of MuJoCo's default "press Enter to exit".
void on_mujoco_error(const char* message) {
  std::fprintf(stderr, "dodont: mujoco error: %s\n", one_line(message).c_str());
  std::fflush(stderr);
  std::_Exit(EXIT_FAILURE);
}

void on_mujoco_warning(const char* message) {
  std::fprintf(stderr, "dodont: mujoco warning: %s\n", one_line(message).c_str());
}

bool is_file(const std::filesystem::path& p) {
  std::error_code ec;
  return std::filesystem::is_regular_file(p, ec);
}

// Name -> id, or an EnvError naming the file and the missing element.
int require_id(const mjModel* m, mjtObj type, const char* kind, const char* name,
               const std::filesystem::path& path) {
  int id = mj_name2id(m, type, name);
  if (id < 0) {
    throw EnvError(path.string() + ": no " + kind + " named '" + name + "'");
  }
  return id;
}

int require_sensor(const mjModel* m, const char* name, int dim, const std::filesystem::path& path) {
  int id = require_id(m, mjOBJ_SENSOR, "sensor", name, path);
  if (m->sensor_dim[id] != dim) {
    throw EnvError(path.string() + ": sensor '" + name + "' has dimension " +
                   std::to_string(m->sensor_dim[id]) + ", expected " + std::to_string(dim));
  }
  return m->sensor_adr[id];
}

void check_size(const char* what, int actual, int expected, const RobotSpec& spec,
                const std::filesystem::path& path) {
  if (actual != expected) {
    throw EnvError(path.string() + ": " + what + " is " + std::to_string(actual) + ", the " +
                   spec.name + " env needs " + std::to_string(expected));
  }
}

constexpr const char* kToes[4] = {"front_left", "front_right", "back_right", "back_left"};

}  // namespace

void install_mujoco_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = on_mujoco_error;
    mju_user_warning = on_mujoco_warning;
  });
}

std::filesystem::path find_model_file(const std::string& file_name) {
  if (const char* dir = std::getenv("DODONT_MODELS_DIR"); dir != nullptr && *dir != '\0') {
    std::filesystem::path p = std::filesystem::path(dir) / file_name;
    if (is_file(p)) return p;
    throw EnvError("model file '" + file_name + "' not found in DODONT_MODELS_DIR=" + dir);
  }
  const std::filesystem::path dirs[] = {DODONT_MJCF_SOURCE_DIR, DODONT_MJCF_INSTALL_DIR};
  for (const auto& d : dirs) {
    if (is_file(d / file_name)) return d / file_name;
  }
  throw EnvError("model file '" + file_name + "' not found; searched " + dirs[0].string() + ", " +
                 dirs[1].string() + " (set DODONT_MODELS_DIR to the folder holding it)");
}

RobotModel::RobotModel(const RobotSpec& spec, mjModel* m, std::filesystem::path path)
    : spec_(&spec), model_(m), path_(std::move(path)) {
  // The sizes and rates every env computation below assumes.
  check_size("nq", m->nq, spec.nq, spec, path_);
  check_size("nv", m->nv, spec.nv, spec, path_);
  check_size("nu", m->nu, spec.nu, spec, path_);
  if (std::abs(m->opt.timestep - spec.physics_timestep) > 1e-12) {
    throw EnvError(path_.string() + ": timestep is " + std::to_string(m->opt.timestep) +
                   " s, the " + spec.name + " env needs " + std::to_string(spec.physics_timestep) +
                   " s");
  }
  // Actions map linearly onto ctrlrange, so every actuator must have one.
  for (int i = 0; i < m->nu; ++i) {
    if (!m->actuator_ctrllimited[i] ||
        !(m->actuator_ctrlrange[2 * i] < m->actuator_ctrlrange[2 * i + 1])) {
      throw EnvError(path_.string() + ": actuator " + std::to_string(i) +
                     " has no ctrlrange (actions in [-1, 1] map onto it)");
    }
  }
  index_.torso_body = require_id(m, mjOBJ_BODY, "body", "torso", path_);
  index_.torso_geom = require_id(m, mjOBJ_GEOM, "geom", "torso", path_);
  switch (spec.robot) {
    case Robot::kCheetah:
      index_.subtreelinvel = require_sensor(m, "torso_subtreelinvel", 3, path_);
      index_.subtreeangmom = require_sensor(m, "torso_subtreeangmom", 3, path_);
      break;
    case Robot::kQuadruped:
      check_size("na", m->na, spec.nu, spec, path_);  // the observation carries the activations
      index_.imu_accel = require_sensor(m, "imu_accel", 3, path_);
      index_.imu_gyro = require_sensor(m, "imu_gyro", 3, path_);
      index_.velocimeter = require_sensor(m, "velocimeter", 3, path_);
      for (int t = 0; t < 4; ++t) {
        index_.toe_force[t] =
            require_sensor(m, (std::string("force_toe_") + kToes[t]).c_str(), 3, path_);
        index_.toe_torque[t] =
            require_sensor(m, (std::string("torque_toe_") + kToes[t]).c_str(), 3, path_);
      }
      if (m->jnt_type[0] != mjJNT_FREE) throw EnvError(path_.string() + ": joint 0 is not free");
      break;
    case Robot::kPointMass:
      break;
  }
}

std::shared_ptr<const RobotModel> load_robot_file(Robot robot, const std::filesystem::path& path) {
  install_mujoco_handlers();
  if (!is_file(path)) throw EnvError("model file '" + path.string() + "' does not exist");
  char error[1024] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
  if (m == nullptr) {
    throw EnvError(path.string() + ": MJCF does not compile: " + one_line(error));
  }
  // The constructor owns m from here, also when it throws (model_ is built first).
  return std::shared_ptr<const RobotModel>(new RobotModel(robot_spec(robot), m, path));
}

std::shared_ptr<const RobotModel> load_robot(Robot robot) {
  return load_robot_file(robot, find_model_file(robot_spec(robot).mjcf_file));
}

}  // namespace dodont::envs
