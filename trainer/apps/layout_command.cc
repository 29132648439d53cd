// `dodont-train layout`: the runner.* keys of a robot's observation and actions, alone in a
// checkpoint without graphs, for a policy trained elsewhere (e.g. imported from ONNX) that
// observes and acts in the trainer's layout of that robot:
//   dodont-export quantize policy.onnx cheetah_layout.dodont --graph policy --calib obs.npy ...
#include <CLI/CLI.hpp>

#include <cstdio>
#include <memory>

#include "apps/commands.h"
#include "checkpoint/checkpoint_io.h"
#include "dodont/model_writer.h"
#include "envs/host_layout.h"
#include "envs/robot_model.h"

namespace dodont::apps {

namespace {

struct LayoutArgs {
  std::string env, out;
  int skill_dim = 2;
};

[[noreturn]] void fail(const std::string& what) {
  std::fprintf(stderr, "dodont-train: %s\n", what.c_str());
  std::exit(1);
}

void run_layout(const LayoutArgs& a) {
  const auto robot = envs::robot_from_name(a.env);
  if (!robot) fail("--env: unknown robot '" + a.env + "' (cheetah, quadruped, point_mass)");
  envs::HostLayout layout;
  try {
    layout = envs::host_layout(*envs::load_robot(*robot));
  } catch (const std::exception& e) {
    fail(e.what());
  }
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  w.set_string("dodont.producer", "dodont-train layout");
  w.set_string("dodont.train.env", envs::robot_spec(*robot).name);
  checkpoint::add_runner_metadata(w, layout, a.skill_dim);
  std::vector<uint8_t> bytes;
  std::string error;
  if (!w.finish(&bytes, &error) || !write_file_atomic(a.out, bytes, &error))
    fail(a.out + ": " + error);
  std::printf("%s: the %s layout, %zu observation elements (", a.out.c_str(),
              envs::robot_spec(*robot).name, layout.observation.size());
  for (size_t i = 0; i < layout.observation.size(); ++i) {
    std::printf("%s%s", i ? ", " : "", layout.observation[i].c_str());
  }
  std::printf("), %zu actions (%s), skill dimension %d\n", layout.action.size(),
              layout.action_mode.c_str(), a.skill_dim);
}

}  // namespace

void register_layout_command(CLI::App& app) {
  auto args = std::make_shared<LayoutArgs>();
  CLI::App* cmd = app.add_subcommand(
      "layout",
      "Write a robot's runner.* keys (observation, actions, period, skill dimension) alone, for a "
      "policy trained elsewhere in the trainer's layout of that robot. Example:\n"
      "  dodont-train layout --env cheetah --skill-dim 2 -o cheetah_layout.dodont\n"
      "  dodont-export quantize policy.onnx cheetah_layout.dodont --graph policy \\\n"
      "      --calib obs.npy --calib z.npy -o robot.ddnt");
  cmd->add_option("--env", args->env, "cheetah | quadruped | point_mass")->required();
  cmd->add_option("--skill-dim", args->skill_dim, "the policy's skill input (0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0, 64));
  cmd->add_option("-o,--out", args->out, "file to write (atomic)")->required();
  cmd->callback([args] { run_layout(*args); });
}

}  // namespace dodont::apps
