// What the robot host's programs (dodont-bridge, dodont-run, dodont-bench-loop) share on their
// command lines: CLI11's parse with the usage exit of bridge/exit_status.h, the --can list, and
// the stop signals. Used at start-up only; nothing here runs in a control loop.
#pragma once

#include <CLI/CLI.hpp>
#include <initializer_list>
#include <string>
#include <vector>

namespace dodont::apps {

// Parses the command line. --help prints and exits 0; a malformed command line prints
// "PROGRAM: WHAT (see --help)" and exits bridge::kExitUsage, before anything is opened.
void parse_command_line(CLI::App& app, int argc, char** argv, const char* program);

// "a,b,c" -> {"a", "b", "c"}, empty parts kept ("a,,b" has three).
std::vector<std::string> split_commas(const std::string& s);

// A --can list, one interface per bus in profile order: false (with *error) when a name is empty.
bool parse_can_list(const std::string& list, std::vector<std::string>* ifaces, std::string* error);

// Installs `handler` for each signal without SA_RESTART, so a blocking read or sleep returns
// EINTR and the loop sees the flag the handler set at once.
void on_signals(std::initializer_list<int> signals, void (*handler)(int));

}  // namespace dodont::apps
