// Replay of a candump -l feedback log through the runner (no bus, log time as the clock).
#include "runner/replay.h"

#include <algorithm>
#include <ctime>
#include <fstream>

namespace dodont::runner {

bool read_replay_log(const std::string& path, ReplayLog* log, std::FILE* diag, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot open";
    return false;
  }
  std::string line, why;
  uint64_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    can::CandumpRecord rec;
    const can::ParseResult r = can::parse_candump_line(line, &rec, &why);
    if (r == can::ParseResult::kRecord) {
      log->records.push_back(rec);
    } else if (r == can::ParseResult::kError) {
      if (++log->bad_lines <= 10 && diag != nullptr) {
        std::fprintf(diag, "%s:%llu: %s (line skipped)\n", path.c_str(),
                     static_cast<unsigned long long>(n), why.c_str());
      }
    }
  }
  return true;
}

can::CanFrame command_frame(const profile::MotorProfile& m, const mit::CommandRaw& c) {
  can::CanFrame f;
  f.id = m.can_id;
  f.len = mit::kCommandLen;
  mit::pack_command(c, f.data);
  return f;
}

void print_decision(std::FILE* out, const Runner& r, const DecisionRecord& d, int64_t t_ns) {
  std::fprintf(out,
               "runner: step %llu t %lld.%06lld: safety mean %d (trip < %d, recover >= %d) -> %s\n",
               static_cast<unsigned long long>(d.step), static_cast<long long>(t_ns / 1000000000),
               static_cast<long long>((t_ns % 1000000000) / 1000), d.mean_q,
               r.monitor().config().trip_q, r.monitor().config().recover_q,
               d.what == Decision::kTrip
                   ? "fallback"
                   : (d.what == Decision::kStale ? "fallback (camera frame stale)" : "normal"));
}

namespace {
int64_t mono_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
}
}  // namespace

namespace {

// Everything about the inputs that can be refused, before anything is written: the frame log,
// the interfaces (learnt from the log when --can is not given), the body-state node, and the
// log's continuity.
bool check_replay_inputs(const Runner& runner, const profile::RobotProfile& profile,
                         const ReplayLog& log, const FrameLog* frames,
                         std::vector<std::string>* ifaces, std::string* error) {
  if (runner.needs_frames()) {
    if (frames == nullptr) {
      *error = "the model scores safety from camera frames: replay needs the run's frame log";
      return false;
    }
    if (frames->width != runner.frame_width() || frames->height != runner.frame_height()) {
      *error = "the frame log holds " + std::to_string(frames->width) + "x" +
               std::to_string(frames->height) + " frames, the instruction graph takes " +
               std::to_string(runner.frame_width()) + "x" + std::to_string(runner.frame_height());
      return false;
    }
  }
  const bool learn = ifaces->empty();
  if (!learn && static_cast<int>(ifaces->size()) != profile.bus_count) {
    *error = "--can lists " + std::to_string(ifaces->size()) + " interfaces, profile '" +
             profile.name + "' has " + std::to_string(profile.bus_count) + " buses";
    return false;
  }
  if (learn) {
    for (const auto& rec : log.records) {
      bool seen = false;
      for (const auto& n : *ifaces) seen = seen || n == rec.iface;
      if (!seen) ifaces->emplace_back(rec.iface);
    }
    if (static_cast<int>(ifaces->size()) > profile.bus_count) {
      *error = "log uses " + std::to_string(ifaces->size()) + " interfaces, profile '" +
               profile.name + "' has " + std::to_string(profile.bus_count) +
               " buses (name them with --can)";
      return false;
    }
  }
  if (log.records.empty()) {
    *error = "replay log holds no frames";
    return false;
  }
  if (runner.needs_body() && !profile.body.present) {
    *error = "the policy observes the body state but profile '" + profile.name +
             "' has no body_state node";
    return false;
  }
  // A log is one continuous run: frames at least every bus_lost_us (a live bridge faults on a
  // longer silence); a received frame's kernel stamp may precede a sent frame logged just before
  // it, by less than that. A larger jump either way is refused before anything is written, so a
  // damaged timestamp cannot make the replay tick through days.
  for (size_t k = 1; k < log.records.size(); ++k) {
    const int64_t gap = log.records[k].wall_ns - log.records[k - 1].wall_ns;
    if (gap < -profile.timing.bus_lost_ns || gap > profile.timing.bus_lost_ns) {
      char buf[160];
      std::snprintf(buf, sizeof buf,
                    "replay log: record %zu is %.6f s after the one before (more than %.3f s "
                    "either way, the profile's bus_lost_us): not one continuous run",
                    k + 1, static_cast<double>(gap) * 1e-9,
                    static_cast<double>(profile.timing.bus_lost_ns) * 1e-9);
      *error = buf;
      return false;
    }
  }
  return true;
}

// One control tick of the replay at log time t, as the live loop's: wait for complete feedback,
// damp on a body-state fault, else a runner step (or, in servo mode, a servo tick between steps),
// then the commands to the log.
struct ReplayTicker {
  Runner& runner;
  const profile::RobotProfile& profile;
  const std::vector<std::string>& ifaces;
  can::CandumpWriter* out;
  std::FILE* diag;
  LoopStats* stats;
  const FrameLog* frames;
  ReplayResult* result;
  FeedbackDecoder decoder;
  body_state::Receiver body;
  std::array<mit::CommandRaw, profile::kMaxMotors> cmd{};
  int64_t every = 1;  // runner steps every `every` ticks (servo mode: ticks are profile periods)
  int64_t ready_ticks = 0;
  bool damped = false;

