// dodont-bridge: operator front end of the command bridge: status, zero, enable, disable and
// setpoint streaming over SocketCAN, with candump -l logging and a latched e-stop on
// SIGINT/SIGTERM.
#include <fcntl.h>
#include <poll.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <array>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "bridge/bridge.h"
#include "bridge/exit_status.h"
#include "bridge/setpoint_line.h"
#include "can/candump_log.h"
#include "can/socketcan.h"
#include "profile/profile.h"

namespace {

using namespace dodont;

// Exit codes: bridge/exit_status.h (shared with dodont-run, printed in --help).
using bridge::kExitFault;
using bridge::kExitOk;
using bridge::kExitStopped;
using bridge::kExitUsage;

volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_signal(int sig) {
  g_signal = sig;
}

[[noreturn]] void die(int code, const std::string& message) {
  std::fprintf(stderr, "dodont-bridge: %s\n", message.c_str());
  std::exit(code);
}

int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// candump -l log of every frame sent and received; RX frames carry their kernel timestamps.
class LogSink final : public bridge::FrameSink {
 public:
  LogSink(can::CandumpWriter* w, std::vector<std::string> names)
      : w_(w), names_(std::move(names)) {}
  void on_frame(int bus, const can::CanFrame& f, bool tx) override {
    w_->write(f, tx || f.wall_ns == 0 ? clock_ns(CLOCK_REALTIME) : f.wall_ns,
              names_[static_cast<size_t>(bus)].c_str());
  }

 private:
  can::CandumpWriter* w_;
  std::vector<std::string> names_;
};

// Non-blocking line reader over a file or stdin: at most one line per call, bounded buffer.
class LineReader {
 public:
  explicit LineReader(int fd) : fd_(fd) {
    const int fl = fcntl(fd_, F_GETFL);
    if (fl >= 0) fcntl(fd_, F_SETFL, fl | O_NONBLOCK);
  }
  // 1: *line set; 0: nothing yet; -1: end of input. Lines longer than the buffer are an error.
  int next(std::string_view* line, bool* too_long) {
    *too_long = false;
    for (;;) {
      if (consumed_ > 0) {
        std::memmove(buf_, buf_ + consumed_, used_ - consumed_);
        used_ -= consumed_;
        consumed_ = 0;
      }
      const void* nl = std::memchr(buf_, '\n', used_);
      if (nl != nullptr) {
        const size_t n = static_cast<size_t>(static_cast<const char*>(nl) - buf_);
        *line = std::string_view(buf_, n);
        consumed_ = n + 1;
        return 1;
      }
      if (eof_) {
        if (used_ == 0) return -1;
        *line = std::string_view(buf_, used_);  // last line without a newline
        consumed_ = used_;
        return 1;
      }
      if (used_ == sizeof buf_) {
        *too_long = true;
        used_ = 0;
        return 1;
      }
      const ssize_t r = ::read(fd_, buf_ + used_, sizeof buf_ - used_);
      if (r > 0) {
        used_ += static_cast<size_t>(r);
      } else if (r == 0) {
        eof_ = true;
      } else if (errno == EAGAIN || errno == EINTR) {
        return 0;
      } else {
        eof_ = true;
      }
    }
  }

