#include "apps/cli.h"

#include <csignal>
#include <cstdio>
#include <cstdlib>

#include "bridge/exit_status.h"

namespace dodont::apps {

void parse_command_line(CLI::App& app, int argc, char** argv, const char* program) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    std::exit(app.exit(e));
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: %s (see --help)\n", program, e.what());
    std::exit(bridge::kExitUsage);
  }
}

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t c = s.find(',', start);
    out.push_back(s.substr(start, c == std::string::npos ? std::string::npos : c - start));
    if (c == std::string::npos) return out;
    start = c + 1;
  }
}

bool parse_can_list(const std::string& list, std::vector<std::string>* ifaces, std::string* error) {
  *ifaces = split_commas(list);
  for (const std::string& n : *ifaces) {
    if (n.empty()) {
      *error = "--can: empty interface name in '" + list + "'";
      return false;
    }
  }
  return true;
}

void on_signals(std::initializer_list<int> signals, void (*handler)(int)) {
  struct sigaction sa {};
  sa.sa_handler = handler;
  sigemptyset(&sa.sa_mask);
  for (int s : signals) sigaction(s, &sa, nullptr);
}

}  // namespace dodont::apps
