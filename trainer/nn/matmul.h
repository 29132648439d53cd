// Matrix products of the NN library: Eigen's sequential GEMM, optionally split in two halves run on
// the caller's thread and one persistent worker thread.
//
// Why not Eigen's OpenMP path: it allocates its packing blocks on the heap on every product, and
// idle OpenMP threads spin on the core the other developer's hyperthread shares. The sequential
// path packs into stack blocks (EIGEN_STACK_ALLOCATION_LIMIT is raised for this library), so a
// steady-state training step allocates nothing.
#pragma once

#include <algorithm>

#include "nn/tensor.h"

namespace dodont::nn {

// 1 (default) or 2 threads for large products. The worker starts on the first call with 2.
// Not thread-safe: one training loop per process drives the NN library.
void set_num_threads(int threads);
int num_threads();

// Products with fewer multiply-adds than this run on one thread. A chosen value, not yet tuned
// (the shared machine was too loaded to time the hand-off): a futex wake-up costs ~10 us, a
// 128 x 128 x 128 product ~40 us at 100 GFLOP/s.
inline constexpr double kParallelMinMacs = 128.0 * 128.0 * 128.0;

namespace detail {
// Runs fn(ctx, 1) on the worker and fn(ctx, 0) on the caller, returns when both are done.
void run_split(void (*fn)(void* ctx, int half), void* ctx);
// Split point of n columns/rows: a multiple of 16 (Eigen's micro-kernel width) near n / 2.
inline Index split_point(Index n) {
  return std::min(n, ((n / 2 + 15) / 16) * 16);
}
// True while run_pair's two tasks run: products inside them stay on their own thread.
bool in_pair();
// run_split with in_pair() true for its duration.
void run_pair_split(void (*fn)(void* ctx, int half), void* ctx);
}  // namespace detail

// Runs two independent tasks: f0 on the caller and f1 on the worker with 2 threads, f0 then f1
// with 1 (and when nested). Each task's products run on one thread, so the results are the same
// bytes on 1 and 2 threads. f0 and f1 must not touch the same data or random stream.
template <typename F0, typename F1>
void run_pair(F0&& f0, F1&& f1) {
  if (num_threads() < 2 || detail::in_pair()) {
    f0();
    f1();
    return;
  }
  struct Ctx {
    F0& f0;
    F1& f1;
  } ctx{f0, f1};
  detail::run_pair_split(
      [](void* p, int half) {
        Ctx& c = *static_cast<Ctx*>(p);
        if (half == 0) {
          c.f0();
        } else {
          c.f1();
        }
      },
      &ctx);
}

// dst += a * b, where a and b are Eigen expressions of direct-access matrices (plain, Map, block or
// transpose). dst must not alias a or b.
template <typename Dst, typename A, typename B>
void matmul_add(Dst&& dst, const A& a, const B& b) {
  const Index m = dst.rows(), n = dst.cols(), k = a.cols();
  if (num_threads() < 2 || detail::in_pair() ||
      static_cast<double>(m) * static_cast<double>(n) * static_cast<double>(k) < kParallelMinMacs) {
    dst.noalias() += a * b;
    return;
  }
  // Split the larger side of dst, so each half keeps a full-width GEMM.
  struct Ctx {
    Dst& dst;
    const A& a;
    const B& b;
    Index split;
    bool by_cols;
  } ctx{dst, a, b, 0, n >= m};
  ctx.split = detail::split_point(ctx.by_cols ? n : m);
  detail::run_split(
      [](void* p, int half) {
        Ctx& c = *static_cast<Ctx*>(p);
        if (c.by_cols) {
          const Index n_all = c.dst.cols();
          if (half == 0) {
            c.dst.leftCols(c.split).noalias() += c.a * c.b.leftCols(c.split);
          } else if (n_all > c.split) {
            c.dst.rightCols(n_all - c.split).noalias() += c.a * c.b.rightCols(n_all - c.split);
          }
        } else {
          const Index m_all = c.dst.rows();
          if (half == 0) {
            c.dst.topRows(c.split).noalias() += c.a.topRows(c.split) * c.b;
          } else if (m_all > c.split) {
            c.dst.bottomRows(m_all - c.split).noalias() += c.a.bottomRows(m_all - c.split) * c.b;
          }
        }
      },
      &ctx);
}

}  // namespace dodont::nn
