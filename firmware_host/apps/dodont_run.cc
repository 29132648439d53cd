// dodont-run: the onboard skill runner. Live: the control loop over SocketCAN through the command
// bridge (enable, limits, watchdogs, e-stop). --replay: a recorded feedback log through the same
// runner with no bus, writing the command frames (candump -l) bit for bit.
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "bridge/bridge.h"
#include "can/candump_log.h"
#include "can/socketcan.h"
#include "profile/profile.h"
#include "runner/feedback.h"
#include "runner/loop_stats.h"
#include "runner/replay.h"
#include "runner/runner.h"

namespace {

using namespace dodont;

volatile std::sig_atomic_t g_stop = 0;
volatile std::sig_atomic_t g_stats = 0;
extern "C" void on_stop(int) {
  g_stop = 1;
}
extern "C" void on_usr1(int) {
  g_stats = 1;
}

int fail(const std::string& msg) {
  std::fprintf(stderr, "dodont-run: %s\n", msg.c_str());
  return 1;
}

int64_t mono_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
}
int64_t wall_now() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= s.size()) {
    const size_t c = s.find(',', start);
    out.push_back(s.substr(start, c == std::string::npos ? std::string::npos : c - start));
    if (c == std::string::npos) break;
    start = c + 1;
  }
  return out;
}

bool parse_reals(const std::string& s, std::vector<double>* out) {
  out->clear();
  for (const auto& part : split(s)) {
    char* end = nullptr;
    const double v = std::strtod(part.c_str(), &end);
    if (part.empty() || *end != '\0' || !std::isfinite(v)) return false;
    out->push_back(v);
  }
  return true;
}

// Logs every bridge frame (candump -l) and feeds received ones to the runner's decoder.
class RunSink final : public bridge::FrameSink {
 public:
  RunSink(runner::FeedbackDecoder* d, can::CandumpWriter* log, const std::vector<std::string>* n)
      : decoder_(d), log_(log), names_(n) {}
  void on_frame(int bus, const can::CanFrame& f, bool transmitted) override {
    if (!transmitted) decoder_->handle(bus, f);
    if (log_->is_open()) {
      log_->write(f, f.wall_ns != 0 ? f.wall_ns : wall_now(),
                  (*names_)[static_cast<size_t>(bus)].c_str());
    }
  }

 private:
  runner::FeedbackDecoder* decoder_;
  can::CandumpWriter* log_;
  const std::vector<std::string>* names_;
};

// The bridge takes joint-space floats: the centre of each raw field's quantisation cell, so the
// bridge's own quantiser gives the runner's raw field back (its limiter and ramp still apply).
bridge::JointCommand to_joint_command(const profile::MotorProfile& m, const mit::CommandRaw& c) {
  const mit::Ranges& r = m.ranges;
  auto mid = [](uint32_t u, float lo, float hi, int bits) {
    return lo + (static_cast<float>(u) + 0.5f) * (hi - lo) / static_cast<float>((1u << bits) - 1);
  };
  const float p = mid(c.p, -r.p_max, r.p_max, mit::kPositionBits);
  const float v = mid(c.v, -r.v_max, r.v_max, mit::kVelocityBits);
  const float t = mid(c.t, -r.t_max, r.t_max, mit::kTorqueBits);
  const float kp = c.kp == 0 ? 0.0f : mid(c.kp, 0, r.kp_max, mit::kGainBits);
  const float kd = c.kd == 0 ? 0.0f : mid(c.kd, 0, r.kd_max, mit::kGainBits);
  const bridge::JointState js = bridge::to_joint(m, p, v, t);
  return {js.q, js.qd, kp, kd, js.tau};
}

