// dodont-run: the onboard skill runner. Live: the control loop (runner/live.h) over SocketCAN
// through the command bridge (enable, limits, watchdogs, e-stop). --replay: a recorded feedback log
// through the same runner with no bus, writing the command frames (candump -l) bit for bit.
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

#include "apps/cli.h"
#include "bridge/bridge.h"
#include "bridge/exit_status.h"
#include "camera/converted_source.h"
#include "camera/frame_socket.h"
#include "camera/v4l2_camera.h"
#include "can/candump_log.h"
#include "can/socketcan.h"
#include "dodont/metadata.h"
#include "profile/profile.h"
#include "runner/feedback.h"
#include "runner/frame_log.h"
#include "runner/live.h"
#include "runner/loop_stats.h"
#include "runner/realtime_host.h"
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
  return bridge::kExitUsage;
}

const char* kFooter =
    R"(Live: enables the motors through the command bridge (limits, watchdogs), runs the policy at
the model's period and stops at --duration (disable) or on SIGINT/SIGTERM: a latched e-stop
(damp, exit motor mode). SIGUSR1 prints the loop statistics.
Body state: observation elements that are not motor feedback (q:rootx, xpos:torso:0, ...)
come from the profile's body_state node (models/BODY_STATE.md); enabling waits for its first
sample, and a faulty or stale node damps every motor until the next run.
Replay (--replay LOG): the same runner over a recorded candump -l feedback log (motor replies
and body-state frames), no bus; the command frames go to -o.
Camera (--camera): with a model whose safety scorer is the instruction network (graph
'instruction'), every runner step scores the last two camera frames; a frame older than
runner.frame_max_age_ms is the monitor's fallback. v4l2:/dev/videoN captures a camera at
--camera-size (YUYV, the fastest rate it offers) and converts it to the network's input as the
training videos were (centre crop, area averaging); simbus:PATH takes frames a simulated camera
rendered from a socket. --frames-log records what the camera gave every step, and
--replay LOG --frames FILE replays the decisions from it.)";

