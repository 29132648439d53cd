// dodont-bench-loop: loop jitter of the real runner loop (run_live: real clock, absolute
// deadlines, the command bridge, the runner) against ideal motors (the emulated MIT firmware,
// firmware_host/emulator/), next to a peer measured in the same run: a bare clock_nanosleep loop
// at the same period that does nothing (the timer floor of the machine). A program that prints
// figures, not a test.
//
//   dodont-bench-loop --model M --profile P [--seconds 10] [--can vcan0,vcan1] [--skill z|name]
//
// Without --can the motors sit on an in-process bus; with --can the bridge and the ideal motors
// each open their own SocketCAN socket on every interface (vcan: the kernel's real path). The
// motors answer in the loop's thread just before it sleeps, so they add no jitter of their own.
#include <sched.h>
#include <sys/mman.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "bridge/exit_status.h"
#include "can/inproc_bus.h"
#include "can/socketcan.h"
#include "emulator/ideal_motors.h"
#include "profile/profile.h"
#include "runner/live.h"
#include "runner/loop_stats.h"
#include "runner/realtime_host.h"
#include "runner/runner.h"

namespace {

using namespace dodont;

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_stop(int) {
  g_stop = 1;
}

int fail(const std::string& msg) {
  std::fprintf(stderr, "dodont-bench-loop: %s\n", msg.c_str());
  return bridge::kExitUsage;
}

// The real host, plus: the ideal motors answer this tick's commands before the loop sleeps.
class BenchHost final : public runner::RealTimeHost {
 public:
  BenchHost(std::vector<emulator::IdealMotors>* motors,
            std::vector<std::unique_ptr<can::InprocBus>>* inproc)
      : RealTimeHost(&g_stop, nullptr), motors_(motors), inproc_(inproc) {}
  int64_t sleep_until(int64_t deadline_ns) override {
    const int64_t now = now_ns();
    for (auto& b : *inproc_) b->set_time_ns(now);  // receive stamps of the replies
    for (auto& m : *motors_) m.service(now);
    return RealTimeHost::sleep_until(deadline_ns);
  }

 private:
  std::vector<emulator::IdealMotors>* motors_;
  std::vector<std::unique_ptr<can::InprocBus>>* inproc_;
};

// The peer: the same absolute-deadline loop with no work, for as long.
void run_peer(int64_t period_ns, int64_t duration_ns, runner::LoopStats* stats) {
  int64_t deadline = runner::clock_now_ns(CLOCK_MONOTONIC);
  const int64_t end = deadline + duration_ns;
  while (deadline < end && g_stop == 0) {
    deadline += period_ns;
    const int64_t wake = runner::sleep_until_ns(deadline);
    stats->jitter.add(wake - deadline);
    if (wake - deadline >= period_ns) {
      ++stats->missed;
      const int64_t behind = (wake - deadline) / period_ns;
      stats->skipped += static_cast<uint64_t>(behind);
      deadline += behind * period_ns;
    }
    stats->compute.add(runner::clock_now_ns(CLOCK_MONOTONIC) - wake);
  }
}

// Quantiles come from 1 us bins up to 20 ms; the last bin holds everything longer.
void print_line(const char* what, const runner::DurationHistogram& h) {
  auto q = [&](int per_mille) {
    const int64_t us = h.quantile_us(per_mille);
    return us >= runner::DurationHistogram::kBins ? std::string(">=20000") : std::to_string(us);
  };
  std::printf(" | %s us p50 %s p99 %s max %.1f", what, q(500).c_str(), q(990).c_str(),
              static_cast<double>(h.max_ns()) / 1e3);
}

void print_stats(const char* what, const runner::LoopStats& s, double seconds) {
  std::printf("%-28s ticks %llu", what, static_cast<unsigned long long>(s.jitter.count()));
  print_line("jitter", s.jitter);
  std::printf(" | missed %llu (%.2f/s) skipped %llu", static_cast<unsigned long long>(s.missed),
              static_cast<double>(s.missed) / seconds, static_cast<unsigned long long>(s.skipped));
  if (s.step.count() > 0) {
    print_line("tick compute", s.compute);
    std::printf(" | runner step us mean %.2f", static_cast<double>(s.step.mean_ns()) / 1e3);
    print_line("step", s.step);
  }
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "dodont-bench-loop: jitter of the real runner loop against ideal motors, and of a "
      "bare clock_nanosleep loop (the peer) in the same run"};
  std::string model_path, profile_path, can_list, skill = "0,0";
  double seconds = 10;
  int fifo = 0;
  bool lock = false;
  app.add_option("--model", model_path,
                 "deployable model (e.g. tests/firmware_host/testdata/"
                 "runner_golden.ddnt)")
      ->required();
  app.add_option("--profile", profile_path, "robot profile JSON; its period is the loop's")
      ->required();
  app.add_option("--seconds", seconds, "duration of each of the two loops")
      ->check(CLI::Range(0.1, 3600.0));
  app.add_option("--can", can_list,
                 "SocketCAN interfaces, one per profile bus (default: in-process)");
  app.add_option("--skill", skill, "fixed skill z1,z2,... or a named skill");
  app.add_option("--fifo", fifo, "SCHED_FIFO priority for both loops, 0 = normal")
      ->check(CLI::Range(0, 99));
  app.add_flag("--mlock", lock, "mlockall before the loops");
  app.footer(bridge::kExitHelp);
  apps::parse_command_line(app, argc, argv, "dodont-bench-loop");

