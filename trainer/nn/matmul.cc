// The persistent worker thread behind matmul_add's two-way split.
#include "nn/matmul.h"

#include <pthread.h>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace dodont::nn {
namespace {

// One job slot: the caller publishes (fn, ctx) and bumps `posted`; the worker runs it and copies
// `posted` into `finished`. std::atomic wait/notify sleep on a futex after a short spin, so an idle
// worker costs nothing.
struct Worker {
  pthread_t thread{};
  bool started = false;
  void (*fn)(void*, int) = nullptr;
  void* ctx = nullptr;
  std::atomic<uint32_t> posted{0};
  std::atomic<uint32_t> finished{0};
  std::atomic<bool> stop{false};

  void loop() {
    uint32_t seen = 0;
    for (;;) {
      posted.wait(seen, std::memory_order_acquire);
      if (stop.load(std::memory_order_acquire)) return;
      seen = posted.load(std::memory_order_acquire);
      fn(ctx, 1);
      finished.store(seen, std::memory_order_release);
      finished.notify_one();
    }
  }
  ~Worker() {
    if (started) {
      stop.store(true, std::memory_order_release);
      posted.fetch_add(1, std::memory_order_release);
      posted.notify_one();
      pthread_join(thread, nullptr);
    }
  }
};

Worker g_worker;
constexpr size_t kWorkerStackBytes = size_t{16} << 20;
int g_threads = 1;
// Written by the driving thread only, around a posted job (the post and the wait order it with
// the worker's reads).
bool g_in_pair = false;

}  // namespace

void set_num_threads(int threads) {
  if (threads != 1 && threads != 2) {
    std::fprintf(stderr, "nn::set_num_threads: %d threads requested, only 1 or 2 are supported\n",
                 threads);
    std::abort();
  }
  if (threads == 2 && !g_worker.started) {
    // Eigen packs up to 2 x 4 MiB of GEMM blocks on the stack (CMakeLists.txt): give the worker
    // room for that whatever the default thread stack size is.
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    pthread_attr_setstacksize(&attr, kWorkerStackBytes);
    const int rc = pthread_create(
        &g_worker.thread, &attr,
        [](void*) -> void* {
          g_worker.loop();
          return nullptr;
        },
        nullptr);
    pthread_attr_destroy(&attr);
    if (rc != 0) {
      std::fprintf(stderr, "nn::set_num_threads: cannot start the worker thread: %s\n",
                   std::strerror(rc));
      std::abort();
    }
    g_worker.started = true;
  }
  g_threads = threads;
}

int num_threads() {
  return g_threads;
}

namespace detail {

void run_split(void (*fn)(void* ctx, int half), void* ctx) {
  g_worker.fn = fn;
  g_worker.ctx = ctx;
  const uint32_t job = g_worker.posted.fetch_add(1, std::memory_order_release) + 1;
  g_worker.posted.notify_one();
  fn(ctx, 0);
  for (uint32_t done = g_worker.finished.load(std::memory_order_acquire); done != job;
       done = g_worker.finished.load(std::memory_order_acquire)) {
    g_worker.finished.wait(done, std::memory_order_acquire);
  }
}

bool in_pair() {
  return g_in_pair;
}

void run_pair_split(void (*fn)(void* ctx, int half), void* ctx) {
  g_in_pair = true;
  run_split(fn, ctx);
  g_in_pair = false;
}

}  // namespace detail
}  // namespace dodont::nn
