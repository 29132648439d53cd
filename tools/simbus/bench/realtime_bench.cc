// Real-time figures of the simulated bus outside lockstep: physics step time (against raw mj_step
// on the same model, measured in the same run), the real-time factor the clock-driven loop holds,
// how late physics steps run, and the reply latency a host sees. A benchmark program, not a test.
//
// Two threads over in-process buses guarded by one mutex (condition variable = the socket's
// wakeup): the simbus thread runs dodont-simbus's loop (service, then sleep until a frame arrives
// or the next physics step is due); the host thread sends one command per motor every profile
// period at absolute times, as dodont-bridge does, and timestamps each reply when it has it.
#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "can/inproc_bus.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"
#include "simbus.h"

namespace {

using namespace dodont;

int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::chrono::steady_clock::time_point as_time_point(int64_t ns) {
  return std::chrono::steady_clock::time_point(std::chrono::nanoseconds(ns));
}

struct Samples {
  std::vector<int64_t> v;
  double percentile_us(double p) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const size_t k =
        std::min(v.size() - 1, static_cast<size_t>(p / 100.0 * static_cast<double>(v.size())));
    return 1e-3 * static_cast<double>(v[k]);
  }
  double mean_us() const {
    if (v.empty()) return 0;
    double s = 0;
    for (int64_t x : v) s += static_cast<double>(x);
    return 1e-3 * s / static_cast<double>(v.size());
  }
};

// One mutex for every port of every bus; each send wakes the other thread.
struct Wire {
  std::mutex mu;
  std::condition_variable cv;
};

class LockedPort final : public can::CanTransport {
 public:
  LockedPort(can::InprocPort* inner, Wire* wire) : inner_(inner), wire_(wire) {}
  can::SendResult send(const can::CanFrame& f) override {
    can::SendResult r;
    {
      std::lock_guard<std::mutex> lock(wire_->mu);
      r = inner_->send(f);
    }
    wire_->cv.notify_all();
    return r;
  }
  can::ReceiveResult receive(can::CanFrame* out, can::ErrorFrameInfo* info, int64_t) override {
    std::lock_guard<std::mutex> lock(wire_->mu);
    return inner_->receive(out, info, 0);
  }
  const char* name() const override { return inner_->name(); }
  const char* last_error() const override { return inner_->last_error(); }
  const can::TransportCounters& counters() const override { return inner_->counters(); }
  size_t pending_locked() const { return inner_->pending(); }  // caller holds wire->mu

 private:
  can::InprocPort* inner_;
  Wire* wire_;
};

// Timer slack 1 us (dodont-simbus sets the same; the default 50 us delays every timed wakeup) and,
// when asked and permitted, SCHED_FIFO as a robot host would run its bus threads.
bool g_fifo = false;
void realtime_thread_setup() {
  prctl(PR_SET_TIMERSLACK, 1000UL, 0, 0, 0);
  if (g_fifo) {
    sched_param sp{};
    sp.sched_priority = 50;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "dodont_simbus_bench: SCHED_FIFO not permitted, running SCHED_OTHER\n");
      g_fifo = false;
    }
  }
}

// The peer: raw mj_step from the simbus's final state (same model, pose and contacts; the last
// applied joint torques held), in the same process once the bus threads have stopped.
void raw_mj_step(const mjModel* m, const mjData* from, int steps, Samples* out) {
  mjData* d = mj_makeData(m);
  mj_copyData(d, m, from);
  out->v.reserve(static_cast<size_t>(steps));
  for (int k = 0; k < steps; ++k) {
    const int64_t t0 = mono_ns();
    mj_step(m, d);
    out->v.push_back(mono_ns() - t0);
  }
  mj_deleteData(d);
}