bool parse_reals(const std::string& s, std::vector<double>* out) {
  out->clear();
  for (const auto& part : apps::split_commas(s)) {
    char* end = nullptr;
    const double v = std::strtod(part.c_str(), &end);
    if (part.empty() || *end != '\0' || !std::isfinite(v)) return false;
    out->push_back(v);
  }
  return true;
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

// trips: live, body faults that damped the robot; replay, steps written as damping.
void print_body(const body_state::ReceiverCounters& c, uint64_t trips, body_state::Fault first) {
  std::fprintf(
      stderr,
      "dodont-run: body-state samples %llu frames %llu lost %llu faults %llu (crc %llu "
      "length %llu counter %llu index %llu padding %llu torn %llu repeated %llu "
      "out-of-order %llu no-estimate %llu stale-gaps %llu) damped %llu%s%s\n",
      static_cast<unsigned long long>(c.samples), static_cast<unsigned long long>(c.frames),
      static_cast<unsigned long long>(c.lost), static_cast<unsigned long long>(c.faults()),
      static_cast<unsigned long long>(c.crc), static_cast<unsigned long long>(c.length),
      static_cast<unsigned long long>(c.counter), static_cast<unsigned long long>(c.index),
      static_cast<unsigned long long>(c.padding), static_cast<unsigned long long>(c.torn),
      static_cast<unsigned long long>(c.repeated), static_cast<unsigned long long>(c.out_of_order),
      static_cast<unsigned long long>(c.no_estimate), static_cast<unsigned long long>(c.gaps),
      static_cast<unsigned long long>(trips), first == body_state::Fault::kNone ? "" : ": ",
      first == body_state::Fault::kNone ? "" : body_state::fault_name(first));
}

// --camera SPEC for a runner that scores frames. simbus:PATH: the simbus's socket, whose camera
// record must be the one the instruction network was trained with (instruction.camera).
// v4l2:DEVICE: a camera captured at capture_size YUYV, converted to the network's input size
// (pixel_convert.h: centre crop, BT.601, area averaging).
std::unique_ptr<camera::FrameSource> open_camera(const std::string& spec,
                                                 const std::string& capture_size,
                                                 const runner::Runner& run, const Model& model,
                                                 std::string* error) {
  const camera::FrameFormat rgb{run.frame_width(), run.frame_height(), camera::PixelFormat::kRgb24};
  if (spec.rfind("simbus:", 0) == 0) {
    auto cam = std::make_unique<camera::FrameSocketReceiver>(spec.substr(7), rgb);
    if (!cam->configure(error)) return nullptr;
    std::vector<std::string> trained;
    std::string meta_error;
    metadata::read_strings(model, "instruction.camera", &trained, &meta_error);
    if (!trained.empty() && cam->camera_record() != trained[0]) {
      *error = std::string("--camera ") + spec + ": the simbus renders " +
               (cam->camera_record().empty() ? std::string("an unrecorded view")
                                             : cam->camera_record()) +
               ", the instruction network was trained on " + trained[0];
      return nullptr;
    }
    return cam;
  }
  if (spec.rfind("v4l2:", 0) == 0) {
    int w = 0, h = 0;
    char tail = 0;
    if (std::sscanf(capture_size.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w < 1 || h < 1) {
      *error = "--camera-size " + capture_size + ": expected WIDTHxHEIGHT, e.g. 640x480";
      return nullptr;
    }
    auto cam = std::make_unique<camera::ConvertedSource>(
        std::make_unique<camera::V4l2Camera>(spec.substr(5),
                                             camera::FrameFormat{w, h, camera::PixelFormat::kYuyv}),
        run.frame_width(), run.frame_height());
    if (!cam->configure(error)) return nullptr;
    const auto& v4l2 = static_cast<const camera::V4l2Camera&>(cam->source());
    // A camera slower than the bound would leave every other step stale: refuse it up front.
    if (v4l2.frame_period_ns() > run.frame_max_age_ns()) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "--camera %s delivers a frame every %.1f ms, longer than the model's "
                    "%s %.1f (dodont-export --frame-max-age-ms)",
                    spec.c_str(), 1e-6 * static_cast<double>(v4l2.frame_period_ns()),
                    runner_keys::kFrameMaxAgeMs.name,
                    1e-6 * static_cast<double>(run.frame_max_age_ns()));
      *error = buf;
      return nullptr;
    }
    std::fprintf(stderr, "dodont-run: camera %s (%s) %dx%d YUYV every %.1f ms -> %dx%d RGB\n",
                 cam->name(), v4l2.driver(), w, h,
                 1e-6 * static_cast<double>(v4l2.frame_period_ns()), run.frame_width(),
                 run.frame_height());
    return cam;
  }
  *error = "--camera " + spec + ": expected simbus:PATH or v4l2:DEVICE";
  return nullptr;
}

struct Options {
  std::string model_path, profile_path, can_list, replay_path, out_path = "-", log_path, skill,
                                                               goal;
  std::string kernels = "auto", camera_spec, camera_size = "640x480", frames_log_path, frames_path;
  bool controller = false, lock = false, quiet = false;
  int fifo = 0;
  double duration = 0;
};

