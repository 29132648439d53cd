// What a robot host needs to know about an env's observation and action to run a policy trained in
// it: one name and unit per observation element, and what each action element drives and how (the
// `runner.*` metadata of firmware_host/DESIGN.md, written into checkpoints by the trainer).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "envs/robot_model.h"

namespace dodont::envs {

struct HostLayout {
  // Per observation element, in observation order (observation.h): "q:JOINT", "qd:JOINT" for
  // joint positions / velocities; state no motor reports is named too ("xpos:torso:0",
  // "sensor:imu_gyro:2", "asinh:sensor:force_toe_front_left:0", "act:yaw_front_left",
  // "upright:torso"), so a host can tell what it would have to supply.
  std::vector<std::string> observation;
  std::vector<std::string> observation_unit;  // "m", "rad", "m/s", "rad/s", "m/s^2", "1", ...
  // Per action element: the joint (or tendon) its actuator drives.
  std::vector<std::string> action;
  // "torque": actuator force = offset + scale * a (N m; DMC motors, gear * ctrl);
  // "servo": ctrl = offset + scale * a of a (filtered) position servo the host computes from
  // joint feedback (firmware_host/runner/servo_model.h; DMC quadruped). Per action, action names
  // the actuator.
  std::string action_mode;
  std::vector<float> action_offset, action_scale;
  // servo: the hinges the transmissions span, length_a = sum_j transmission[a][j] q_j (row-major,
  // actions x servo_joints), force = kp (act - length), act' = (ctrl - act) / tau (0: act = ctrl).
  std::vector<std::string> servo_joints;
  std::vector<float> servo_transmission, servo_kp, servo_tau_s;
  int64_t period_ns = 0;  // simulated time per env step (one policy decision)
};

// Reads the layout off the loaded model (names from the MJCF, ranges from the actuators).
// Throws EnvError for an actuator that is neither a plain motor nor a position servo (with or
// without filter dynamics, on a joint or a fixed tendon of joints), or a layout mixing the two.
HostLayout host_layout(const RobotModel& model);

}  // namespace dodont::envs
