// Reset distributions: DMC's cheetah, METRA's near-upright quadruped, our point mass.
#include "envs/reset_distribution.h"

#include <cmath>

namespace dodont::envs {
namespace {

void reset_cheetah(const mjModel* m, mjData* d, Rng& rng) {
  // Joint order = qpos order (every cheetah joint has one qpos), so draws follow DMC's order.
  for (int j = 0; j < m->njnt; ++j) {
    if (!m->jnt_limited[j]) continue;
    d->qpos[m->jnt_qposadr[j]] = rng.uniform(m->jnt_range[2 * j], m->jnt_range[2 * j + 1]);
  }
  for (int i = 0; i < kCheetahSettleSteps; ++i) mj_step(m, d);
  d->time = 0.0;
}

void reset_quadruped(const mjModel* m, mjData* d, Rng& rng, bool any_orientation) {
  double q[4] = {1.0, 0.0, 0.0, 0.0};
  for (double& c : q) c = any_orientation ? rng.normal() : c + kQuadrupedQuatNoise * rng.normal();
  mju_normalize4(q);
  d->qpos[0] = 0.0;
  d->qpos[1] = 0.0;
  for (int i = 0; i < 4; ++i) d->qpos[3 + i] = q[i];
  constexpr int kMaxTries = 10000;
  constexpr double kLift = 0.01;  // m per try
  for (int t = 0; t < kMaxTries; ++t) {
    d->qpos[2] = kLift * t;
    mj_forward(m, d);
    if (d->ncon == 0) return;
  }
  throw EnvError("quadruped reset: no contact-free height found in 10000 tries");
}

void reset_point_mass(const mjModel*, mjData* d, Rng& rng) {
  d->qpos[0] = rng.uniform(-kPointMassStartHalfWidth, kPointMassStartHalfWidth);
  d->qpos[1] = rng.uniform(-kPointMassStartHalfWidth, kPointMassStartHalfWidth);
}

}  // namespace

void sample_initial_state(const RobotModel& model, mjData* d, Rng& rng, Protocol protocol) {
  const mjModel* m = model.mj();
  mj_resetData(m, d);
  switch (model.spec().robot) {
    case Robot::kCheetah:
      reset_cheetah(m, d, rng);
      break;
    case Robot::kQuadruped:
      reset_quadruped(m, d, rng, protocol == Protocol::kStockDmc);
      break;
    case Robot::kPointMass:
      reset_point_mass(m, d, rng);
      break;
  }
  mj_forward(m, d);
}

}  // namespace dodont::envs