// The command line; exits on --help and on a usage error.
Options parse_options(int argc, char** argv) {
  CLI::App app{"dodont-run: run learned skills on the robot (or replay a feedback log)"};
  app.footer(std::string(kFooter) + "\n" + bridge::kExitHelp);
  Options o;
  app.add_option("--model", o.model_path, "deployable model file (dodont-export quantize)")
      ->required();
  app.add_option("--profile", o.profile_path, "robot profile JSON (models/profiles/)")->required();
  app.add_option("--can", o.can_list, "interfaces, one per profile bus: can0[,can1...]");
  app.add_option("--replay", o.replay_path, "replay this candump -l feedback log instead of a bus");
  app.add_option("-o,--out", o.out_path,
                 "replay: write command frames here (candump -l; - = stdout)");
  app.add_option("--log", o.log_path, "live: log every frame sent and received (candump -l)");
  app.add_option("--skill", o.skill, "fixed skill: z1,z2,... or a skill name from the model");
  app.add_option("--goal", o.goal,
                 "goal-directed: x,y (z = normalise(phi(g) - phi(s)) every step); with "
                 "--controller, the goal a goal-conditioned controller steers to");
  app.add_flag("--controller", o.controller,
               std::string("let the model's controller graph choose z every ") +
                   runner_keys::kControllerInterval.name + " steps");
  app.add_option("--kernels", o.kernels, "auto or reference")
      ->check(CLI::IsMember({"auto", "reference"}));
  app.add_option("--fifo", o.fifo, "live: SCHED_FIFO priority (1..99), 0 = normal scheduling")
      ->check(CLI::Range(0, 99));
  app.add_flag("--mlock", o.lock, "live: mlockall(MCL_CURRENT | MCL_FUTURE) before the loop");
  app.add_option("--duration", o.duration,
                 "live: stop (deactivate) after this many seconds, 0 = until SIGINT");
  app.add_flag("-q,--quiet", o.quiet, "do not print the statistics line on exit");
  app.add_option("--camera", o.camera_spec,
                 "live: frames for the instruction graph's safety score: v4l2:/dev/videoN or "
                 "simbus:PATH");
  app.add_option("--camera-size", o.camera_size,
                 "live, v4l2: the capture size (YUYV), converted to the network's input");
  app.add_option("--frames-log", o.frames_log_path,
                 "live: record the camera's input to every runner step (for --replay --frames)");
  app.add_option("--frames", o.frames_path, "replay: the live run's --frames-log");
  apps::parse_command_line(app, argc, argv, "dodont-run");
  const int modes =
      (o.skill.empty() ? 0 : 1) + (o.goal.empty() || o.controller ? 0 : 1) + (o.controller ? 1 : 0);
  if (modes > 1) std::exit(fail("choose one of --skill, --goal and --controller"));
  if (o.replay_path.empty() && o.can_list.empty())
    std::exit(fail("give --can IFACE[,IFACE...] or --replay LOG"));
  return o;
}

// --replay: the recorded feedback (and frame) log through the same runner, no bus.
int run_replay_mode(const Options& o, const profile::RobotProfile& prof,
                    const std::vector<std::string>& ifaces, runner::Runner* run,
                    runner::LoopStats* stats) {
  std::string error;
  runner::ReplayLog log;
  if (!runner::read_replay_log(o.replay_path, &log, stderr, &error)) return fail(error);
  can::CandumpWriter out;
  if (!out.open(o.out_path == "-" ? "/dev/stdout" : o.out_path, &error)) return fail(error);
  std::fprintf(stderr, "dodont-run: %s\n", run->describe().c_str());
  runner::FrameLog frames;
  if (!o.frames_path.empty() && !runner::read_frame_log(o.frames_path, &frames, &error))
    return fail(error);
  runner::ReplayResult res;
  if (!runner::run_replay(*run, prof, log, ifaces, &out, stderr, stats, &res, &error,
                          o.frames_path.empty() ? nullptr : &frames))
    return fail(error);
  if (!out.close(&error)) return fail(error);
  std::fprintf(
      stderr,
      "dodont-run: replay ticks %llu steps %llu waiting %llu frames %llu bad-lines %llu "
      "foreign-iface %llu fallback-steps %llu clamped %llu\n",
      static_cast<unsigned long long>(res.ticks), static_cast<unsigned long long>(res.steps),
      static_cast<unsigned long long>(res.waiting), static_cast<unsigned long long>(res.frames_out),
      static_cast<unsigned long long>(log.bad_lines),
      static_cast<unsigned long long>(res.foreign_iface),
      static_cast<unsigned long long>(run->counters().fallback_steps),
      static_cast<unsigned long long>(run->counters().clamped));
  print_feedback(res.feedback);
  if (prof.body.present) print_body(res.body, res.body_damped, res.body_fault);
  if (!o.quiet) stats->print(stderr, "dodont-run: replay compute");
  return bridge::kExitOk;
}

