// The simbus's copy of a robot's MuJoCo model: loaded from a robot name or an MJCF path, turned
// into a torque-controlled model (the MJCF's own actuators are disabled; each emulated motor
// applies its torque to its joint), and checked against a robot profile.
#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <memory>
#include <string>

#include "profile/profile.h"

namespace dodont::simbus {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;

// Where one motor's joint lives in mjData.
struct JointBinding {
  int joint = -1;     // joint id
  int qpos_adr = -1;  // index into qpos
  int dof_adr = -1;   // index into qvel / qfrc_applied
};

// Loads "cheetah", "quadruped", "point_mass" (found like the trainer's envs: $DODONT_MODELS_DIR,
// the source tree, the installed copy) or an MJCF path (anything with '/' or ending in .xml).
// Then:
//   - mjDSBL_ACTUATION is set, so the MJCF actuators (the cheetah's torque motors and the
//     quadruped's filtered position servos on joints and tendons) produce no force: the firmware's
//     PD law is the only actuation, applied through qfrc_applied on each motor's joint;
//   - the timestep becomes physics_dt_s (the firmware closes its PD loop at 40 kHz; the MJCF's
//     5-10 ms steps are too coarse for stiff gains with explicit PD forces).
// On failure returns null and *error is one line. *path receives the file that was loaded.
ModelPtr load_sim_model(const std::string& robot_or_path, double physics_dt_s, std::string* path,
                        std::string* error);

// Maps every profile motor to a hinge joint of the model. Rejects (one line in *error) a profile
// joint that is missing or not a hinge, and a model joint that an MJCF actuator drives directly
// but the profile has no motor for (the robot would have an unpowered joint the policy expects
// to drive).
bool bind_profile(const mjModel* m, const profile::RobotProfile& p,
                  std::array<JointBinding, profile::kMaxMotors>* out, std::string* error);

}  // namespace dodont::simbus
