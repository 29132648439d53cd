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
  // "position": target = offset + scale * a (rad or m; position servos).
  std::string action_mode;
  std::vector<float> action_offset, action_scale;
  int64_t period_ns = 0;  // simulated time per env step (one policy decision)
};

// Reads the layout off the loaded model (names from the MJCF, ranges from the actuators).
// Throws EnvError for an actuator that is neither a plain motor nor a position servo, or an
// action layout that mixes the two.
HostLayout host_layout(const RobotModel& model);

}  // namespace dodont::envs