// Live: the runner over SocketCAN through the command bridge, until --duration or a signal.
int run_live_mode(const Options& o, const profile::RobotProfile& prof,
                  const std::vector<std::string>& ifaces, const Model& model, runner::Runner* run,
                  runner::LoopStats* stats) {
  std::string error;
  std::vector<std::unique_ptr<can::SocketCan>> sockets;
  std::vector<can::CanTransport*> transports;
  // replies (host id), the body-state node's frames and error frames only
  const can::SocketCanOptions so = bridge::host_socket_options(prof);
  if (!can::open_buses(ifaces, so, &sockets, &transports, &error)) return fail(error);
  can::CandumpWriter log;
  if (!o.log_path.empty() && !log.open(o.log_path, &error)) return fail(error);
  std::unique_ptr<camera::FrameSource> cam;
  if (!o.camera_spec.empty() &&
      !(cam = open_camera(o.camera_spec, o.camera_size, *run, model, &error)))
    return fail(error);
  runner::FrameLogWriter frames_log;
  if (!o.frames_log_path.empty() &&
      !frames_log.open(o.frames_log_path, run->frame_width(), run->frame_height(), &error))
    return fail(error);

  apps::on_signals({SIGINT, SIGTERM}, on_stop);
  apps::on_signals({SIGUSR1}, on_usr1);
  if (std::string rt_error; !runner::enter_realtime(o.lock, o.fifo, &rt_error))
    return fail(rt_error);

  std::fprintf(stderr, "dodont-run: %s\n", run->describe().c_str());
  runner::RealTimeHost host(&g_stop, &g_stats);
  runner::LiveOptions lo;
  lo.duration_ns = o.duration > 0 ? static_cast<int64_t>(o.duration * 1e9) : 0;
  lo.log = &log;
  lo.ifaces = ifaces;
  lo.camera = cam.get();
  lo.frame_log = &frames_log;
  runner::LiveResult res;
  const int rc = runner::run_live(*run, prof, transports, host, lo, stats, &res, &error);
  if (rc < 0) return fail(error);
  if (!log.close(&error)) std::fprintf(stderr, "dodont-run: %s\n", error.c_str());
  if (!frames_log.close(&error)) std::fprintf(stderr, "dodont-run: %s\n", error.c_str());
  if (cam != nullptr) {
    std::fprintf(stderr, "dodont-run: camera %s: %llu frames, %llu read errors, %llu stale steps\n",
                 cam->name(), static_cast<unsigned long long>(res.camera_frames),
                 static_cast<unsigned long long>(res.camera_errors),
                 static_cast<unsigned long long>(run->stale_frame_steps()));
  }
  print_feedback(res.feedback);
  if (prof.body.present) print_body(res.body, res.bridge.body_trips, body_state::Fault::kNone);
  if (!o.quiet) stats->print(stderr, "dodont-run: loop");
  return runner::live_exit_status(rc, res);
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse_options(argc, argv);
  std::string error;
  profile::RobotProfile prof;
  if (!profile::load_profile(o.profile_path, &prof, &error)) return fail(error);
  std::vector<std::string> ifaces;
  if (!o.can_list.empty() && !apps::parse_can_list(o.can_list, &ifaces, &error)) return fail(error);
  if (o.replay_path.empty() && static_cast<int>(ifaces.size()) != prof.bus_count) {
    return fail("--can lists " + std::to_string(ifaces.size()) + " interfaces, profile '" +
                prof.name + "' has " + std::to_string(prof.bus_count) + " buses");
  }
  FileStorage storage;
  Model model{};
  if (!runner::load_model_file(o.model_path, &storage, &model, &error)) return fail(error);
  runner::RunnerOptions opt;
  opt.camera = !o.camera_spec.empty() || !o.frames_path.empty();
  if (!o.replay_path.empty() && !o.camera_spec.empty())
    return fail("--camera is for live runs; replay takes --frames");
  if (o.replay_path.empty() && !o.frames_path.empty())
    return fail("--frames is for --replay; live runs take --camera");
  if (o.camera_spec.empty() && !o.frames_log_path.empty())
    return fail("--frames-log needs --camera");
  opt.kernels = o.kernels == "reference" ? KernelChoice::kReference : KernelChoice::kAuto;
  if (!o.skill.empty()) {
    if (!parse_reals(o.skill, &opt.skill)) {
      opt.skill.clear();
      opt.skill_name = o.skill;
    }
  } else {
    if (!o.goal.empty() && !parse_reals(o.goal, &opt.goal))
      return fail("--goal " + o.goal + ": expected numbers x,y");
    if (o.controller) {
      opt.mode = runner::SkillMode::kController;
    } else if (!o.goal.empty()) {
      opt.mode = runner::SkillMode::kGoal;
    }
  }
  auto run = std::make_unique<runner::Runner>();
  if (!run->configure(model, prof, opt, &error)) return fail(o.model_path + ": " + error);
  auto stats = std::make_unique<runner::LoopStats>();
  return o.replay_path.empty() ? run_live_mode(o, prof, ifaces, model, run.get(), stats.get())
                               : run_replay_mode(o, prof, ifaces, run.get(), stats.get());
}
