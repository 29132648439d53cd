// dodont-bridge and dodont-run command lines: bad input gives one line on stderr and exit 1; a
// missing CAN device is reported with its name; both document one exit-code convention.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "bridge/exit_status.h"

namespace {

struct Run {
  int code;
  std::string err;
};

Run run(const std::string& args, const std::string& program = "dodont-bridge") {
  const char* bin = std::getenv("DODONT_BINARY_DIR");
  const char* src = std::getenv("DODONT_SOURCE_DIR");
  const std::string cmd = "cd " + std::string(src ? src : ".") + " && " +
                          std::string(bin ? bin : ".") + "/bin/" + program + " " + args +
                          " 2>&1 >/dev/null </dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 512> buf;
  while (fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

void expect_one_line(const Run& r, int code, const std::string& text,
                     const std::string& program = "dodont-bridge") {
  EXPECT_EQ(r.code, code) << r.err;
  EXPECT_NE(r.err.find(text), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "more than one line: " << r.err;
  EXPECT_EQ(r.err.rfind(program + ": ", 0), 0u) << r.err;
}

std::string help(const std::string& program) {
  const char* bin = std::getenv("DODONT_BINARY_DIR");
  const std::string cmd = std::string(bin ? bin : ".") + "/bin/" + program + " --help";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 512> buf;
  while (fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
  EXPECT_EQ(pclose(p), 0) << program;
  return out;
}

const std::string kCheetah = "--profile models/profiles/cheetah.json";

TEST(DodontBridgeCli, UsageErrors) {
  expect_one_line(run("status"), 1, "--can is required");
  expect_one_line(run("--can vcan0,vcan1 " + kCheetah + " fly"), 1, "unknown command 'fly'");
  expect_one_line(run("--can vcan0 " + kCheetah + " status"), 1,
                  "--can lists 1 interface(s) but profile 'cheetah' has 2 bus(es)");
  expect_one_line(run("--can vcan0,,vcan1 " + kCheetah + " status"), 1, "empty interface name");
  expect_one_line(run("--can vcan0,vcan1 " + kCheetah + " zero"), 1, "zero: needs a joint");
  expect_one_line(run("--can vcan0,vcan1 " + kCheetah + " zero elbow"), 1,
                  "zero: unknown joint 'elbow'");
  expect_one_line(run("--can vcan0,vcan1 --profile /nonexistent.json status"), 1,
                  "/nonexistent.json: cannot open profile");
  expect_one_line(run("--can vcan0,vcan1 " + kCheetah + " stream /nonexistent.txt"), 1,
                  "/nonexistent.txt: No such file");
  expect_one_line(run("--can vcan0,vcan1 " + kCheetah + " --count 0 status"), 1, "--count");
}

TEST(DodontBridgeCli, MissingDeviceNamesTheInterface) {
  // No CAN in this kernel, or no such device in the VM: either way one line naming it.
  expect_one_line(run("--can dodontnope0,dodontnope1 " + kCheetah + " status"), 1,
                  "socketcan dodontnope0: ");
}

TEST(DodontBridgeCli, HelpDocumentsTheLineFormat) {
  const std::string out = help("dodont-bridge");
  EXPECT_NE(out.find("JOINT=q[,qd[,kp[,kd[,tau]]]]"), std::string::npos);
  EXPECT_NE(out.find("Examples:"), std::string::npos);
  EXPECT_NE(out.find("candump -l"), std::string::npos);
}

// One convention for both programs (bridge/exit_status.h): an operator script can tell an e-stop
// (3) from a fault (2), bad input (1) and a finished run (0). The e-stop codes themselves are
// checked in-process (runner_test RunnerLive) and over vcan (vm_host_bridge_simbus).
TEST(DodontRunCli, ExitCodesAreTheBridgeConvention) {
  const std::string want = dodont::bridge::kExitHelp;
  EXPECT_NE(help("dodont-bridge").find(want), std::string::npos);
  EXPECT_NE(help("dodont-run").find(want), std::string::npos);
  EXPECT_NE(want.find("3 e-stop"), std::string::npos);

  const std::string model = "--model tests/firmware_host/testdata/runner_golden.ddnt ";
  expect_one_line(run(model + kCheetah, "dodont-run"), 1, "give --can IFACE", "dodont-run");
  expect_one_line(run(kCheetah + " --can a,b", "dodont-run"), 1, "--model is required",
                  "dodont-run");
  expect_one_line(run(model + kCheetah + " --can can0,can1 --skill 1,2 --controller", "dodont-run"),
                  1, "choose one of --skill, --goal and --controller", "dodont-run");
  expect_one_line(
      run(model + kCheetah + " --can dodontnope0,dodontnope1 --skill forward", "dodont-run"), 1,
      "socketcan dodontnope0: ", "dodont-run");
  expect_one_line(run(model + kCheetah + " --can can0 --skill forward", "dodont-run"), 1,
                  "--can lists 1 interfaces", "dodont-run");
}

}  // namespace
