// `dodont-train calibrate`: calibration rows for the exporter from rollouts of a skills
// checkpoint's policy, optionally after the rows of an existing calibration file.
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>

#include "apps/commands.h"
#include "checkpoint/checkpoint_io.h"
#include "dodont/calibration_rollouts.h"
#include "nn/checkpoint.h"

namespace dodont::apps {

void register_calibrate_command(CLI::App& app) {
  struct Args {
    std::string checkpoint, out, from;
    int rollouts = 96;
    int64_t rows = 2000, seed = -1;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Calibration data from the trained skills: deterministic rollouts of the checkpoint's "
      "policy\n(the evaluation's 48 skills first, then further random unit skills), one row "
      "per kept step\nfor graphs policy, phi and safety, as dodont-export --calib reads them. "
      "With --from, the\nrollout rows follow that file's rows (e.g. the run's "
      "calibration.dodont).\nExamples:\n"
      "  dodont-train calibrate runs/cheetah/checkpoint.dodont -o rollouts.dodont\n"
      "  dodont-train calibrate runs/cheetah/checkpoint.dodont --from "
      "runs/cheetah/calibration.dodont \\\n      -o calib.dodont --rollouts 192 --rows 4000");
  cmd->add_option("checkpoint", args->checkpoint, "skills checkpoint (dodont-train skills)")
      ->required();
  cmd->add_option("-o,--output", args->out, "calibration file to write")->required();
  cmd->add_option("--from", args->from, "calibration file whose rows come first");
  cmd->add_option("--rollouts", args->rollouts, "trajectories to roll out (96)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--rows", args->rows, "rollout steps kept, spread evenly (2000)")
      ->check(CLI::Range(int64_t{1}, int64_t{1} << 22));
  cmd->add_option("--seed", args->seed,
                  "reset and skill seed (default: the checkpoint's training seed, so the first "
                  "48 skills are its evaluation's)");
  cmd->callback([args] {
    checkpoint::LoadedFile f;
    checkpoint::load_file(args->checkpoint, &f);
    std::string env;
    try {
      env = checkpoint::meta_string(f.model, "dodont.train.env");
    } catch (const std::runtime_error&) {
      throw std::runtime_error(args->checkpoint +
                               ": not a skills checkpoint (no dodont.train.env)");
    }
    const auto robot = envs::robot_from_name(env);
    if (!robot) throw std::runtime_error(args->checkpoint + ": unknown env '" + env + "'");
    uint32_t d = 0;
    if (!model_meta_u32(f.model, "dodont.train.skill_dim", &d)) {
      throw std::runtime_error(args->checkpoint + ": no dodont.train.skill_dim");
    }
    nn::Sequential policy;
    std::string error;
    if (!nn::read_sequential(f.model, "policy", &policy, &error))
      throw std::runtime_error(args->checkpoint + ": " + error);
    const uint64_t seed =
        args->seed >= 0 ? static_cast<uint64_t>(args->seed)
                        : static_cast<uint64_t>(checkpoint::meta_i64(f.model, "dodont.train.seed"));
    dodont::CalibrationRows rows;
    if (!args->from.empty()) rows = dodont::read_calibration_file(args->from);
    const int64_t before = rows.rows;
    const dodont::CalibrationRows rollout = dodont::rollout_calibration(
        *robot, policy, static_cast<int>(d), args->rollouts, seed, args->rows);
    if (before > 0 && (rows.obs_dim != rollout.obs_dim || rows.skill_dim != rollout.skill_dim)) {
      throw std::runtime_error(args->from + ": rows of " + std::to_string(rows.obs_dim) + "+" +
                               std::to_string(rows.skill_dim) + " elements, the checkpoint's " +
                               std::to_string(rollout.obs_dim) + "+" +
                               std::to_string(rollout.skill_dim));
    }
    rows.append(rollout);
    dodont::write_calibration_file(args->out, rows, "dodont-train calibrate");
    std::printf("wrote %s: %lld rows (%lld from %s, %lld from %d rollouts, seed %llu)\n",
                args->out.c_str(), static_cast<long long>(rows.rows),
                static_cast<long long>(before), args->from.empty() ? "-" : args->from.c_str(),
                static_cast<long long>(rollout.rows), args->rollouts,
                static_cast<unsigned long long>(seed));
  });
}

}  // namespace dodont::apps
