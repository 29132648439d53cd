// dodont-train: the trainer's command line. Subcommands live in their own files and register
// themselves here; errors are one line on stderr and a non-zero exit.
#include <csignal>
#include <cstdio>
#include <exception>

#include "apps/commands.h"

namespace dodont::apps {
volatile int g_stop = 0;
}

namespace {
void on_signal(int) {
  dodont::apps::g_stop = 1;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "dodont-train: train DoDont's networks (skills, eval, expert, controller, instruction, "
      "distill, calibrate, layout, collect)"};
  app.require_subcommand(1);
  dodont::apps::register_skills_command(app);
  dodont::apps::register_eval_command(app);
  dodont::apps::register_expert_command(app);
  dodont::apps::register_controller_command(app);
  dodont::apps::register_instruction_command(app);
  dodont::apps::register_distill_command(app);
  dodont::apps::register_oracle_command(app);
  dodont::apps::register_calibrate_command(app);
  dodont::apps::register_layout_command(app);
  dodont::apps::register_collect_command(app);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "dodont-train: %s (see --help)\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dodont-train: %s\n", e.what());
    return 1;
  }
  return 0;
}
