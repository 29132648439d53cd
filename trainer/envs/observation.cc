// Observation writers; layouts documented in observation.h (docs/facts/metra-dmc.md §1.6, §2.4).
#include "envs/observation.h"

#include <cmath>
#include <string>

namespace dodont::envs {
namespace {

// Copies n doubles to floats; returns the next output index.
int put(std::span<float> out, int at, const mjtNum* src, int n) {
  for (int i = 0; i < n; ++i) out[static_cast<size_t>(at + i)] = static_cast<float>(src[i]);
  return at + n;
}

int put_asinh(std::span<float> out, int at, const mjtNum* src, int n) {
  for (int i = 0; i < n; ++i) {
    out[static_cast<size_t>(at + i)] = static_cast<float>(std::asinh(src[i]));
  }
  return at + n;
}

void write_quadruped(const RobotModel& model, const mjData* d, std::span<float> out) {
  namespace q = quadruped_obs;
  const ModelIndex& ix = model.index();
  int at = put(out, q::kXyz, d->geom_xpos + 3 * ix.torso_geom, 3);
  at = put(out, at, d->qpos + 7, 16);  // the 16 hinges after the free joint's 7
  at = put(out, at, d->qvel + 6, 16);
  at = put(out, at, d->act, 12);
  at = put(out, at, d->sensordata + ix.velocimeter, 3);
  at = put(out, at, d->xmat + 9 * ix.torso_body + 8, 1);
  at = put(out, at, d->sensordata + ix.imu_accel, 3);
  at = put(out, at, d->sensordata + ix.imu_gyro, 3);
  for (int t = 0; t < 4; ++t) at = put_asinh(out, at, d->sensordata + ix.toe_force[t], 3);
  for (int t = 0; t < 4; ++t) at = put_asinh(out, at, d->sensordata + ix.toe_torque[t], 3);
}

}  // namespace

void write_observation(const RobotModel& model, const mjData* d, std::span<float> out) {
  const RobotSpec& spec = model.spec();
  if (out.size() != static_cast<size_t>(spec.obs_dim)) {
    throw EnvError(std::string(spec.name) + " observation needs " + std::to_string(spec.obs_dim) +
                   " floats, got " + std::to_string(out.size()));
  }
  switch (spec.robot) {
    case Robot::kCheetah:
      put(out, put(out, 0, d->qpos, 9), d->qvel, 9);
      return;
    case Robot::kQuadruped:
      write_quadruped(model, d, out);
      return;
    case Robot::kPointMass:
      put(out, put(out, 0, d->qpos, 2), d->qvel, 2);
      return;
  }
}

}  // namespace dodont::envs
