// dodont-instruction: the `instruction` and `distill` subcommands of dodont-train as a program of
// their own, until trainer/apps builds dodont-train.
#include <CLI/CLI.hpp>

void register_instruction_command(CLI::App& app);
void register_distill_command(CLI::App& app);

int main(int argc, char** argv) {
  CLI::App app("dodont-instruction: DoDont's instruction network and state scorer");
  app.require_subcommand(1);
  register_instruction_command(app);
  register_distill_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return 0;
}
