// Initial-state distributions of each robot (docs/facts/metra-dmc.md §2.3, §2.4).
#pragma once

#include <mujoco/mujoco.h>

#include "envs/rng.h"
#include "envs/robot_model.h"

namespace dodont::envs {

// The point mass starts uniformly in this square around the origin (ours), at rest.
inline constexpr double kPointMassStartHalfWidth = 0.1;
// DMC cheetah: settling physics steps after the joint sample.
inline constexpr int kCheetahSettleSteps = 200;
// METRA quadruped: std of the Gaussian added to the identity quaternion.
inline constexpr double kQuadrupedQuatNoise = 0.02;

// Resets d and draws an initial state, leaving time = 0, ctrl = 0 and d fully computed
// (mj_forward), ready for mj_step2:
//   cheetah:    every limited joint ~ U(range), the root at 0, then 200 physics steps with zero
//               control to settle, then time = 0 (DMC Cheetah.initialize_episode);
//   quadruped:  x = y = 0, orientation normalise((1, 0, 0, 0) + 0.02 N(0, I4)) (METRA), joints
//               and velocities 0, height raised from 0 in 1 cm steps until nothing touches
//               (DMC _find_non_contacting_height, at most 10000 tries, else EnvError);
//   point mass: (x, y) ~ U(-0.1, 0.1)^2, at rest.
// Protocol::kStockDmc changes the quadruped's orientation to normalise(N(0, I4)), uniform over
// all orientations (DMC quadruped Move.initialize_episode); the rest is the same.
void sample_initial_state(const RobotModel& model, mjData* d, Rng& rng,
                          Protocol protocol = Protocol::kMetra);

}  // namespace dodont::envs