 private:
  int fd_;
  char buf_[8192];
  size_t used_ = 0, consumed_ = 0;
  bool eof_ = false;
};

void print_status(const bridge::Bridge& b, const std::vector<std::string>& ifaces, int64_t now) {
  const profile::RobotProfile& p = b.profile();
  std::printf("state %s, cycles %llu, clamps %llu, stale trips %llu, setpoints rejected %llu\n",
              bridge::state_name(b.state()), static_cast<unsigned long long>(b.counters().cycles),
              static_cast<unsigned long long>(b.counters().clamps),
              static_cast<unsigned long long>(b.counters().stale_trips),
              static_cast<unsigned long long>(b.counters().setpoints_rejected));
  std::printf("%-20s %-8s %3s %8s %10s %10s %9s %7s %4s %4s\n", "joint", "bus", "id", "replies",
              "q_rad", "qd_rad_s", "tau_nm", "age_ms", "err", "sat");
  for (int i = 0; i < p.motor_count; ++i) {
    const auto& m = p.motors[i];
    const auto& s = b.motor(i);
    const double age =
        s.reply_mono_ns < 0 ? -1.0 : static_cast<double>(now - s.reply_mono_ns) * 1e-6;
    std::printf("%-20s %-8s %3d %8llu %10.4f %10.3f %9.3f %7.1f %4d %4llu\n", m.joint,
                ifaces[m.bus].c_str(), m.can_id, static_cast<unsigned long long>(s.replies),
                s.joint.q, s.joint.qd, s.joint.tau, age, s.raw.error_code,
                static_cast<unsigned long long>(s.saturated));
  }
  for (int k = 0; k < p.bus_count; ++k) {
    const auto& s = b.bus(k);
    const char* mode = s.mode == bridge::BusMode::kNormal    ? "normal"
                       : s.mode == bridge::BusMode::kDamping ? "damping"
                                                             : "stopped";
    std::printf(
        "bus %d %-8s %-8s bus-off %d error-passive %d dropped %llu send-errors %llu "
        "malformed %llu unknown-ids %llu\n",
        k, ifaces[k].c_str(), mode, s.bus_off ? 1 : 0, s.error_passive ? 1 : 0,
        static_cast<unsigned long long>(s.dropped), static_cast<unsigned long long>(s.send_errors),
        static_cast<unsigned long long>(s.malformed),
        static_cast<unsigned long long>(s.unknown_ids));
  }
  if (p.body.present) {
    const body_state::Receiver& rx = b.body();
    const body_state::ReceiverCounters& c = rx.counters();
    const double age = rx.has_sample() ? static_cast<double>(now - rx.latest_ns()) * 1e-6 : -1.0;
    std::printf(
        "body node bus %d %-8s id 0x%X %s %d fields: %s, samples %llu, last age_ms %.1f "
        "counter %d, lost %llu, crc %llu length %llu counter-nibble %llu index %llu padding %llu "
        "torn %llu repeated %llu out-of-order %llu no-estimate %llu stale-gaps %llu, trips %llu\n",
        p.body.bus, ifaces[p.body.bus].c_str(), static_cast<unsigned>(p.body.layout.base_id),
        p.body.layout.transport == body_state::Transport::kFd ? "fd" : "classic",
        p.body.field_count(), body_state::fault_name(rx.health(now)),
        static_cast<unsigned long long>(c.samples), age, rx.has_sample() ? rx.latest().counter : -1,
        static_cast<unsigned long long>(c.lost), static_cast<unsigned long long>(c.crc),
        static_cast<unsigned long long>(c.length), static_cast<unsigned long long>(c.counter),
        static_cast<unsigned long long>(c.index), static_cast<unsigned long long>(c.padding),
        static_cast<unsigned long long>(c.torn), static_cast<unsigned long long>(c.repeated),
        static_cast<unsigned long long>(c.out_of_order),
        static_cast<unsigned long long>(c.no_estimate), static_cast<unsigned long long>(c.gaps),
        static_cast<unsigned long long>(b.counters().body_trips));
  }
  std::fflush(stdout);
}

const char* kFooter = R"(Commands:
  status           poll every motor with zero-gain commands for --count periods (default 10),
                   print a table; exit 2 if a motor did not answer
  zero JOINT|all   set-zero (motors must not be enabled); waits 1.5 s, then prints status
  disable          exit motor mode on every motor (damping first if the bridge enabled them)
  enable           enable, hold the measured pose for --timeout s (default 5), then disable
  stream [FILE|-]  enable, then apply one input line per period from FILE or stdin (default);
                   at end of input disable and exit

Input lines (stream):
  JOINT=q[,qd[,kp[,kd[,tau]]]] ...   setpoints in rad, rad/s, Nm/rad, Nm*s/rad, Nm; omitted
                                     fields: qd 0, kp/kd the profile defaults, tau 0
  *=q[,...]                          the same setpoint for every joint
  enable | disable | estop | rearm | status | zero JOINT|all | wait MS
  # comment
  A setpoint older than the profile's setpoint_timeout puts the robot in damping; lines are
  read one per period, so a file plays back at the control rate.

Examples:
  dodont-bridge --can can0,can1 --profile models/profiles/cheetah.json status
  dodont-bridge --can can0,can1 --profile models/profiles/cheetah.json zero all
  printf 'bthigh=0.1 fthigh=-0.2,0,30,1\n*=0\n' | \
    dodont-bridge --can vcan0,vcan1 --profile models/profiles/cheetah.json --log run.log stream -
  dodont-bridge --can can0,can1,can2,can3 --profile models/profiles/quadruped.json enable --timeout 2

Safety: every setpoint is clamped to the profile limits; stale setpoints give damping; missing
replies damp the bus, then stop it; bus-off or persistent ENOBUFS stop the bus and need 'rearm';
SIGINT/SIGTERM latch an e-stop (damp, exit motor mode, exit code 3).
Log (--log FILE): candump -l format, '(sec.usec) iface ID#DATA', replay with canplayer -I FILE.)";

