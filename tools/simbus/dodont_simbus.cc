// dodont-simbus: a robot's MuJoCo model behind emulated MIT motor controllers on SocketCAN, with
// fault injection and a limit check of every received command; reports what it saw on exit.
#include <poll.h>
#include <sys/prctl.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "can/socketcan.h"
#include "faults.h"
#include "profile/profile.h"
#include "simbus.h"
#if DODONT_SIMBUS_VIDEO
#include "video_plugin.h"
#endif

namespace {

using namespace dodont;

constexpr int kExitOk = 0;
constexpr int kExitUsage = 1;      // bad arguments, profile, model, scenario or interface
constexpr int kExitRuntime = 2;    // a socket failed while running
constexpr int kExitViolation = 4;  // a received command was outside the profile's limits

volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_signal(int sig) {
  g_signal = sig;
}

[[noreturn]] void die(int code, const std::string& message) {
  std::fprintf(stderr, "dodont-simbus: %s\n", message.c_str());
  std::exit(code);
}

int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::vector<std::string> split_ifaces(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  for (;;) {
    const size_t c = s.find(',', start);
    out.push_back(s.substr(start, c == std::string::npos ? std::string::npos : c - start));
    if (out.back().empty()) die(kExitUsage, "--can: empty interface name in '" + s + "'");
    if (c == std::string::npos) break;
    start = c + 1;
  }
  return out;
}

const char* kFooter =
    R"(Each profile motor is an emulated MIT motor controller (bgkatz/motorcontrol semantics):
one reply per received frame (on the profile's host id, byte 0 = motor id), a 25 ms command
watchdog in motor mode that zeroes the setpoint, enter (FC) / exit (FD) / set-zero (FE, menu
mode only, ~1 s of silence), and commands received before enter kept and applied on enter.
Torque tau = kp (p_des - p) + kd (v_des - v) + t_ff, clamped to +-t_max, is applied to the
joint; the MJCF's own actuators are disabled (tools/simbus/README.md).

Faults (--fault LINE, repeatable, or --scenario FILE with one line each):
  AT_MS KIND TARGET [for=MS] [p=PROB] [ms=DELAY] [std=RAD] [len=N] [code=N]
  KIND   drop (p, default 1) | delay (ms, default 10) | stuck | noise (std, default 0.01) |
         silent | bus-off | error-passive | reply-len (len, default 5) | motor-error (code)
  TARGET JOINT | busN | all | body
  body   the profile's body-state node: silent | drop (p) | stale-counter | bad-crc | frozen |
         torn (frames of one sample with different counters)
  e.g. --fault '500 silent bthigh for=200' --fault '1000 bus-off bus1 for=50'
       --fault '800 torn body for=100'

Body-state node: when the profile has a body_state section, the simbus also sends its samples
(models/BODY_STATE.md) from MuJoCo's state at the node's rate, with the profile's sim_noise_std,
sim_bias and sim_latency_us (--body-ideal: none of them; --no-body-state: no node).

Examples:
  dodont-simbus --robot cheetah --profile models/profiles/cheetah.json --can vcan0,vcan1
  dodont-simbus --robot quadruped --profile models/profiles/quadruped.json \
      --can vcan0,vcan1,vcan2,vcan3 --lockstep --duration 10 --scenario faults.txt

Video (--video OUT.mp4|.mkv|.avi): the robot rendered every 1/fps simulated seconds with the
trainer's EGL renderer on its own thread, written when the run ends; only in builds with the
trainer's renderer (trainer/render, trainer/video).

Exit codes: 0 ok, 1 bad arguments / profile / model / scenario / interface, 2 socket failure,
4 a received command was outside the profile's limits (the report names it).)";

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dodont-simbus: simulated robot behind emulated MIT motor controllers"};
  app.footer(kFooter);
  std::string robot, profile_path, can_list, scenario, report_path;
  std::vector<std::string> fault_lines;
  double duration_s = 0, physics_dt_us = 500, watchdog_ms = 25;
  int reply_len = 8;
  uint64_t seed = 1;
  bool lockstep = false, quiet = false, body_ideal = false, no_body = false;
  app.add_option("--robot", robot, "cheetah | quadruped | point_mass | path/to/model.xml")
      ->required();
  app.add_option("--profile", profile_path, "robot profile JSON (models/profiles/*.json)")
      ->required();
  app.add_option("--can", can_list, "CAN interfaces, one per profile bus: IFACE[,IFACE...]")
      ->required();
  app.add_flag("--lockstep", lockstep, "step one control period of physics per command cycle");
  app.add_option("--physics-dt-us", physics_dt_us, "physics timestep in us (default 500)")
      ->check(CLI::Range(10.0, 10000.0));
  app.add_option("--reply-len", reply_len, "firmware reply length 6, 7 or 8 (default 8)")
      ->check(CLI::IsMember({6, 7, 8}));
  app.add_option("--watchdog-ms", watchdog_ms, "firmware command watchdog, 0 = off (default 25)")
      ->check(CLI::Range(0.0, 2500.0));
  app.add_option("--fault", fault_lines, "one fault line (see below); repeatable");
  app.add_option("--scenario", scenario, "file of fault lines");
  app.add_option("--duration", duration_s, "seconds to run (default: until SIGINT/SIGTERM)")
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--seed", seed, "seed of drop and noise faults (default 1)");
  app.add_option("--report", report_path, "also write the exit report to this file");
  app.add_flag("--quiet", quiet, "do not print fault start/end lines");
  app.add_flag("--body-ideal", body_ideal,
               "body-state node without the profile's noise, bias and latency");
  app.add_flag("--no-body-state", no_body, "do not emulate the profile's body-state node");
  std::string video_path, video_camera;
  double video_fps = 25, video_max_s = 600;
  int video_size = 256;
#if DODONT_SIMBUS_VIDEO
  app.add_option("--video", video_path, "render the run to OUT.mp4 (H.264), .mkv (FFV1) or .avi");
  app.add_option("--video-fps", video_fps, "frames per simulated second (default 25)")
      ->check(CLI::Range(1.0, 1000.0));
  app.add_option("--video-size", video_size, "frame width and height (default 256)")
      ->check(CLI::Range(16, 256));
  app.add_option("--video-camera", video_camera,
                 "model camera or follow:BODY (default: the trainer's camera of the robot)");
  app.add_option("--video-max-s", video_max_s,
                 "simulated seconds recorded at most; frames stay in memory (default 600)")
      ->check(CLI::Range(0.0, 86400.0));
#else
  app.add_option("--video", video_path,
                 "not available: this dodont-simbus was built without the trainer's renderer");
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    die(kExitUsage, std::string(e.what()) + " (see --help)");
  }

