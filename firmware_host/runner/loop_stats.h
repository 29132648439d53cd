// Control-loop statistics: wake-up jitter against the absolute deadline, compute time per step and
// missed deadlines, in fixed histograms (no allocation), printable at any time (SIGUSR1) and at
// exit.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>

namespace dodont::runner {

// Durations in microsecond bins up to kBins - 1 us; longer ones land in the last bin.
class DurationHistogram {
 public:
  static constexpr int kBins = 20000;

  void add(int64_t ns) {
    if (ns < 0) ns = 0;
    const int64_t us = ns / 1000;
    ++bins_[static_cast<size_t>(us >= kBins ? kBins - 1 : us)];
    ++count_;
    sum_ns_ += ns;
    if (ns > max_ns_) max_ns_ = ns;
    if (count_ == 1 || ns < min_ns_) min_ns_ = ns;
  }
  uint64_t count() const { return count_; }
  int64_t max_ns() const { return max_ns_; }
  int64_t min_ns() const { return min_ns_; }
  int64_t mean_ns() const { return count_ == 0 ? 0 : sum_ns_ / static_cast<int64_t>(count_); }
  // Upper edge (us) of the bin holding the q-th quantile (q in per mille, e.g. 990).
  int64_t quantile_us(int per_mille) const {
    if (count_ == 0) return 0;
    const uint64_t want = (count_ * static_cast<uint64_t>(per_mille) + 999) / 1000;
    uint64_t seen = 0;
    for (int b = 0; b < kBins; ++b) {
      seen += bins_[static_cast<size_t>(b)];
      if (seen >= want) return b + 1;
    }
    return kBins;
  }

 private:
  std::array<uint32_t, kBins> bins_{};
  uint64_t count_ = 0;
  int64_t sum_ns_ = 0, max_ns_ = 0, min_ns_ = 0;
};

struct LoopStats {
  DurationHistogram jitter;   // wake-up time minus the absolute deadline
  DurationHistogram compute;  // feedback read to commands written (one loop tick)
  DurationHistogram step;     // Runner::step alone (live ticks that stepped the runner)
  uint64_t missed = 0;        // steps that started a full period or more after their deadline
  uint64_t skipped = 0;       // periods dropped to catch up after a miss

  void print(std::FILE* out, const char* what) const {
    std::fprintf(
        out,
        "%s: steps %llu | compute us mean %.1f p99 %lld max %.1f | jitter us mean %.1f "
        "p99 %lld max %.1f | missed %llu skipped %llu",
        what, static_cast<unsigned long long>(compute.count()),
        static_cast<double>(compute.mean_ns()) / 1e3,
        static_cast<long long>(compute.quantile_us(990)),
        static_cast<double>(compute.max_ns()) / 1e3, static_cast<double>(jitter.mean_ns()) / 1e3,
        static_cast<long long>(jitter.quantile_us(990)), static_cast<double>(jitter.max_ns()) / 1e3,
        static_cast<unsigned long long>(missed), static_cast<unsigned long long>(skipped));
    if (step.count() > 0) {
      std::fprintf(out, " | runner step us mean %.1f p99 %lld max %.1f",
                   static_cast<double>(step.mean_ns()) / 1e3,
                   static_cast<long long>(step.quantile_us(990)),
                   static_cast<double>(step.max_ns()) / 1e3);
    }
    std::fprintf(out, "\n");
  }
};

}  // namespace dodont::runner
