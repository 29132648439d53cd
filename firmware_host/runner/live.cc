// Live loop of dodont-run over CanTransport (see live.h).
#include "runner/live.h"

#include <algorithm>
#include <array>

#include "runner/replay.h"

namespace dodont::runner {
namespace {

// Logs every bridge frame (candump -l), feeds received ones to the runner's decoder and passes
// them to the test tap.
class LiveSink final : public bridge::FrameSink {
 public:
  LiveSink(FeedbackDecoder* d, const LiveOptions* o, LiveHost* h)
      : decoder_(d), opt_(o), host_(h) {}
  void on_frame(int bus, const can::CanFrame& f, bool transmitted) override {
    if (!transmitted) decoder_->handle(bus, f);
    if (opt_->log != nullptr && opt_->log->is_open()) {
      const int64_t wall = f.wall_ns != 0 ? f.wall_ns : host_->wall_ns();
      opt_->log->write(f, wall, opt_->ifaces[static_cast<size_t>(bus)].c_str());
    }
    if (opt_->tap != nullptr) opt_->tap->on_frame(bus, f, transmitted);
  }

 private:
  FeedbackDecoder* decoder_;
  const LiveOptions* opt_;
  LiveHost* host_;
};

}  // namespace

int run_live(Runner& runner, const profile::RobotProfile& profile,
             std::span<can::CanTransport* const> buses, LiveHost& host, const LiveOptions& opt,
             LoopStats* stats, LiveResult* result, std::string* error) {
  if (opt.log != nullptr && opt.log->is_open() &&
      static_cast<int>(opt.ifaces.size()) != profile.bus_count) {
    *error = "live: the log needs one interface name per bus";
    return -1;
  }
  bridge::Bridge br;
  if (!br.configure(profile, buses, error)) return -1;
  if (runner.needs_body() && !br.set_body_required(true)) {
    *error = "live: the policy observes the body state but profile '" + profile.name +
             "' has no body_state node";
    return -1;
  }
  if (runner.needs_frames()) {
    const camera::FrameFormat want{runner.frame_width(), runner.frame_height(),
                                   camera::PixelFormat::kRgb24};
    if (opt.camera == nullptr) {
      *error = "live: the model scores safety from camera frames but no camera was given";
      return -1;
    }
    if (!(opt.camera->format() == want)) {
      *error = std::string("live: camera ") + opt.camera->name() + " delivers " +
               std::to_string(opt.camera->format().width) + "x" +
               std::to_string(opt.camera->format().height) + ", the instruction graph takes " +
               std::to_string(want.width) + "x" + std::to_string(want.height) + " RGB";
      return -1;
    }
    if (!opt.camera->activate(error)) return -1;
  }
  FeedbackDecoder decoder;
  decoder.configure(profile);
  LiveSink sink(&decoder, &opt, &host);
  br.set_frame_sink(&sink);

  const int64_t period = profile.timing.period_ns;
  const int64_t every = std::max<int64_t>(1, (runner.period_ns() + period / 2) / period);
  *result = {};
  result->runner_every = static_cast<int>(every);
  std::array<mit::CommandRaw, profile::kMaxMotors> cmd{};
  const auto n = static_cast<size_t>(profile.motor_count);
  bool have_cmd = false;
  int64_t deadline = host.now_ns();
  const int64_t stop_at = opt.duration_ns > 0 ? deadline + opt.duration_ns : INT64_MAX;
  bool stopping = false, deactivating = false;
  br.activate(deadline);
  char line[256];
  int rc = 0;
  uint64_t active_ticks = 0;
  camera::FrameSource* const cam = runner.needs_frames() ? opt.camera : nullptr;
  bool have_frame = false;
  int64_t newest_stamp = 0;
  const int64_t max_age = runner.frame_max_age_ns();
  for (;;) {
    deadline += period;
    const int64_t wake = host.sleep_until(deadline);
    stats->jitter.add(wake - deadline);
    if (wake - deadline >= period) {
      ++stats->missed;
      const int64_t behind = (wake - deadline) / period;
      stats->skipped += static_cast<uint64_t>(behind);
      deadline += behind * period;  // never run stale periods back to back
    }
    ++result->ticks;
    if (host.estop_requested() && !stopping) {
      stopping = true;
      br.estop(wake);
    }
    if (wake >= stop_at && !deactivating && !stopping) {
      deactivating = true;
      br.deactivate(wake);
    }
    br.read(wake);
    if (br.state() == bridge::State::kActive && decoder.complete()) {
      if (!have_cmd || active_ticks % static_cast<uint64_t>(every) == 0) {
        const int64_t t_step = host.now_ns();
        // The bridge enabled only with a usable sample and damps when it goes bad or stale.
        const int16_t* body = br.body().has_sample() ? br.body().latest().value.data() : nullptr;
        FrameInput frame;
        if (cam != nullptr) {
          camera::Frame f;
          const camera::ReadResult r = cam->read(&f);
          if (r == camera::ReadResult::kFrame) {
            have_frame = true;
            newest_stamp = f.stamp_ns;
            frame.rgb = f.data;
            ++result->camera_frames;
          } else if (r == camera::ReadResult::kError && result->camera_errors++ == 0) {
            std::fprintf(opt.diag, "dodont-run: camera: %s\n", cam->last_error());
          }
          // Drivers may stamp a frame's end ahead of its delivery (vivid: by up to 0.9 of a
          // frame period); a stamp further ahead than the max age is another clock's: stale.
          const int64_t age = t_step - newest_stamp;
          frame.age_ns =
              !have_frame ? INT64_MAX : (age >= 0 ? age : (age >= -max_age ? 0 : INT64_MAX));
          if (opt.frame_log != nullptr) opt.frame_log->write(runner.counters().steps, frame);
        }
        runner.step(decoder.latest(), body, cam != nullptr ? &frame : nullptr, cmd.data());
        stats->step.add(host.now_ns() - t_step);
        have_cmd = true;
        ++result->steps;
        DecisionRecord d;
        while (runner.pop_decision(&d)) print_decision(opt.diag, runner, d, host.wall_ns());
      } else if (runner.has_servo()) {
        runner.servo_tick(decoder.latest(), cmd.data());  // servo torques every bridge period
      }
      ++active_ticks;
      br.set_setpoints_raw(std::span<const mit::CommandRaw>(cmd.data(), n), wake);
    }
    br.write(wake);
    stats->compute.add(host.now_ns() - wake);
    bridge::Event e;
    while (br.pop_event(&e)) {
      br.format_event(e, line, sizeof line);
      std::fprintf(opt.diag, "dodont-run: bridge: %s\n", line);
    }
    if (host.stats_requested()) stats->print(opt.diag, "dodont-run: loop");
    const bridge::State st = br.state();
    if (st == bridge::State::kEstop) break;
    if (st == bridge::State::kFault) {
      rc = 1;
      break;
    }
    if (st == bridge::State::kInactive && (deactivating || result->steps == 0)) {
      if (!deactivating) rc = 1;  // the enable sequence failed (the event says why)
      break;
    }
  }
  if (cam != nullptr) cam->deactivate();
  result->final_state = br.state();
  result->bridge = br.counters();
  result->feedback = decoder.counters();
  result->body = br.body().counters();
  return rc;
}

}  // namespace dodont::runner