struct Options {
  std::string can_list, profile_path, log_path, command, arg;
  int count = 10;
  double timeout_s = -1;
  bool quiet = false;
};

// The command line, checked as far as it can be without the profile.
Options parse_options(int argc, char** argv) {
  CLI::App app{"dodont-bridge: MIT-protocol motor bridge with a safety layer over SocketCAN"};
  app.footer(std::string(kFooter) + "\n" + bridge::kExitHelp);
  Options o;
  app.add_option("--can", o.can_list, "CAN interfaces, one per profile bus: IFACE[,IFACE...]")
      ->required();
  app.add_option("--profile", o.profile_path, "robot profile JSON (models/profiles/*.json)")
      ->required();
  app.add_option("--log", o.log_path, "write every frame sent and received, candump -l format");
  app.add_option("--count", o.count, "status: periods to poll (default 10)")
      ->check(CLI::Range(1, 100000));
  app.add_option(
         "--timeout", o.timeout_s,
         "seconds: enable holds this long (default 5); stream stops after it (default none)")
      ->check(CLI::Range(0.0, 86400.0));
  app.add_flag("--quiet", o.quiet, "do not print events");
  app.add_option("command", o.command, "status | zero | disable | enable | stream")->required();
  app.add_option("arg", o.arg, "zero: JOINT or all; stream: FILE or - (stdin)");
  apps::parse_command_line(app, argc, argv, "dodont-bridge");
  const std::string& c = o.command;
  if (c != "status" && c != "zero" && c != "disable" && c != "enable" && c != "stream") {
    die(kExitUsage, "unknown command '" + c + "' (status, zero, disable, enable, stream)");
  }
  if (c == "zero" && o.arg.empty()) die(kExitUsage, "zero: needs a joint name or 'all'");
  if ((c == "status" || c == "disable" || c == "enable") && !o.arg.empty()) {
    die(kExitUsage, c + ": unexpected argument '" + o.arg + "'");
  }
  return o;
}

// One run of a command over a configured bridge: what each period does, the operator's held
// setpoints, the stream's input, and the exit code. Every way out of an active run goes through
// the bridge (deactivate or e-stop), whose write() of the last periods sends damping and exit
// motor mode before cycle() reports done.
class Session {
 public:
  Session(const Options& o, const profile::RobotProfile& p, std::vector<std::string> ifaces,
          bridge::Bridge* br, LineReader* reader)
      : o_(o), prof_(p), ifaces_(std::move(ifaces)), br_(*br), reader_(reader) {}

  void start(int64_t t0, int zero_motor) {
    t0_ = t0;
    deadline_ = o_.timeout_s >= 0 ? t0 + static_cast<int64_t>(o_.timeout_s * 1e9)
                                  : (o_.command == "enable" ? t0 + 5000000000LL : INT64_MAX);
    if (o_.command == "zero") br_.zero(zero_motor, t0);
    if (o_.command == "enable" || o_.command == "stream") br_.activate(t0);
    if (o_.command == "disable") {
      // Nothing of ours is enabled: send exit-motor-mode through the e-stop-free disable path.
      br_.activate(t0);
      br_.deactivate(t0);
    }
  }

