// The live loop's real clock: CLOCK_MONOTONIC, absolute clock_nanosleep deadlines, e-stop and
// statistics requests from flags that signal handlers set (dodont-run, dodont-bench-loop).
#pragma once

#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <string>

#include "runner/live.h"

namespace dodont::runner {

// Before the loop: lock all memory (no page faults in the loop) and/or run SCHED_FIFO at
// fifo_priority (0: keep the scheduler). False with "mlockall: ..." / "SCHED_FIFO: ...".
inline bool enter_realtime(bool lock_memory, int fifo_priority, std::string* error) {
  if (lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    *error = std::string("mlockall: ") + std::strerror(errno);
    return false;
  }
  if (fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      *error = std::string("SCHED_FIFO: ") + std::strerror(errno);
      return false;
    }
  }
  return true;
}

inline int64_t clock_now_ns(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return int64_t{ts.tv_sec} * 1000000000 + ts.tv_nsec;
}

// Sleeps until deadline_ns on CLOCK_MONOTONIC (absolute, so no drift); returns the wake time.
inline int64_t sleep_until_ns(int64_t deadline_ns) {
  const timespec ts{static_cast<time_t>(deadline_ns / 1000000000),
                    static_cast<long>(deadline_ns % 1000000000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
  return clock_now_ns(CLOCK_MONOTONIC);
}

class RealTimeHost : public LiveHost {
 public:
  // stop: nonzero requests the e-stop; stats: nonzero asks for one statistics line (cleared).
  RealTimeHost(volatile std::sig_atomic_t* stop, volatile std::sig_atomic_t* stats)
      : stop_(stop), stats_(stats) {}
  int64_t now_ns() override { return clock_now_ns(CLOCK_MONOTONIC); }
  int64_t sleep_until(int64_t deadline_ns) override { return sleep_until_ns(deadline_ns); }
  bool estop_requested() override { return stop_ != nullptr && *stop_ != 0; }
  bool stats_requested() override {
    if (stats_ == nullptr || *stats_ == 0) return false;
    *stats_ = 0;
    return true;
  }
  int64_t wall_ns() override { return clock_now_ns(CLOCK_REALTIME); }

 private:
  volatile std::sig_atomic_t* stop_;
  volatile std::sig_atomic_t* stats_;
};

}  // namespace dodont::runner