void print_feedback(const runner::FeedbackCounters& c) {
  std::fprintf(
      stderr,
      "dodont-run: feedback replies %llu malformed %llu unknown-ids %llu own-commands %llu "
      "saturated %llu motor-errors %llu error-frames %llu\n",
      static_cast<unsigned long long>(c.replies), static_cast<unsigned long long>(c.malformed),
      static_cast<unsigned long long>(c.unknown_ids),
      static_cast<unsigned long long>(c.own_commands), static_cast<unsigned long long>(c.saturated),
      static_cast<unsigned long long>(c.motor_errors),
      static_cast<unsigned long long>(c.error_frames));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dodont-run: run learned skills on the robot (or replay a feedback log)"};
  std::string model_path, profile_path, can_list, replay_path, out_path = "-", log_path, skill,
                                                               goal;
  std::string kernels = "auto";
  bool controller = false, lock = false, quiet = false;
  int fifo = 0;
  double duration = 0;
  app.add_option("--model", model_path, "deployable model file (dodont-export quantize)")
      ->required();
  app.add_option("--profile", profile_path, "robot profile JSON (models/profiles/)")->required();
  app.add_option("--can", can_list, "interfaces, one per profile bus: can0[,can1...]");
  app.add_option("--replay", replay_path, "replay this candump -l feedback log instead of a bus");
  app.add_option("-o,--out", out_path,
                 "replay: write command frames here (candump -l; - = stdout)");
  app.add_option("--log", log_path, "live: log every frame sent and received (candump -l)");
  app.add_option("--skill", skill, "fixed skill: z1,z2,... or a skill name from the model");
  app.add_option("--goal", goal, "goal-directed: x,y (z = normalise(phi(g) - phi(s)) every step)");
  app.add_flag("--controller", controller, "let the model's controller graph choose z");
  app.add_option("--kernels", kernels, "auto or reference")
      ->check(CLI::IsMember({"auto", "reference"}));
  app.add_option("--fifo", fifo, "live: SCHED_FIFO priority (1..99), 0 = normal scheduling")
      ->check(CLI::Range(0, 99));
  app.add_flag("--mlock", lock, "live: mlockall(MCL_CURRENT | MCL_FUTURE) before the loop");
  app.add_option("--duration", duration,
                 "live: stop (deactivate) after this many seconds, 0 = until SIGINT");
  app.add_flag("-q,--quiet", quiet, "do not print the statistics line on exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const int modes = (skill.empty() ? 0 : 1) + (goal.empty() ? 0 : 1) + (controller ? 1 : 0);
  if (modes > 1) return fail("choose one of --skill, --goal and --controller");
  if (replay_path.empty() && can_list.empty())
    return fail("give --can IFACE[,IFACE...] or --replay LOG");

  std::string error;
  profile::RobotProfile prof;
  if (!profile::load_profile(profile_path, &prof, &error)) return fail(error);
  std::vector<uint64_t> storage;
  Model model{};
  if (!runner::load_model_file(model_path, &storage, &model, &error)) return fail(error);
  runner::RunnerOptions opt;
  opt.kernels = kernels == "reference" ? KernelChoice::kReference : KernelChoice::kAuto;
  if (!skill.empty()) {
    if (!parse_reals(skill, &opt.skill)) {
      opt.skill.clear();
      opt.skill_name = skill;
    }
  } else if (!goal.empty()) {
    opt.mode = runner::SkillMode::kGoal;
    if (!parse_reals(goal, &opt.goal)) return fail("--goal " + goal + ": expected numbers x,y");
  } else if (controller) {
    opt.mode = runner::SkillMode::kController;
  }
  auto run = std::make_unique<runner::Runner>();
  if (!run->configure(model, prof, opt, &error)) return fail(model_path + ": " + error);
  std::fprintf(stderr, "dodont-run: %s\n", run->describe().c_str());
  auto stats = std::make_unique<runner::LoopStats>();
  std::vector<std::string> ifaces = can_list.empty() ? std::vector<std::string>{} : split(can_list);

  // ---- replay ----
  if (!replay_path.empty()) {
    runner::ReplayLog log;
    if (!runner::read_replay_log(replay_path, &log, stderr, &error)) return fail(error);
    can::CandumpWriter out;
    if (!out.open(out_path == "-" ? "/dev/stdout" : out_path, &error)) return fail(error);
    runner::ReplayResult res;
    if (!runner::run_replay(*run, prof, log, ifaces, &out, stderr, stats.get(), &res, &error))
      return fail(error);
    if (!out.close(&error)) return fail(error);
    std::fprintf(stderr,
                 "dodont-run: replay ticks %llu steps %llu waiting %llu frames %llu bad-lines %llu "
                 "foreign-iface %llu fallback-steps %llu clamped %llu\n",
                 static_cast<unsigned long long>(res.ticks),
                 static_cast<unsigned long long>(res.steps),
                 static_cast<unsigned long long>(res.waiting),
                 static_cast<unsigned long long>(res.frames_out),
                 static_cast<unsigned long long>(log.bad_lines),
                 static_cast<unsigned long long>(res.foreign_iface),
                 static_cast<unsigned long long>(run->counters().fallback_steps),
                 static_cast<unsigned long long>(run->counters().clamped));
    print_feedback(res.feedback);
    if (!quiet) stats->print(stderr, "dodont-run: replay compute");
    return 0;
  }

  // ---- live ----
  if (static_cast<int>(ifaces.size()) != prof.bus_count) {
    return fail("--can lists " + std::to_string(ifaces.size()) + " interfaces, profile '" +
                prof.name + "' has " + std::to_string(prof.bus_count) + " buses");
  }
  std::vector<std::unique_ptr<can::SocketCan>> sockets;
  std::vector<can::CanTransport*> transports;
  for (const auto& name : ifaces) {
    can::SocketCanOptions so;
    so.interface = name;
    so.filters.push_back(can::exact_sff_filter(prof.host_id));
    auto s = can::SocketCan::open(so, &error);
    if (!s) return fail(error);
    transports.push_back(s.get());
    sockets.push_back(std::move(s));
  }
  bridge::Bridge br;
  if (!br.configure(prof, transports, &error)) return fail(error);
  runner::FeedbackDecoder decoder;
  decoder.configure(prof);
  can::CandumpWriter log;
  if (!log_path.empty() && !log.open(log_path, &error)) return fail(error);
  RunSink sink(&decoder, &log, &ifaces);
  br.set_frame_sink(&sink);

  struct sigaction sa {};
  sa.sa_handler = on_stop;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sa.sa_handler = on_usr1;
  sigaction(SIGUSR1, &sa, nullptr);
  if (lock && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    return fail(std::string("mlockall: ") + std::strerror(errno));
  if (fifo > 0) {
    sched_param sp{};
    sp.sched_priority = fifo;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
      return fail(std::string("SCHED_FIFO: ") + std::strerror(errno));
  }

  std::array<mit::CommandRaw, profile::kMaxMotors> cmd{};
  std::array<bridge::JointCommand, profile::kMaxMotors> sp{};
  const int64_t period = run->period_ns();
  int64_t deadline = mono_now();
  const int64_t stop_at =
      duration > 0 ? deadline + static_cast<int64_t>(duration * 1e9) : INT64_MAX;
  bool stopping = false, deactivating = false;
  br.activate(deadline);
  char line[256];
  int rc = 0;
  for (;;) {
    deadline += period;
    const timespec ts{static_cast<time_t>(deadline / 1000000000),
                      static_cast<long>(deadline % 1000000000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const int64_t wake = mono_now();
    stats->jitter.add(wake - deadline);
    if (wake - deadline >= period) {
      ++stats->missed;
      const int64_t behind = (wake - deadline) / period;
      stats->skipped += static_cast<uint64_t>(behind);
      deadline += behind * period;  // never run stale periods back to back
    }
    if (g_stop != 0 && !stopping) {
      stopping = true;
      br.estop(wake);
    }
    if (wake >= stop_at && !deactivating && !stopping) {
      deactivating = true;
      br.deactivate(wake);
    }
    br.read(wake);
    if (br.state() == bridge::State::kActive && decoder.complete()) {
      run->step(decoder.latest(), cmd.data());
      for (int i = 0; i < prof.motor_count; ++i)
        sp[static_cast<size_t>(i)] =
            to_joint_command(prof.motors[static_cast<size_t>(i)], cmd[static_cast<size_t>(i)]);
      br.set_setpoints(
          std::span<const bridge::JointCommand>(sp.data(), static_cast<size_t>(prof.motor_count)),
          wake);
      runner::DecisionRecord d;
      while (run->pop_decision(&d)) runner::print_decision(stderr, *run, d, wall_now());
    }
    br.write(wake);
    stats->compute.add(mono_now() - wake);
    bridge::Event e;
    while (br.pop_event(&e)) {
      br.format_event(e, line, sizeof line);
      std::fprintf(stderr, "dodont-run: bridge: %s\n", line);
    }
    if (g_stats != 0) {
      g_stats = 0;
      stats->print(stderr, "dodont-run: loop");
    }
    const bridge::State st = br.state();
    if (st == bridge::State::kEstop) break;
    if (st == bridge::State::kFault) {
      rc = 1;
      break;
    }
    if (st == bridge::State::kInactive && (deactivating || run->counters().steps == 0)) {
      if (!deactivating) rc = 1;  // the enable sequence failed (the event says why)
      break;
    }
  }
  if (!log.close(&error)) std::fprintf(stderr, "dodont-run: %s\n", error.c_str());
  print_feedback(decoder.counters());
  if (!quiet) stats->print(stderr, "dodont-run: loop");
  return rc;
}