  // One period after read(): events, then what the command does; true when the run is over (the
  // caller still writes this period).
  bool cycle(int64_t now) {
    drain_events();
    const bridge::State st = br_.state();
    if (st == bridge::State::kActive) was_active_ = true;
    // Entering ACTIVE starts from the measured pose: hold it until the input says otherwise.
    if (st == bridge::State::kActive && !held_init_) {
      for (int i = 0; i < prof_.motor_count; ++i) {
        held_[i] = {br_.motor(i).joint.q, 0.0f, prof_.motors[i].default_kp,
                    prof_.motors[i].default_kd, 0.0f};
      }
      held_init_ = true;
    }
    if (st == bridge::State::kInactive) held_init_ = false;
    const int cycle = cycles_++;
    if (st == bridge::State::kEstop) {
      if (exit_code_ == kExitOk) exit_code_ = kExitStopped;  // a bad input line keeps exit 1
      return true;
    }
    if (st == bridge::State::kFault) {
      exit_code_ = kExitFault;
      return true;
    }
    const std::string& c = o_.command;
    if (c == "status") return cycle + 1 >= o_.count;
    if (c == "zero")
      return now - t0_ > bridge::Bridge::kZeroSilenceNs + 10 * prof_.timing.period_ns;
    if (c == "disable") return st == bridge::State::kInactive && cycle > 0;
    if (c == "enable") {
      if (st == bridge::State::kActive) {
        if (now >= deadline_) {
          br_.deactivate(now);
        } else {
          hold(now);
        }
      }
      return st == bridge::State::kInactive && cycle > 0;
    }
    return stream_cycle(now, st);
  }

  // The status table for status and zero, and the exit code.
  int finish(int64_t end) {
    const std::string& c = o_.command;
    if (c == "status" || c == "zero") {
      print_status(br_, ifaces_, end);
      for (int i = 0; i < prof_.motor_count; ++i) {
        if (br_.motor(i).replies == 0) {
          const profile::MotorProfile& m = prof_.motors[i];
          std::fprintf(stderr, "dodont-bridge: motor '%s' (bus %d %s id %d) did not reply\n",
                       m.joint, m.bus, ifaces_[m.bus].c_str(), m.can_id);
          if (exit_code_ == kExitOk) exit_code_ = kExitFault;
          break;
        }
      }
    }
    if ((c == "enable" || c == "stream") && (enable_failed_ || !was_active_) &&
        exit_code_ == kExitOk) {
      exit_code_ = kExitFault;
    }
    return exit_code_;
  }

 private:
  void hold(int64_t now) {
    br_.set_setpoints({held_.data(), static_cast<size_t>(prof_.motor_count)}, now);
  }

  void drain_events() {
    bridge::Event ev;
    char line[256];
    while (br_.pop_event(&ev)) {
      if (ev.kind == bridge::EventKind::kEnableFailedNoReply ||
          ev.kind == bridge::EventKind::kEnableFailedOutOfLimits ||
          ev.kind == bridge::EventKind::kEnableFailedMotorError) {
        enable_failed_ = true;
      }
      if (!o_.quiet) {
        br_.format_event(ev, line, sizeof line);
        std::fprintf(stderr, "dodont-bridge: %s\n", line);
      }
    }
  }

  // stream: one input line per period (none while a `wait` runs), disable at the end of input
  // or the --timeout.
  bool stream_cycle(int64_t now, bridge::State st) {
    if (now >= deadline_ && st == bridge::State::kActive) br_.deactivate(now);
    if (now < wait_until_ && st == bridge::State::kActive) {
      hold(now);
    } else if (!input_done_ && (st == bridge::State::kActive || st == bridge::State::kInactive)) {
      std::string_view text;
      bool too_long = false;
      const int r = reader_->next(&text, &too_long);
      if (r < 0) {
        input_done_ = true;
        br_.deactivate(now);
      } else if (r > 0) {
        apply_line(text, too_long, now, st);
      }
    }
    return (input_done_ || now >= deadline_) && st == bridge::State::kInactive;
  }

  void apply_line(std::string_view text, bool too_long, int64_t now, bridge::State st) {
    // Bad input is never turned into a command: e-stop (damping, then exit motor mode before the
    // loop ends), then report. An over-long line is bad input like any other.
    std::string error;
    const bool bad = too_long || !bridge::parse_setpoint_line(text, prof_, &parsed_, &error);
    if (bad) {
      if (too_long) {
        error = "line longer than 8191 bytes";
        parsed_.kind = bridge::LineKind::kEmpty;
      }
      br_.estop(now);
      std::fprintf(stderr, "dodont-bridge: input: %s\n", error.c_str());
      exit_code_ = kExitUsage;
    }
    switch (parsed_.kind) {
      case bridge::LineKind::kEmpty:
        break;
      case bridge::LineKind::kSetpoints:
        for (int i = 0; i < prof_.motor_count; ++i) {
          if (parsed_.set[i]) held_[i] = parsed_.command[i];
        }
        if (st == bridge::State::kActive) hold(now);
        break;
      case bridge::LineKind::kEnable:
        br_.activate(now);
        break;
      case bridge::LineKind::kDisable:
        br_.deactivate(now);
        break;
      case bridge::LineKind::kEstop:
        br_.estop(now);
        break;
      case bridge::LineKind::kRearm:
        br_.rearm(now);
        break;
      case bridge::LineKind::kStatus:
        print_status(br_, ifaces_, now);
        break;
      case bridge::LineKind::kZero:
        br_.zero(parsed_.zero_motor, now);
        break;
      case bridge::LineKind::kWait:
        wait_until_ = now + parsed_.wait_ns;
        break;
    }
  }

