// The robots the trainer simulates and their fixed facts: MJCF file, rates, sizes, task rewards.
#pragma once

#include <optional>
#include <span>
#include <string_view>

namespace dodont::envs {

enum class Robot { kCheetah, kPointMass, kQuadruped };

// Evaluation rewards ("zero-shot task rewards"). METRA trains on its intrinsic reward only; these
// measure what the skills do.
enum class Task {
  kCheetahRun,          // DMC cheetah run: clip(v_x / 10, 0, 1)
  kCheetahRunBackward,  // HILP/URLB custom cheetah: clip(-v_x / 10, 0, 1)
  kCheetahFlip,         // HILP/URLB custom cheetah: clip(L_y / 5, 0, 1), L = torso angular momentum
  kQuadrupedWalk,       // DMC quadruped walk: upright * move(0.5 m/s)
  kQuadrupedRun,        // DMC quadruped run: upright * move(5 m/s)
  kQuadrupedUpright,    // DMC's upright term alone: (1 + torso_z . world_z) / 2
  kPointMassReach,      // ours: 1 within 0.3 m of kPointMassGoal, falling linearly to 0 over 3 m
  kPointMassMoveRight,  // ours: clip(v_x / 1 m/s, 0, 1)
  // Ours, the quadruped's run mirrored as HILP/URLB mirror the cheetah's: upright * move(-v, 5 m/s)
  // with v the torso-frame forward velocity. The quadruped starts facing +x, so this runs toward
  // -x: the Don't expert of the hazard experiment (left hazardous).
  kQuadrupedRunBackward,
};

// Which env a run sees. kMetra (every online run): METRA's DMC settings, the global position in
// the observation (cheetah qpos[0], the quadruped's torso xyz), action repeat 2, 200-step
// episodes, the quadruped reset near upright. kStockDmc (HILP's offline protocol on ExORL data):
// stock dm_control, the observation without the global position (cheetah 17, quadruped 78), action
// repeat 1, 1000-step episodes, the quadruped reset in a uniformly random orientation. Same
// physics and actions; the point mass is ours and has only kMetra.
enum class Protocol { kMetra, kStockDmc };
const char* protocol_name(Protocol p);  // "metra", "dmc"
std::optional<Protocol> protocol_from_name(std::string_view name);
// Leading observation entries kStockDmc drops (the global position); throws EnvError for the
// point mass.
int global_position_entries(Robot robot);
// Stock dm_control's episode length of the cheetah and quadruped (10 s, 20 s).
inline constexpr int kStockDmcEpisodeSteps = 1000;

// The point-mass reach goal (x, y) in metres.
inline constexpr double kPointMassGoal[2] = {2.0, 2.0};

// Everything about a robot that does not come from its MJCF file. The loader checks the file's
// timestep, nq, nv and nu against these, so a swapped or edited file is refused, not misread.
struct RobotSpec {
  Robot robot;
  const char* name;         // "cheetah", also the CLI name
  const char* mjcf_file;    // file name inside the models directory
  double physics_timestep;  // seconds per mj_step
  int control_substeps;     // physics steps per control step (DMC n_sub_steps)
  int action_repeat;        // control steps per env step (METRA: 2)
  int episode_steps;        // env steps per episode (METRA max_path_length: 200)
  int nq, nv, nu;           // MuJoCo sizes the env code relies on
  int obs_dim;              // state observation size, global position included
  int action_dim;           // == nu; actions in [-1, 1]
  std::span<const Task> tasks;

  // Seconds of simulated time per env step.
  double env_step_seconds() const { return physics_timestep * control_substeps * action_repeat; }
};

// The spec of a robot (static storage, never null).
const RobotSpec& robot_spec(Robot robot);

// All robots, in enum order.
std::span<const Robot> all_robots();

// "cheetah" -> kCheetah; nullopt for an unknown name.
std::optional<Robot> robot_from_name(std::string_view name);

// Stable short names for tasks ("run", "run_backward", "flip", "walk", "upright", "reach",
// "move_right"), unique within a robot.
const char* task_name(Task task);

// The task of this robot with this name; nullopt when the robot has no such task.
std::optional<Task> task_from_name(Robot robot, std::string_view name);

}  // namespace dodont::envs
