// The robot table: rates and sizes from docs/facts/metra-dmc.md (§1.6, §2.1, §2.3, §2.4).
#include "envs/robot.h"

#include <array>

#include "envs/robot_model.h"

namespace dodont::envs {
namespace {

constexpr std::array kCheetahTasks = {Task::kCheetahRun, Task::kCheetahRunBackward,
                                      Task::kCheetahFlip};
constexpr std::array kQuadrupedTasks = {Task::kQuadrupedWalk, Task::kQuadrupedRun,
                                        Task::kQuadrupedUpright, Task::kQuadrupedRunBackward};
constexpr std::array kPointMassTasks = {Task::kPointMassReach, Task::kPointMassMoveRight};

// Action repeat 2 and 200-step episodes are METRA's DMC settings (facts §0.8, §1.5).
constexpr int kActionRepeat = 2;
constexpr int kEpisodeSteps = 200;

constexpr std::array<RobotSpec, 3> kSpecs = {{
    // Cheetah: DMC physics 0.01 s, control 0.01 s; obs = qpos (9, rootx included) + qvel (9),
    // METRA's custom task (facts §1.6), 18-D.
    {Robot::kCheetah, "cheetah", "cheetah.xml", 0.01, 1, kActionRepeat, kEpisodeSteps, 9, 9, 6, 18,
     6, kCheetahTasks},
    // Point mass: ours; obs = (x, y, v_x, v_y).
    {Robot::kPointMass, "point_mass", "point_mass.xml", 0.01, 1, kActionRepeat, kEpisodeSteps, 2, 2,
     2, 4, 2, kPointMassTasks},
    // Quadruped: DMC physics 0.005 s, control 0.02 s (4 sub-steps); obs = torso xyz (3) + DMC's
    // 78 (facts §1.6, §2.4), 81-D.
    {Robot::kQuadruped, "quadruped", "quadruped.xml", 0.005, 4, kActionRepeat, kEpisodeSteps, 23,
     22, 12, 81, 12, kQuadrupedTasks},
}};

// robot_spec() indexes kSpecs by the enum value.
static_assert(kSpecs[0].robot == Robot::kCheetah && kSpecs[1].robot == Robot::kPointMass &&
              kSpecs[2].robot == Robot::kQuadruped);
static_assert(kSpecs[0].obs_dim == 18 && kSpecs[2].obs_dim == 81);  // METRA's state sizes

constexpr std::array kRobots = {Robot::kCheetah, Robot::kPointMass, Robot::kQuadruped};

}  // namespace

const RobotSpec& robot_spec(Robot robot) {
  return kSpecs[static_cast<size_t>(robot)];
}

std::span<const Robot> all_robots() {
  return kRobots;
}

std::optional<Robot> robot_from_name(std::string_view name) {
  for (const RobotSpec& s : kSpecs) {
    if (name == s.name) return s.robot;
  }
  return std::nullopt;
}

const char* task_name(Task task) {
  switch (task) {
    case Task::kCheetahRun:
      return "run";
    case Task::kCheetahRunBackward:
      return "run_backward";
    case Task::kCheetahFlip:
      return "flip";
    case Task::kQuadrupedWalk:
      return "walk";
    case Task::kQuadrupedRun:
      return "run";
    case Task::kQuadrupedUpright:
      return "upright";
    case Task::kQuadrupedRunBackward:
      return "run_backward";
    case Task::kPointMassReach:
      return "reach";
    case Task::kPointMassMoveRight:
      return "move_right";
  }
  return "?";
}

const char* protocol_name(Protocol p) {
  return p == Protocol::kMetra ? "metra" : "dmc";
}

std::optional<Protocol> protocol_from_name(std::string_view name) {
  if (name == "metra") return Protocol::kMetra;
  if (name == "dmc") return Protocol::kStockDmc;
  return std::nullopt;
}

int global_position_entries(Robot robot) {
  switch (robot) {
    case Robot::kCheetah:
      return 1;  // rootx, qpos[0]
    case Robot::kQuadruped:
      return 3;  // the torso's xyz
    case Robot::kPointMass:
      break;
  }
  throw EnvError("the point mass is ours: it has no stock dm_control protocol");
}

std::optional<Task> task_from_name(Robot robot, std::string_view name) {
  for (Task t : robot_spec(robot).tasks) {
    if (name == task_name(t)) return t;
  }
  return std::nullopt;
}

}  // namespace dodont::envs