void run(const std::string& robot, const std::string& profile_path, double seconds, double dt) {
  profile::RobotProfile prof;
  std::string error;
  if (!profile::load_profile(profile_path, &prof, &error)) {
    std::fprintf(stderr, "dodont_simbus_bench: %s\n", error.c_str());
    std::exit(1);
  }

  Wire wire;
  std::vector<std::unique_ptr<can::InprocBus>> buses;
  std::vector<std::unique_ptr<LockedPort>> host_ports, motor_ports;
  std::vector<can::CanTransport*> motors;
  for (int b = 0; b < prof.bus_count; ++b) {
    buses.push_back(std::make_unique<can::InprocBus>("inproc" + std::to_string(b)));
    host_ports.push_back(std::make_unique<LockedPort>(buses.back()->add_port("host", 1024), &wire));
    motor_ports.push_back(
        std::make_unique<LockedPort>(buses.back()->add_port("simbus", 1024), &wire));
    motors.push_back(motor_ports.back().get());
  }
  simbus::SimOptions so;
  so.physics_dt_s = dt;
  simbus::SimBus sim;
  if (!sim.configure(robot, prof, motors, so, {}, &error)) {
    std::fprintf(stderr, "dodont_simbus_bench: %s\n", error.c_str());
    std::exit(1);
  }
  const int n = prof.motor_count;
  const int64_t period = prof.timing.period_ns;
  const int64_t t_start = mono_ns();
  const int64_t t_end = t_start + static_cast<int64_t>(seconds * 1e9);
  sim.start(t_start);
  std::atomic<bool> stop{false};
  Samples lateness, latency, host_jitter;
  lateness.v.reserve(static_cast<size_t>(seconds / dt) + 16);
  latency.v.reserve(static_cast<size_t>(seconds * 1e9 / static_cast<double>(period)) * n + 16);
  host_jitter.v.reserve(static_cast<size_t>(seconds * 1e9 / static_cast<double>(period)) + 16);
  uint64_t missing_replies = 0, sent = 0;

  std::thread simbus_thread([&] {
    realtime_thread_setup();
    for (;;) {
      const int64_t now = mono_ns();
      if (now >= t_end + 20000000 || stop.load()) break;
      sim.service(now);
      const int64_t deadline = std::min(sim.next_deadline_ns(), now + 10000000);
      std::unique_lock<std::mutex> lock(wire.mu);
      const bool frame = wire.cv.wait_until(lock, as_time_point(deadline), [&] {
        for (const auto& p : motor_ports) {
          if (p->pending_locked() > 0) return true;
        }
        return stop.load();
      });
      lock.unlock();
      if (!frame) lateness.v.push_back(std::max<int64_t>(0, mono_ns() - deadline));
    }
  });

  // Host: enter motor mode, then one command per motor per period (hold the joint-limit centre
  // with the profile's default gains: the physics has contacts and moving joints).
  std::vector<uint8_t> cmd(static_cast<size_t>(n) * 8);
  for (int i = 0; i < n; ++i) {
    const profile::MotorProfile& mp = prof.motors[i];
    mit::Command c;
    c.p = static_cast<float>(mp.direction) *
          (0.5f * (mp.position_min_rad + mp.position_max_rad) - mp.offset_rad);
    c.kp = mp.default_kp;
    c.kd = mp.default_kd;
    mit::pack_command(mp.ranges, c, &cmd[static_cast<size_t>(i) * 8]);
  }
  std::vector<int64_t> sent_at(static_cast<size_t>(n), 0);
  std::vector<char> answered(static_cast<size_t>(n), 0);
  const auto send_all = [&](bool enter) {
    for (int i = 0; i < n; ++i) {
      can::CanFrame f;
      f.id = prof.motors[i].can_id;
      f.len = 8;
      if (enter) {
        for (int k = 0; k < 7; ++k) f.data[k] = 0xFF;
        f.data[7] = 0xFC;
      } else {
        std::copy_n(&cmd[static_cast<size_t>(i) * 8], 8, f.data);
      }
      sent_at[static_cast<size_t>(i)] = mono_ns();
      answered[static_cast<size_t>(i)] = 0;
      host_ports[prof.motors[i].bus]->send(f);
      if (!enter) ++sent;
    }
  };
  const auto collect = [&](int64_t until, bool record) {
    int got = 0;
    for (;;) {
      for (int b = 0; b < prof.bus_count; ++b) {
        can::CanFrame f;
        can::ErrorFrameInfo info;
        while (host_ports[b]->receive(&f, &info, 0) == can::ReceiveResult::kFrame) {
          const int64_t t = mono_ns();
          for (int i = 0; i < n; ++i) {
            if (prof.motors[i].bus == b && prof.motors[i].can_id == f.data[0] &&
                !answered[static_cast<size_t>(i)]) {
              answered[static_cast<size_t>(i)] = 1;
              ++got;
              if (record) latency.v.push_back(t - sent_at[static_cast<size_t>(i)]);
            }
          }
        }
      }
      if (got == n) return got;
      std::unique_lock<std::mutex> lock(wire.mu);
      const bool any = wire.cv.wait_until(lock, as_time_point(until), [&] {
        for (const auto& p : host_ports) {
          if (p->pending_locked() > 0) return true;
        }
        return false;
      });
      if (!any) return got;
    }
  };
  realtime_thread_setup();
  int64_t next = t_start + period;
  send_all(true);
  collect(next, false);
  while (next < t_end) {
    timespec ts{static_cast<time_t>(next / 1000000000), static_cast<long>(next % 1000000000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    host_jitter.v.push_back(mono_ns() - next);
    send_all(false);
    missing_replies += static_cast<uint64_t>(n - collect(sent_at.back() + period, true));
    next += period;
  }
  stop.store(true);
  wire.cv.notify_all();
  simbus_thread.join();
  const int64_t wall = mono_ns() - t_start;
  Samples raw;
  raw_mj_step(sim.model(), sim.data(), 2000, &raw);

  const simbus::SimCounters& c = sim.counters();
  const double step_us = 1e-3 * static_cast<double>(c.physics_ns) /
                         static_cast<double>(std::max<uint64_t>(1, c.physics_steps));
  std::printf("%s: %.1f s real time, physics %.0f us, %d motors on %d bus(es) every %.1f ms, %s\n",
              robot.c_str(), seconds, dt * 1e6, n, prof.bus_count,
              1e-6 * static_cast<double>(period), g_fifo ? "SCHED_FIFO 50" : "SCHED_OTHER");
  std::printf(
      "  raw mj_step (final state, 2000):    mean %6.1f us  p50 %6.1f  p99 %6.1f  max %7.1f "
      "-> %.0fx real time\n",
      raw.mean_us(), raw.percentile_us(50), raw.percentile_us(99), raw.percentile_us(100),
      dt * 1e6 / raw.mean_us());
  std::printf(
      "  simbus physics step (+firmware):   mean %6.1f us                        max %7.1f "
      "-> %.0fx real time\n",
      step_us, 1e-3 * static_cast<double>(c.physics_max_ns), dt * 1e6 / step_us);
  std::printf(
      "  real-time factor: %.3f s simulated / %.3f s wall = %.4f; %llu physics steps, "
      "%llu skipped (> 50 ms behind)\n",
      sim.sim_time_s(), 1e-9 * static_cast<double>(wall),
      sim.sim_time_s() / (1e-9 * static_cast<double>(wall)),
      static_cast<unsigned long long>(c.physics_steps),
      static_cast<unsigned long long>(c.late_steps));
  std::printf(
      "  physics wake lateness:             mean %6.1f us  p50 %6.1f  p99 %6.1f  max %7.1f\n",
      lateness.mean_us(), lateness.percentile_us(50), lateness.percentile_us(99),
      lateness.percentile_us(100));
  std::printf(
      "  reply latency (host send->reply):  mean %6.1f us  p50 %6.1f  p99 %6.1f  max %7.1f"
      "  (%zu replies, %llu not within a period of %llu frames)\n",
      latency.mean_us(), latency.percentile_us(50), latency.percentile_us(99),
      latency.percentile_us(100), latency.v.size(),
      static_cast<unsigned long long>(missing_replies), static_cast<unsigned long long>(sent));
  std::printf(
      "  host period wake lateness:         mean %6.1f us  p50 %6.1f  p99 %6.1f  max %7.1f\n",
      host_jitter.mean_us(), host_jitter.percentile_us(50), host_jitter.percentile_us(99),
      host_jitter.percentile_us(100));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help") {
    std::printf(
        "usage: dodont_simbus_bench PROFILES_DIR [SECONDS=5] [PHYSICS_US=500]\n"
        "  runs cheetah and quadruped in real time (PROFILES_DIR/{cheetah,quadruped}.json)\n");
    return argc < 2 ? 1 : 0;
  }
  const std::string dir = argv[1];
  const double seconds = argc > 2 ? std::atof(argv[2]) : 5.0;
  const double dt = (argc > 3 ? std::atof(argv[3]) : 500.0) * 1e-6;
  g_fifo = argc > 4 && std::string(argv[4]) == "fifo";
  if (!(seconds > 0 && seconds <= 600) || !(dt >= 1e-5 && dt <= 0.01)) {
    std::fprintf(stderr, "dodont_simbus_bench: SECONDS in (0, 600], PHYSICS_US in [10, 10000]\n");
    return 1;
  }
  const bool fifo = g_fifo;
  for (const char* robot : {"cheetah", "quadruped"}) {
    g_fifo = fifo;
    run(robot, dir + "/" + robot + ".json", seconds, dt);
  }
  return 0;
}
