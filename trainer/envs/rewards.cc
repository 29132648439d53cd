// Task rewards (docs/facts/metra-dmc.md §2.2-§2.4, §3; flip from HILP's custom cheetah).
#include "envs/rewards.h"

#include <cmath>
#include <limits>
#include <string>

namespace dodont::envs {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// DMC cheetah _RUN_SPEED (m/s) and HILP cheetah _SPIN_SPEED (kg m^2/s, angular momentum).
constexpr double kCheetahRunSpeed = 10.0;
constexpr double kCheetahSpinSpeed = 5.0;
// DMC quadruped _WALK_SPEED and _RUN_SPEED (m/s).
constexpr double kQuadrupedWalkSpeed = 0.5;
constexpr double kQuadrupedRunSpeed = 5.0;
// Ours: point-mass goal radius and margin (m), and the move-right speed (m/s).
constexpr double kPointGoalRadius = 0.3;
constexpr double kPointGoalMargin = 3.0;
constexpr double kPointRightSpeed = 1.0;

// DMC quadruped Move.get_reward's move term: torso-frame forward velocity against speed s;
// direction -1 rewards the same speed backward.
double quadruped_move(const RobotModel& model, const mjData* d, double speed,
                      double direction = 1.0) {
  double v_forward = direction * d->sensordata[model.index().velocimeter];
  return tolerance_linear(v_forward, speed, kInf, speed, 0.5);
}

}  // namespace

double tolerance_linear(double x, double lo, double hi, double margin, double value_at_margin) {
  if (lo <= x && x <= hi) return 1.0;
  if (margin <= 0.0) return 0.0;
  double d = (x < lo ? lo - x : x - hi) / margin;
  double scaled = d * (1.0 - value_at_margin);
  return scaled < 1.0 ? 1.0 - scaled : 0.0;
}

double quadruped_upright(const RobotModel& model, const mjData* d) {
  double zz = d->xmat[9 * model.index().torso_body + 8];
  return tolerance_linear(zz, 1.0, kInf, 2.0, 0.0);
}

double task_reward(Task task, const RobotModel& model, const mjData* d) {
  const ModelIndex& ix = model.index();
  const Robot robot = model.spec().robot;
  auto require = [&](Robot r) {
    if (robot != r) {
      throw EnvError(std::string("task '") + task_name(task) + "' is not a task of the " +
                     model.spec().name);
    }
  };
  switch (task) {
    case Task::kCheetahRun:
      require(Robot::kCheetah);
      return tolerance_linear(d->sensordata[ix.subtreelinvel], kCheetahRunSpeed, kInf,
                              kCheetahRunSpeed, 0.0);
    case Task::kCheetahRunBackward:
      require(Robot::kCheetah);
      return tolerance_linear(-d->sensordata[ix.subtreelinvel], kCheetahRunSpeed, kInf,
                              kCheetahRunSpeed, 0.0);
    case Task::kCheetahFlip:
      // Positive angular momentum about +y turns the nose down: a forward flip.
      require(Robot::kCheetah);
      return tolerance_linear(d->sensordata[ix.subtreeangmom + 1], kCheetahSpinSpeed, kInf,
                              kCheetahSpinSpeed, 0.0);
    case Task::kQuadrupedWalk:
      require(Robot::kQuadruped);
      return quadruped_upright(model, d) * quadruped_move(model, d, kQuadrupedWalkSpeed);
    case Task::kQuadrupedRun:
      require(Robot::kQuadruped);
      return quadruped_upright(model, d) * quadruped_move(model, d, kQuadrupedRunSpeed);
    case Task::kQuadrupedUpright:
      require(Robot::kQuadruped);
      return quadruped_upright(model, d);
    case Task::kQuadrupedRunBackward:
      require(Robot::kQuadruped);
      return quadruped_upright(model, d) * quadruped_move(model, d, kQuadrupedRunSpeed, -1.0);
    case Task::kPointMassReach: {
      require(Robot::kPointMass);
      double dx = d->qpos[0] - kPointMassGoal[0];
      double dy = d->qpos[1] - kPointMassGoal[1];
      return tolerance_linear(std::hypot(dx, dy), 0.0, kPointGoalRadius, kPointGoalMargin, 0.0);
    }
    case Task::kPointMassMoveRight:
      require(Robot::kPointMass);
      return tolerance_linear(d->qvel[0], kPointRightSpeed, kInf, kPointRightSpeed, 0.0);
  }
  throw EnvError("unknown task");
}

}  // namespace dodont::envs
