// The robot's joints and actuators as compiled from its MJCF: what a robot profile (joint <-> CAN
// id, ranges, limits in models/profiles/) is checked against.
#pragma once

#include <string>
#include <vector>

#include "envs/robot_model.h"

namespace dodont::envs {

enum class JointKind { kFree, kBall, kSlide, kHinge };
const char* joint_kind_name(JointKind kind);  // "free", "ball", "slide", "hinge"

struct JointInfo {
  std::string name;
  JointKind kind;
  int qpos_adr;     // first index into qpos
  int dof_adr;      // first index into qvel
  bool limited;     // false: range is 0 0
  double range_lo;  // rad (hinge) or m (slide)
  double range_hi;
  double stiffness;  // N m/rad or N/m
  double damping;    // N m s/rad or N s/m, of its first dof
  double armature;   // kg m^2 or kg, of its first dof
};

// How an actuator turns ctrl into force: torque motors (cheetah, point mass) or first-order
// filtered position servos (quadruped).
enum class ActuatorKind { kMotor, kPositionServo };

struct ActuatorInfo {
  std::string name;
  ActuatorKind kind;
  std::string target;  // joint or tendon name
  bool on_tendon;
  double ctrl_lo;  // ctrl range; actions in [-1, 1] map linearly onto it
  double ctrl_hi;
  double gear;           // force = gear * ctrl for motors
  double kp;             // servos: force = kp * (act - length); 0 for motors
  double time_constant;  // s, servos' filter on ctrl; 0 for motors
};

// In model order (qpos order for joints; ctrl order for actuators).
std::vector<JointInfo> joint_table(const RobotModel& model);
std::vector<ActuatorInfo> actuator_table(const RobotModel& model);

}  // namespace dodont::envs