  void write_commands(int64_t t) {
    for (int i = 0; i < profile.motor_count; ++i) {
      const profile::MotorProfile& m = profile.motors[static_cast<size_t>(i)];
      out->write(command_frame(m, cmd[static_cast<size_t>(i)]), t, ifaces[m.bus].c_str());
      ++result->frames_out;
    }
  }

  void damp(int64_t t) {
    for (int i = 0; i < profile.motor_count; ++i) {
      const profile::MotorProfile& m = profile.motors[static_cast<size_t>(i)];
      out->write(command_frame(m, runner.damping(i, decoder.latest()[i])), t,
                 ifaces[m.bus].c_str());
      ++result->frames_out;
    }
    ++result->body_damped;
  }

  // false: no commands this tick (the frame log has ended).
  bool step() {
    const int64_t t0 = mono_now();
    if (ready_ticks++ % every != 0) {
      runner.servo_tick(decoder.latest(), cmd.data());
      if (stats != nullptr) stats->compute.add(mono_now() - t0);
      return true;
    }
    const size_t k = static_cast<size_t>(result->steps);
    if (runner.needs_frames() && k >= frames->steps.size()) {
      // The recording ends here: without the camera's input the decisions are unknown.
      if (result->after_frames++ == 0) {
        std::fprintf(diag, "replay: the frame log ends at step %zu: no further steps\n", k);
      }
      return false;
    }
    const FrameInput fin = runner.needs_frames() ? frames->input(k) : FrameInput{};
    runner.step(decoder.latest(), runner.needs_body() ? body.latest().value.data() : nullptr,
                runner.needs_frames() ? &fin : nullptr, cmd.data());
    if (stats != nullptr) stats->compute.add(mono_now() - t0);
    ++result->steps;
    return true;
  }

  void tick(int64_t t) {
    ++result->ticks;
    const bool need_body = runner.needs_body();
    if (!decoder.complete() || (need_body && !body.has_sample())) {
      ++result->waiting;
      return;
    }
    if (need_body && !damped && body.health(t) != body_state::Fault::kNone) {
      damped = true;
      result->body_fault = body.health(t);
      std::fprintf(diag, "replay: t %lld.%06lld: body state %s -> damping\n",
                   static_cast<long long>(t / 1000000000),
                   static_cast<long long>((t % 1000000000) / 1000),
                   body_state::fault_name(result->body_fault));
    }
    if (damped) {
      damp(t);
      return;
    }
    if (!step()) return;
    DecisionRecord d;
    while (runner.pop_decision(&d)) print_decision(diag, runner, d, t);
    write_commands(t);
  }
};

}  // namespace

bool run_replay(Runner& runner, const profile::RobotProfile& profile, const ReplayLog& log,
                std::vector<std::string> ifaces, can::CandumpWriter* out, std::FILE* diag,
                LoopStats* stats, ReplayResult* result, std::string* error,
                const FrameLog* frames) {
  *result = {};
  if (!check_replay_inputs(runner, profile, log, frames, &ifaces, error)) return false;
  ReplayTicker ticker{runner, profile, ifaces, out, diag, stats, frames, result, {}, {}};
  ticker.decoder.configure(profile);
  if (profile.body.present) {
    ticker.body.configure(profile.body.layout, profile.body.max_delta_counter,
                          profile.body.timeout_ns);
  }
  // Servo action mode: ticks every profile period, the runner steps every `every` of them and the
  // servos command the periods in between, as in the live loop.
  const bool servo = runner.has_servo();
  const int64_t period = servo ? profile.timing.period_ns : runner.period_ns();
  ticker.every = servo ? std::max<int64_t>(1, runner.period_ns() / period) : 1;

  int64_t next = log.records.front().wall_ns + period;
  for (const auto& rec : log.records) {
    while (rec.wall_ns > next) {
      ticker.tick(next);
      next += period;
    }
    int bus = -1;
    for (size_t b = 0; b < ifaces.size(); ++b) {
      if (ifaces[b] == rec.iface) bus = static_cast<int>(b);
    }
    if (bus < 0) {
      ++result->foreign_iface;
      continue;
    }
    if (profile.body.present && bus == profile.body.bus) {
      ticker.body.handle(rec.frame, rec.wall_ns);  // refused frames latch a fault (counted)
    }
    ticker.decoder.handle(bus, rec.frame);
  }
  ticker.tick(next);  // the replies after the last tick
  result->feedback = ticker.decoder.counters();
  result->body = ticker.body.counters();
  return true;
}

}  // namespace dodont::runner
