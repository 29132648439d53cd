// Subcommands of dodont-train: each registers itself on the app from its own file.
#pragma once

#include <CLI/CLI.hpp>

namespace dodont::apps {

// `skills`: METRA / DoDont skill discovery (skills_command.cc).
void register_skills_command(CLI::App& app);
// `eval`: coverage, safe coverage and task returns of a skills checkpoint (eval_command.cc).
void register_eval_command(CLI::App& app);
// `expert`: plain SAC on a task reward (expert_command.cc).
void register_expert_command(CLI::App& app);
// `controller`: the hierarchical goal controller over a skills checkpoint (controller_command.cc).
void register_controller_command(CLI::App& app);
// `instruction`: the instruction network on Do / Don't videos; `distill`: the state scorer
// (instruction_command.cc).
void register_instruction_command(CLI::App& app);
void register_distill_command(CLI::App& app);
// `oracle`: the hand-written safe-side scorer in place of p_hat (instruction_command.cc).
void register_oracle_command(CLI::App& app);
// `calibrate`: calibration rows from rollouts of a skills checkpoint (calibrate_command.cc).
void register_calibrate_command(CLI::App& app);
// `layout`: a robot's runner.* keys alone, for a policy trained elsewhere (layout_command.cc).
void register_layout_command(CLI::App& app);

// `collect`: an offline dataset of random-action transitions (collect_command.cc).
void register_collect_command(CLI::App& app);

// Set by SIGINT / SIGTERM; long jobs checkpoint and return when it becomes non-zero.
extern volatile int g_stop;

}  // namespace dodont::apps