  profile::RobotProfile prof;
  std::string error;
  if (!profile::load_profile(profile_path, &prof, &error)) die(kExitUsage, error);
  const std::vector<std::string> ifaces = split_ifaces(can_list);
  if (static_cast<int>(ifaces.size()) != prof.bus_count) {
    die(kExitUsage, "--can lists " + std::to_string(ifaces.size()) + " interface(s) but profile '" +
                        prof.name + "' has " + std::to_string(prof.bus_count) + " bus(es)");
  }
  std::vector<simbus::Fault> faults;
  if (!scenario.empty() && !simbus::load_fault_file(scenario, prof, &faults, &error)) {
    die(kExitUsage, error);
  }
  for (const std::string& line : fault_lines) {
    simbus::Fault f;
    bool is_fault = false;
    if (!simbus::parse_fault_line(line, prof, &f, &is_fault, &error)) die(kExitUsage, error);
    if (!is_fault) die(kExitUsage, "--fault: empty fault line");
    faults.push_back(f);
  }

  std::vector<std::unique_ptr<can::SocketCan>> sockets;
  std::vector<can::CanTransport*> transports;
  can::SocketCanOptions so;
  so.error_mask = 0;  // the motors do not react to bus errors; the faults inject them
  if (!can::open_buses(ifaces, so, &sockets, &transports, &error)) die(kExitUsage, error);
  std::vector<pollfd> fds;
  for (const auto& s : sockets) fds.push_back({s->fd(), POLLIN, 0});

