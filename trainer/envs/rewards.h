// Evaluation rewards, computed from the simulation state: DMC's tolerance() and the task terms.
#pragma once

#include <mujoco/mujoco.h>

#include "envs/robot.h"
#include "envs/robot_model.h"

namespace dodont::envs {

// dm_control rewards.tolerance(x, bounds=(lo, hi), margin, sigmoid='linear', value_at_margin):
// 1 inside [lo, hi]; outside, 1 - d * (1 - value_at_margin) with d = distance / margin, floored at
// 0; with margin 0, simply 0 outside. (docs/facts/metra-dmc.md §2.2)
double tolerance_linear(double x, double lo, double hi, double margin, double value_at_margin);

// DMC quadruped _upright_reward: tolerance(torso_zz, (1, inf), margin 2, 0, linear) = (1 + zz) / 2.
double quadruped_upright(const RobotModel& model, const mjData* d);

// The task's reward for the current state of d, in [0, 1]. Reads positions, velocities and
// velocity-stage sensors, so d must be past mj_step1 or mj_forward. Throws EnvError when the task
// belongs to another robot.
double task_reward(Task task, const RobotModel& model, const mjData* d);

}  // namespace dodont::envs
