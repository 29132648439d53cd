// State observations with global position (METRA's custom DMC tasks), one function per robot.
#pragma once

#include <mujoco/mujoco.h>

#include <span>

#include "envs/robot_model.h"

namespace dodont::envs {

// Writes the robot's observation of d into out (spec().obs_dim floats, else EnvError):
//   cheetah (18):   qpos (9: rootx, rootz, rooty, bthigh, bshin, bfoot, fthigh, fshin, ffoot),
//                   qvel (9), same order;
//   quadruped (81): torso geom xyz (3), then DMC's 78: hinge qpos (16), hinge qvel (16),
//                   actuator activations (12), velocimeter (3, torso frame), torso upright
//                   (xmat zz, 1), imu accelerometer (3) and gyro (3), arcsinh of the 4 toe force
//                   sensors then the 4 toe torque sensors (24), toes FL, FR, BR, BL;
//   point mass (4): x, y, v_x, v_y.
// Units are MuJoCo's (m, rad, m/s, rad/s, N, N m); nothing is normalised.
void write_observation(const RobotModel& model, const mjData* d, std::span<float> out);

// Named ranges of the quadruped observation, for tests and plots.
namespace quadruped_obs {
inline constexpr int kXyz = 0;             // 3
inline constexpr int kJointPos = 3;        // 16
inline constexpr int kJointVel = 19;       // 16
inline constexpr int kActivation = 35;     // 12
inline constexpr int kTorsoVelocity = 47;  // 3
inline constexpr int kTorsoUpright = 50;   // 1
inline constexpr int kImu = 51;            // 6
inline constexpr int kForceTorque = 57;    // 24
inline constexpr int kSize = 81;
}  // namespace quadruped_obs

}  // namespace dodont::envs