  const Options& o_;
  const profile::RobotProfile& prof_;
  const std::vector<std::string> ifaces_;
  bridge::Bridge& br_;
  LineReader* reader_;
  bridge::ParsedLine parsed_;
  std::array<bridge::JointCommand, profile::kMaxMotors> held_{};
  int64_t t0_ = 0, deadline_ = INT64_MAX, wait_until_ = 0;
  bool input_done_ = false, was_active_ = false, held_init_ = false, enable_failed_ = false;
  int exit_code_ = kExitOk;
  int cycles_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse_options(argc, argv);
  profile::RobotProfile prof;
  std::string error;
  if (!profile::load_profile(o.profile_path, &prof, &error)) die(kExitUsage, error);
  std::vector<std::string> ifaces;
  if (!apps::parse_can_list(o.can_list, &ifaces, &error)) die(kExitUsage, error);
  if (static_cast<int>(ifaces.size()) != prof.bus_count) {
    die(kExitUsage, "--can lists " + std::to_string(ifaces.size()) + " interface(s) but profile '" +
                        prof.name + "' has " + std::to_string(prof.bus_count) + " bus(es)");
  }
  int zero_motor = -1;
  if (o.command == "zero" && o.arg != "all") {
    zero_motor = prof.find_joint(o.arg);
    if (zero_motor < 0) die(kExitUsage, "zero: unknown joint '" + o.arg + "'");
  }
  std::unique_ptr<LineReader> reader;
  if (o.command == "stream") {
    int fd = STDIN_FILENO;
    if (!o.arg.empty() && o.arg != "-") {
      fd = ::open(o.arg.c_str(), O_RDONLY | O_CLOEXEC);
      if (fd < 0) die(kExitUsage, o.arg + ": " + std::strerror(errno));
    }
    reader = std::make_unique<LineReader>(fd);
  }

  // Open every bus; only replies (host id) and error frames pass the kernel filter.
  std::vector<std::unique_ptr<can::SocketCan>> sockets;
  std::vector<can::CanTransport*> transports;
  const can::SocketCanOptions so = bridge::host_socket_options(prof);
  if (!can::open_buses(ifaces, so, &sockets, &transports, &error)) die(kExitUsage, error);
  bridge::Bridge br;
  if (!br.configure(prof, transports, &error)) die(kExitUsage, error);
  can::CandumpWriter log;
  std::unique_ptr<LogSink> sink;
  if (!o.log_path.empty()) {
    if (!log.open(o.log_path, &error)) die(kExitUsage, "--log " + error);
    sink = std::make_unique<LogSink>(&log, ifaces);
    br.set_frame_sink(sink.get());
  }

  apps::on_signals({SIGINT, SIGTERM}, on_signal);

  Session session(o, prof, ifaces, &br, reader.get());
  session.start(clock_ns(CLOCK_MONOTONIC), zero_motor);
  const int64_t period = prof.timing.period_ns;
  bool signalled = false;
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  for (;;) {
    const int64_t now = clock_ns(CLOCK_MONOTONIC);
    if (g_signal != 0 && !signalled) {
      signalled = true;
      br.estop(now);
    }
    br.read(now);
    const bool done = session.cycle(now);
    br.write(now);
    if (done) break;
    // Absolute-time sleep to the next period: no drift, no busy wait.
    next.tv_nsec += static_cast<decltype(next.tv_nsec)>(period);  // period < 1 s (profile check)
    while (next.tv_nsec >= 1000000000) {
      next.tv_nsec -= 1000000000;
      ++next.tv_sec;
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr) == EINTR) {
      if (g_signal != 0) break;
    }
  }
  const int exit_code = session.finish(clock_ns(CLOCK_MONOTONIC));
  if (log.is_open() && !log.close(&error)) die(kExitFault, "--log " + error);
  return exit_code;
}
