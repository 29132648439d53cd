// Joint and actuator tables read from the compiled mjModel.
#include "envs/joint_table.h"

namespace dodont::envs {
namespace {

JointKind kind_of(int mj_type) {
  switch (mj_type) {
    case mjJNT_FREE:
      return JointKind::kFree;
    case mjJNT_BALL:
      return JointKind::kBall;
    case mjJNT_SLIDE:
      return JointKind::kSlide;
    default:
      return JointKind::kHinge;
  }
}

}  // namespace

const char* joint_kind_name(JointKind kind) {
  switch (kind) {
    case JointKind::kFree:
      return "free";
    case JointKind::kBall:
      return "ball";
    case JointKind::kSlide:
      return "slide";
    case JointKind::kHinge:
      return "hinge";
  }
  return "?";
}

std::vector<JointInfo> joint_table(const RobotModel& model) {
  const mjModel* m = model.mj();
  std::vector<JointInfo> out;
  for (int j = 0; j < m->njnt; ++j) {
    const char* name = mj_id2name(m, mjOBJ_JOINT, j);
    int dof = m->jnt_dofadr[j];
    out.push_back(JointInfo{name ? name : "", kind_of(m->jnt_type[j]), m->jnt_qposadr[j], dof,
                            m->jnt_limited[j] != 0, m->jnt_range[2 * j], m->jnt_range[2 * j + 1],
                            m->jnt_stiffness[j], m->dof_damping[dof], m->dof_armature[dof]});
  }
  return out;
}

std::vector<ActuatorInfo> actuator_table(const RobotModel& model) {
  const mjModel* m = model.mj();
  std::vector<ActuatorInfo> out;
  for (int i = 0; i < m->nu; ++i) {
    const char* name = mj_id2name(m, mjOBJ_ACTUATOR, i);
    bool on_tendon = m->actuator_trntype[i] == mjTRN_TENDON;
    const char* target =
        mj_id2name(m, on_tendon ? mjOBJ_TENDON : mjOBJ_JOINT, m->actuator_trnid[2 * i]);
    // Affine bias (0, -kp, 0) against gain kp is MuJoCo's position servo.
    bool servo = m->actuator_biastype[i] == mjBIAS_AFFINE;
    const mjtNum* gain = m->actuator_gainprm + mjNGAIN * i;
    bool filtered = m->actuator_dyntype[i] == mjDYN_FILTER;
    out.push_back(
        ActuatorInfo{name ? name : "", servo ? ActuatorKind::kPositionServo : ActuatorKind::kMotor,
                     target ? target : "", on_tendon, m->actuator_ctrlrange[2 * i],
                     m->actuator_ctrlrange[2 * i + 1], m->actuator_gear[6 * i],
                     servo ? gain[0] : 0.0, filtered ? m->actuator_dynprm[mjNDYN * i] : 0.0});
  }
  return out;
}

}  // namespace dodont::envs