  std::string error;
  profile::RobotProfile prof;
  if (!profile::load_profile(profile_path, &prof, &error)) return fail(error);
  FileStorage storage;
  Model model{};
  if (!runner::load_model_file(model_path, &storage, &model, &error)) return fail(error);
  runner::RunnerOptions opt;
  {
    std::vector<double> z;
    bool numeric = true;
    size_t start = 0;
    while (numeric && start <= skill.size()) {
      const size_t c = skill.find(',', start);
      const std::string part = skill.substr(start, c == std::string::npos ? c : c - start);
      char* end = nullptr;
      const double v = std::strtod(part.c_str(), &end);
      numeric = !part.empty() && *end == '\0';
      z.push_back(v);
      if (c == std::string::npos) break;
      start = c + 1;
    }
    if (numeric) {
      opt.skill = z;
    } else {
      opt.skill_name = skill;
    }
  }
  auto run = std::make_unique<runner::Runner>();
  if (!run->configure(model, prof, opt, &error)) return fail(model_path + ": " + error);

  // Buses: the bridge's ports and the motors' ports.
  std::vector<std::unique_ptr<can::InprocBus>> inproc;
  std::vector<std::unique_ptr<can::SocketCan>> host_sockets, motor_sockets;
  std::vector<can::CanTransport*> host_ports, motor_ports;
  std::string bus_name = "in-process";
  if (can_list.empty()) {
    for (int b = 0; b < prof.bus_count; ++b) {
      inproc.push_back(std::make_unique<can::InprocBus>("inproc" + std::to_string(b)));
      host_ports.push_back(inproc.back()->add_port("host"));
      motor_ports.push_back(inproc.back()->add_port("motors"));
    }
  } else {
    std::vector<std::string> ifaces;
    for (size_t start = 0;;) {
      const size_t c = can_list.find(',', start);
      ifaces.push_back(can_list.substr(start, c == std::string::npos ? c : c - start));
      if (c == std::string::npos) break;
      start = c + 1;
    }
    if (static_cast<int>(ifaces.size()) != prof.bus_count) {
      return fail("--can lists " + std::to_string(ifaces.size()) + " interfaces, profile '" +
                  prof.name + "' has " + std::to_string(prof.bus_count) + " buses");
    }
    can::SocketCanOptions host_o;  // as dodont-run: replies and error frames only
    host_o.filters = {can::exact_sff_filter(prof.host_id)};
    if (!can::open_buses(ifaces, host_o, &host_sockets, &host_ports, &error)) return fail(error);
    can::SocketCanOptions motor_o;  // the motors see every command (the bridge's frames)
    motor_o.error_mask = 0;
    if (!can::open_buses(ifaces, motor_o, &motor_sockets, &motor_ports, &error)) return fail(error);
    bus_name = can_list;
  }
  auto motors = emulator::ideal_robot(prof, motor_ports, 0.004f);

  apps::on_signals({SIGINT, SIGTERM}, on_stop);
  if (std::string rt_error; !runner::enter_realtime(lock, fifo, &rt_error)) return fail(rt_error);

  const int64_t period = prof.timing.period_ns;
  const auto duration = static_cast<int64_t>(seconds * 1e9);
  std::printf(
      "dodont-bench-loop: profile %s, period %lld us, runner period %lld us, %.1f s per "
      "loop, motors %d on %s, %s\n",
      prof.name.c_str(), static_cast<long long>(period / 1000),
      static_cast<long long>(run->period_ns() / 1000), seconds, prof.motor_count, bus_name.c_str(),
      fifo > 0 ? "SCHED_FIFO" : "normal scheduling");
  std::fflush(stdout);

  auto peer = std::make_unique<runner::LoopStats>();
  run_peer(period, duration, peer.get());
  print_stats("peer clock_nanosleep loop:", *peer, seconds);
  std::fflush(stdout);

  auto stats = std::make_unique<runner::LoopStats>();
  BenchHost host(&motors, &inproc);
  runner::LiveOptions lo;
  lo.duration_ns = duration;
  runner::LiveResult res;
  const int rc = runner::run_live(*run, prof, host_ports, host, lo, stats.get(), &res, &error);
  if (rc < 0) return fail(error);
  print_stats("runner loop (run_live):", *stats, seconds);
  std::printf(
      "runner loop ended %s: %llu ticks, %llu runner steps, bridge clamps %llu, "
      "fallback steps %llu\n",
      bridge::state_name(res.final_state), static_cast<unsigned long long>(res.ticks),
      static_cast<unsigned long long>(res.steps),
      static_cast<unsigned long long>(res.bridge.clamps),
      static_cast<unsigned long long>(run->counters().fallback_steps));
  return runner::live_exit_status(rc, res);
}
