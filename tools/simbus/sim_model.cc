// Loads and prepares the simbus's MuJoCo model and binds profile motors to its joints.
#include "sim_model.h"

#include <exception>

#include "envs/robot.h"
#include "envs/robot_model.h"

namespace dodont::simbus {

ModelPtr load_sim_model(const std::string& robot_or_path, double physics_dt_s, std::string* path,
                        std::string* error) {
  if (!(physics_dt_s > 0 && physics_dt_s <= 0.01)) {
    *error = "physics timestep must be in (0, 10] ms";
    return nullptr;
  }
  const bool is_path =
      robot_or_path.find('/') != std::string::npos ||
      (robot_or_path.size() > 4 && robot_or_path.compare(robot_or_path.size() - 4, 4, ".xml") == 0);
  std::string file = robot_or_path;
  if (!is_path) {
    const auto robot = envs::robot_from_name(robot_or_path);
    if (!robot) {
      *error = "--robot '" + robot_or_path +
               "': not a robot name (cheetah, quadruped, point_mass) nor an MJCF path";
      return nullptr;
    }
    try {
      file = envs::find_model_file(envs::robot_spec(*robot).mjcf_file).string();
    } catch (const std::exception& e) {
      *error = e.what();
      return nullptr;
    }
  }
  envs::install_mujoco_handlers();
  char buf[1024] = "";
  ModelPtr m(mj_loadXML(file.c_str(), nullptr, buf, sizeof buf));
  if (!m) {
    std::string msg(buf);
    for (char& c : msg) {
      if (c == '\n') c = ' ';
    }
    *error = file + ": " + msg;
    return nullptr;
  }
  m->opt.disableflags |= mjDSBL_ACTUATION;
  m->opt.timestep = physics_dt_s;
  *path = file;
  return m;
}

bool bind_profile(const mjModel* m, const profile::RobotProfile& p,
                  std::array<JointBinding, profile::kMaxMotors>* out, std::string* error) {
  std::string hinges;
  for (int j = 0; j < m->njnt; ++j) {
    if (m->jnt_type[j] == mjJNT_HINGE && mj_id2name(m, mjOBJ_JOINT, j) != nullptr) {
      hinges += (hinges.empty() ? "" : ", ") + std::string(mj_id2name(m, mjOBJ_JOINT, j));
    }
  }
  for (int i = 0; i < p.motor_count; ++i) {
    const char* name = p.motors[i].joint;
    const int j = mj_name2id(m, mjOBJ_JOINT, name);
    if (j < 0 || m->jnt_type[j] != mjJNT_HINGE) {
      *error = "profile '" + p.name + "' motor " + std::to_string(i) + " joint '" + name + "' " +
               (j < 0 ? "is not in the model" : "is not a hinge") + " (hinge joints: " + hinges +
               ")";
      return false;
    }
    (*out)[i] = {j, m->jnt_qposadr[j], m->jnt_dofadr[j]};
  }
  for (int a = 0; a < m->nu; ++a) {
    if (m->actuator_trntype[a] != mjTRN_JOINT) continue;
    const int j = m->actuator_trnid[2 * a];
    const char* jname = mj_id2name(m, mjOBJ_JOINT, j);
    if (jname == nullptr || p.find_joint(jname) < 0) {
      const char* aname = mj_id2name(m, mjOBJ_ACTUATOR, a);
      *error = "profile '" + p.name + "' has no motor for joint '" + (jname ? jname : "?") +
               "', which the model's actuator '" + (aname ? aname : "?") + "' drives";
      return false;
    }
  }
  return true;
}

}  // namespace dodont::simbus
