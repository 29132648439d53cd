// State trajectories beside rendered videos (CSV), so Do / Don't data made in simulation can train
// the state scorer directly or be re-rendered.
//
// Format: a header line "step,obs0..obs{O-1},qpos0..qpos{Q-1},qvel0..qvel{V-1},act0..act{A-1}",
// then one row per state (episode_steps + 1 rows): row t is state s_t and the action taken in it;
// the last state's actions are "nan". Numbers are printed with 9 significant digits (floats round
// trip; qpos/qvel lose below 1e-9 relative, far below what rendering shows).
#pragma once

#include <string>
#include <vector>

namespace dodont::instruction {

struct Trajectory {
  int obs_dim = 0, nq = 0, nv = 0, action_dim = 0;
  std::vector<std::vector<float>> obs, action;  // per row
  std::vector<std::vector<double>> qpos, qvel;  // per row
  size_t rows() const { return obs.size(); }
};

// Writes atomically (temporary file, then rename). Throws std::runtime_error naming the file.
void write_trajectory_csv(const std::string& path, const Trajectory& t);
// Throws std::runtime_error "file:line: ..." on a bad header or row, or fewer than 2 rows.
Trajectory read_trajectory_csv(const std::string& path);

// Expands directories to the *.csv files inside (sorted); files are kept as given.
std::vector<std::string> expand_csv_paths(const std::vector<std::string>& inputs);

}  // namespace dodont::instruction