  simbus::SimOptions opt;
  opt.physics_dt_s = physics_dt_us * 1e-6;
  opt.lockstep = lockstep;
  opt.reply_len = static_cast<uint8_t>(reply_len);
  opt.watchdog_ns = static_cast<int64_t>(watchdog_ms * 1e6);
  opt.seed = seed;
  opt.log = quiet ? nullptr : stderr;
  opt.body_ideal = body_ideal;
  opt.body_node = !no_body;
  simbus::SimBus sim;
  if (!sim.configure(robot, prof, transports, opt, std::move(faults), &error)) {
    die(kExitUsage, error);
  }

#if DODONT_SIMBUS_VIDEO
  std::unique_ptr<simbus::VideoPlugin> recorder;
  if (!video_path.empty()) {
    simbus::VideoOptions vo;
    vo.path = video_path;
    vo.camera = video_camera;
    vo.robot = robot;
    vo.fps = video_fps;
    vo.size = video_size;
    vo.max_seconds = video_max_s;
    recorder = std::make_unique<simbus::VideoPlugin>();
    // Lockstep waits for the renderer (a complete video); real time drops frames instead.
    if (!recorder->open(simbus::default_video_plugin_path(), sim.model(), vo, lockstep, &error)) {
      die(kExitUsage, error);
    }
  }
#else
  if (!video_path.empty()) {
    die(kExitUsage, "--video: this dodont-simbus was built without the trainer's renderer");
  }
#endif

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  // The default 50 us timer slack would delay every physics-step wakeup by that much.
  prctl(PR_SET_TIMERSLACK, 1000UL, 0, 0, 0);
  const int64_t t0 = mono_ns();
  const int64_t end = duration_s > 0 ? t0 + static_cast<int64_t>(duration_s * 1e9) : INT64_MAX;
  sim.start(t0);
  if (!quiet) {
    std::fprintf(stderr, "dodont-simbus: %s on %s, %d motors, %s\n", sim.model_path().c_str(),
                 can_list.c_str(), prof.motor_count, lockstep ? "lockstep" : "real time");
  }
  int exit_code = kExitOk;
  while (g_signal == 0) {
    const int64_t now = mono_ns();
    if (now >= end) break;
    sim.service(now);
#if DODONT_SIMBUS_VIDEO
    if (recorder) recorder->offer(sim.data());
#endif
    // Sleep in poll() until a frame arrives or the next physics step / delayed reply is due.
    const int64_t wake = std::min(sim.next_deadline_ns(), std::min(end, now + 10000000));
    const int64_t wait_ns = wake - mono_ns();
    timespec ts{0, wait_ns > 0 ? static_cast<long>(wait_ns) : 0};
    const int r = ppoll(fds.data(), fds.size(), &ts, nullptr);
    if (r < 0 && errno != EINTR) {
      std::fprintf(stderr, "dodont-simbus: poll: %s\n", std::strerror(errno));
      exit_code = kExitRuntime;
      break;
    }
    for (const pollfd& p : fds) {
      if (p.revents & (POLLERR | POLLNVAL)) {
        std::fprintf(stderr, "dodont-simbus: CAN socket failed (interface down?)\n");
        exit_code = kExitRuntime;
      }
    }
    if (exit_code != kExitOk) break;
  }
  sim.report(stdout);
  std::fflush(stdout);
  if (!report_path.empty()) {
    FILE* f = std::fopen(report_path.c_str(), "w");
    if (f == nullptr) die(kExitUsage, "--report " + report_path + ": " + std::strerror(errno));
    sim.report(f);
    std::fclose(f);
  }
#if DODONT_SIMBUS_VIDEO
  if (recorder) {
    if (recorder->finish(&error)) {
      std::printf("video: %llu frames (%llu dropped) of %dx%d at %.3g fps -> %s\n",
                  static_cast<unsigned long long>(recorder->frames()),
                  static_cast<unsigned long long>(recorder->dropped()), video_size, video_size,
                  video_fps, video_path.c_str());
    } else {
      std::fprintf(stderr, "dodont-simbus: %s\n", error.c_str());
      if (exit_code == kExitOk) exit_code = kExitRuntime;
    }
  }
#endif
  if (exit_code == kExitOk && sim.violations() > 0) exit_code = kExitViolation;
  return exit_code;
}
