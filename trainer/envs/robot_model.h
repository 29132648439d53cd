// A robot's immutable MuJoCo model: found on disk, loaded once, checked against its RobotSpec, and
// shared read-only by every Env of that robot (MuJoCo's mjModel / mjData split).
#pragma once

#include <mujoco/mujoco.h>

#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>

#include "envs/robot.h"

namespace dodont::envs {

// Every env failure (missing or bad model file, bad action, misuse) is one of these; what() is
// one line that names the file or value at fault.
class EnvError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Where MJCF files are looked for, in this order:
//   1. $DODONT_MODELS_DIR when it is set, and then only there (a set but wrong variable is an
//      error, never a silent fallback to another copy);
//   2. the source tree's models/mjcf, baked in at build time, so build-tree programs and tests see
//      the files being edited;
//   3. the installed copy, <prefix>/share/dodont/mjcf, baked in at build time.
// Returns the first existing <dir>/<file_name>; throws EnvError listing every place searched.
std::filesystem::path find_model_file(const std::string& file_name);

// Installs MuJoCo error and warning handlers (idempotent; load_robot() calls it). Errors print
// "dodont: mujoco error: <message>" on stderr and exit with status 1, instead of MuJoCo's default
// handler, which waits for Enter; warnings print "dodont: mujoco warning: <message>".
void install_mujoco_handlers();

// Ids and sensor addresses the env code reads every step, resolved by name once at load.
struct ModelIndex {
  int torso_body = -1;  // body "torso"
  int torso_geom = -1;  // geom "torso": its position is the coverage coordinate (METRA)
  // Cheetah sensor addresses into sensordata.
  int subtreelinvel = -1;  // torso_subtreelinvel (3)
  int subtreeangmom = -1;  // torso_subtreeangmom (3)
  // Quadruped sensor addresses into sensordata; toes in the order FL, FR, BR, BL.
  int imu_accel = -1;                    // (3)
  int imu_gyro = -1;                     // (3)
  int velocimeter = -1;                  // (3), torso frame
  int toe_force[4] = {-1, -1, -1, -1};   // (3 each)
  int toe_torque[4] = {-1, -1, -1, -1};  // (3 each)
};

class RobotModel {
 public:
  RobotModel(const RobotModel&) = delete;
  RobotModel& operator=(const RobotModel&) = delete;

  const RobotSpec& spec() const { return *spec_; }
  const mjModel* mj() const { return model_.get(); }
  const ModelIndex& index() const { return index_; }
  // The file it was loaded from.
  const std::filesystem::path& path() const { return path_; }

 private:
  friend std::shared_ptr<const RobotModel> load_robot_file(Robot, const std::filesystem::path&);
  struct Deleter {
    void operator()(mjModel* m) const { mj_deleteModel(m); }
  };
  RobotModel(const RobotSpec& spec, mjModel* m, std::filesystem::path path);

  const RobotSpec* spec_;
  std::unique_ptr<mjModel, Deleter> model_;
  ModelIndex index_;
  std::filesystem::path path_;
};

// Loads robot's MJCF found by find_model_file(). Throws EnvError: file not found, MJCF that does
// not compile (MuJoCo's message, on one line), or sizes / timestep / names that differ from the
// robot's spec. Not thread-safe (MuJoCo's XML parser is not); load once, then share.
std::shared_ptr<const RobotModel> load_robot(Robot robot);

// The same from an explicit file.
std::shared_ptr<const RobotModel> load_robot_file(Robot robot, const std::filesystem::path& path);

}  // namespace dodont::envs
