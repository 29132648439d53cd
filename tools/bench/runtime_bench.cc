// dodont-bench-runtime: batch-1, one-core, warm-cache latency of our runtime (every kernel set this
// CPU runs, on model files made by the writer, through graph_run) against Eigen fp32 and XNNPACK
// fp32/qs8, for the policy MLPs and the CNN scorer. Prints medians, speed-ups and MACs per cycle,
// and the policy step of mixed-precision (16x8 + 16x16) models against all-16x8: synthetic ones,
// or with --checkpoint/--calib a trained policy exported both ways in the same run (a trained
// instruction network: its integer forward against the peers of its shape).
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bench_models.h"
#include "dodont/file_io.h"
#include "dodont/runtime.h"
#include "export/export.h"
#include "peer.h"

namespace dodont::bench {
namespace {

// No performance counters on the development VMs: cycles are wall time times the effective core
// clock measured there (docs/facts/performance.md §1), not the 2.096 GHz TSC.
constexpr double kCoreGhz = 3.16;

double g_seconds = 1.0;  // measuring time per row

// Median of single-call wall times after a warm-up, at least 15 calls and about g_seconds.
double median_us(const std::function<void()>& f) {
  using clock = std::chrono::steady_clock;
  for (int i = 0; i < 5; ++i) f();
  std::vector<double> t;
  const auto start = clock::now();
  while (t.size() < 15 ||
         (std::chrono::duration<double>(clock::now() - start).count() < g_seconds &&
          t.size() < 200000)) {
    const auto t0 = clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::micro>(clock::now() - t0).count());
  }
  std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
  return t[t.size() / 2];
}

struct Row {
  std::string name;
  double us;
  bool ours;
};

// A loaded model with its arena, run through the public API; the kernel set is chosen by name.
class RuntimeNet {
 public:
  explicit RuntimeNet(std::vector<uint8_t> bytes, const char* graph)
      : storage_((bytes.size() + 7) / 8) {  // 64-byte aligned, as read_file_aligned gives hosts
    uint8_t* file = reinterpret_cast<uint8_t*>(storage_.data());
    std::memcpy(file, bytes.data(), bytes.size());
    Error err;
    if (model_load(file, bytes.size(), &model_, &err) != Status::kOk) {
      fail(err.message);
    }
    arena_.resize(model_.arena_bytes + 64);
    uint8_t* arena = arena_.data() + (64 - reinterpret_cast<uintptr_t>(arena_.data()) % 64) % 64;
    if (state_init(model_, arena, model_.arena_bytes, KernelChoice::kAuto, &state_, &err) !=
        Status::kOk) {
      fail(err.message);
    }
    graph_ = model_find_graph(model_, graph);
    if (graph_ == format::kNone) fail("graph not found");
  }
  // Selects kernel set `name` and proves it with the file's self-test vectors.
  void use(const char* name) {
    Error err;
    if (state_use_kernels(state_, name, &err) != Status::kOk) fail(err.message);
    if (model_selftest(model_, state_, &err) != Status::kOk) fail(err.message);
    const ValueView in = model_value(model_, model_graph(model_, graph_).inputs[0]);
    auto* x = static_cast<uint8_t*>(graph_input(model_, state_, graph_, 0));
    for (uint64_t i = 0; i < in.bytes; ++i) x[i] = static_cast<uint8_t>((i * 37 + 11) & 0x7F);
  }
  void run() { graph_run(model_, state_, graph_); }
  double time_op(uint32_t k) {
    return median_us([&] { graph_run_op(model_, state_, graph_, k); });
  }
  uint32_t op_count() const { return model_graph(model_, graph_).op_count; }
  std::string op_label(uint32_t k) const {
    const OpView o = model_op(model_, model_graph(model_, graph_).first_op + k);
    const ValueView in = model_value(model_, o.inputs[0]), out = model_value(model_, o.output);
    char buf[96];
    std::snprintf(buf, sizeof buf, "%-15s %ux%ux%u -> %ux%ux%u", format::op_name(o.op), in.dims[0],
                  in.dims[1], in.dims[2], out.dims[0], out.dims[1], out.dims[2]);
    return buf;
  }

 private:
  [[noreturn]] static void fail(const char* what) {
    std::fprintf(stderr, "dodont-bench-runtime: %s\n", what);
    std::exit(1);
  }
  FileStorage storage_;
  std::vector<uint8_t> arena_;
  Model model_{};
  State state_{};
  uint32_t graph_ = 0;
};

void report_rows(const char* title, uint64_t macs, const std::vector<Row>& rows) {
  std::printf("\n%s  (%.3f M MAC)\n", title, static_cast<double>(macs) / 1e6);
  std::printf("  %-26s %10s %9s", "implementation", "median us", "MAC/cyc");
  std::vector<const Row*> peers;
  for (const Row& r : rows) {
    if (!r.ours) {
      peers.push_back(&r);
      std::printf("  x vs %-13s", r.name.c_str());
    }
  }
  std::printf("\n");
  for (const Row& r : rows) {
    std::printf("  %-26s %10.2f %9.2f", r.name.c_str(), r.us,
                static_cast<double>(macs) / (r.us * kCoreGhz * 1e3));
    if (r.ours) {
      for (const Row* p : peers) std::printf("  %18.2f", p->us / r.us);
    }
    std::printf("\n");
  }
}

void ours(RuntimeNet& net, std::vector<Row>& rows) {
  for (int i = 0; i < kernels_count(); ++i) {
    net.use(kernels_name(i));
    rows.push_back({std::string("dodont ") + kernels_name(i), median_us([&] { net.run(); }), true});
  }
}

void breakdown(RuntimeNet& net, const char* title) {
  net.use(kernels_auto_name());
  net.run();
  std::printf("  per op, %s kernels (%s):\n", kernels_auto_name(), title);
  for (uint32_t k = 0; k < net.op_count(); ++k) {
    std::printf("    %2u %-40s %9.2f us\n", k, net.op_label(k).c_str(), net.time_op(k));
  }
}

void bench_mlp(const std::vector<uint32_t>& dims) {
  std::string title = "MLP";
  for (size_t i = 0; i < dims.size(); ++i) {
    title += i ? "-" : " ";
    title += std::to_string(dims[i]);
  }
  title += ", tanh hidden, 16x8";
  RuntimeNet net(build_mlp_16x8(dims, 1), "policy");
  std::vector<Row> rows;
  ours(net, rows);
  // the same weights row-major (format 1.1's only layout), on the fastest set
  RuntimeNet row_major(build_mlp_16x8(dims, 1, {}, true), "policy");
  row_major.use(kernels_auto_name());
  rows.push_back({std::string("dodont ") + kernels_auto_name() + " row-major",
                  median_us([&] { row_major.run(); }), true});
  std::unique_ptr<Peer> eigen = make_eigen_mlp(dims);
  rows.push_back({"Eigen fp32", median_us([&] { eigen->run(); }), false});
  if (std::unique_ptr<Peer> xf = make_xnnpack_mlp_f32(dims)) {
    rows.push_back({"XNNPACK fp32", median_us([&] { xf->run(); }), false});
  }
  if (std::unique_ptr<Peer> xq = make_xnnpack_mlp_qs8(dims)) {
    rows.push_back({"XNNPACK qs8", median_us([&] { xq->run(); }), false});
  }
  report_rows(title.c_str(), mlp_macs(dims), rows);
  breakdown(net, title.c_str());
}

// Our CNN on every kernel set against Eigen fp32 and XNNPACK fp32 / qs8 of the same shape, with
// the per-op times of the auto kernels.
void bench_cnn_rows(RuntimeNet& net, const CnnShape& s, const char* title) {
  std::vector<Row> rows;
  ours(net, rows);
  std::unique_ptr<Peer> eigen = make_eigen_cnn(s);
  rows.push_back({"Eigen fp32", median_us([&] { eigen->run(); }), false});
  if (std::unique_ptr<Peer> xf = make_xnnpack_cnn_f32(s)) {
    rows.push_back({"XNNPACK fp32", median_us([&] { xf->run(); }), false});
  }
  if (std::unique_ptr<Peer> xq = make_xnnpack_cnn_qs8(s)) {
    rows.push_back({"XNNPACK qs8", median_us([&] { xq->run(); }), false});
  }
  report_rows(title, cnn_macs(s), rows);
  breakdown(net, title);
}

void bench_cnn(const CnnShape& s) {
  RuntimeNet net(build_cnn_8x8(s, 2), "scorer");
  bench_cnn_rows(net, s, "CNN 6x64x64 -> conv k4 s2 32-64-128-256 -> FC 1024-256-256-1, 8x8");
}

// Policy step (graph_run, auto kernels) of a mixed-precision model against its all-16x8 twin,
// measured in alternation (five rounds, median of each) so machine load hits both alike.
void step_ratio(RuntimeNet& all16x8, RuntimeNet& mixed, const std::string& what) {
  all16x8.use(kernels_auto_name());
  mixed.use(kernels_auto_name());
  std::vector<double> a, b;
  for (int round = 0; round < 5; ++round) {
    a.push_back(median_us([&] { all16x8.run(); }));
    b.push_back(median_us([&] { mixed.run(); }));
  }
  std::nth_element(a.begin(), a.begin() + 2, a.end());
  std::nth_element(b.begin(), b.begin() + 2, b.end());
  std::printf(
      "  %s\n    all-16x8 %10.2f us\n    mixed    %10.2f us   %.2fx all-16x8 (%s kernels)\n",
      what.c_str(), a[2], b[2], b[2] / a[2], kernels_auto_name());
}

void bench_mixed_mlp(const std::vector<uint32_t>& dims, const std::vector<uint32_t>& layers16) {
  std::string title = "MLP";
  for (size_t i = 0; i < dims.size(); ++i) {
    title += i ? "-" : " ";
    title += std::to_string(dims[i]);
  }
  title += ", 16x16 layers:";
  for (uint32_t l : layers16) {
    title += " fc";
    title += std::to_string(l);
  }
  std::printf("\nmixed precision, policy step against all-16x8 of the same shape:\n");
  RuntimeNet all(build_mlp_16x8(dims, 1), "policy"),
      mixed(build_mlp_16x8(dims, 1, layers16), "policy");
  step_ratio(all, mixed, title);
}

// A trained instruction network (`dodont-train instruction`): exported as dodont-export does,
// its integer forward on every kernel set against XNNPACK fp32 and Eigen fp32 of the same shape
// (the peers' weights are random: their time does not depend on the values).
int bench_instruction(const Model& ck, const std::vector<exporter::Checkpoint>& in,
                      const exporter::CalibrationSet& calib) {
  using namespace dodont::exporter;
  // The shape from the checkpoint: conv weights [cout, k, k, cin], fc weights [out, in].
  CnnShape s{0, 0, 6, {}, 0, 2, {}};
  uint32_t h = 0, w = 0;
  if (!model_meta_u32(ck, "instruction.frame_height", &h) ||
      !model_meta_u32(ck, "instruction.frame_width", &w)) {
    std::fprintf(stderr, "dodont-bench-runtime: no instruction.frame_height/width\n");
    return 1;
  }
  s.height = h;
  s.width = w;
  for (uint32_t t = 0; t < ck.tensor_count; ++t) {
    const TensorView v = model_tensor(ck, t);
    const std::string name = v.name;
    if (name.rfind("instruction/conv", 0) == 0 && name.find(".weight") != std::string::npos) {
      s.conv.push_back(v.dims[0]);
      s.kernel = v.dims[1];
    } else if (name.rfind("instruction/fc", 0) == 0 && name.find(".weight") != std::string::npos) {
      s.fc.push_back(v.dims[0]);
    }
  }
  uint32_t side_h = h, side_w = w;  // valid convolutions of stride 2, as the trainer builds them
  for (size_t i = 0; i < s.conv.size(); ++i) {
    side_h = (side_h - s.kernel) / s.stride + 1;
    side_w = (side_w - s.kernel) / s.stride + 1;
  }
  std::vector<uint8_t> bytes;
  Report report;
  std::string error;
  if (!export_model(in, calib, ExportOptions{}, &bytes, &report, &error)) {
    std::fprintf(stderr, "dodont-bench-runtime: %s\n", error.c_str());
    return 1;
  }
  const GraphReport& g = report.graphs[0];
  std::printf(
      "\ntrained instruction network %s: %ux%u frames, last conv %ux%ux%u; held-out "
      "decisions agree %.2f %%",
      in[0].name.c_str(), w, h, side_w, side_h, s.conv.empty() ? 0 : s.conv.back(),
      100.0 * g.agreement);
  if (g.auc_int >= 0) std::printf(", AUC %.4f (float %.4f)", g.auc_int, g.auc_float);
  std::printf("\n");
  if (!xnnpack_init()) return 1;
  RuntimeNet net(bytes, "instruction");
  bench_cnn_rows(net, s, "instruction network, 8x8 (trained)");
  return 0;
}

// A trained policy: exported as the exporter chooses (budget max_action_error) and with every
// fully connected layer forced to 16x8, from the same checkpoint and calibration.
int bench_checkpoint(const std::string& checkpoint, const std::string& calib_path,
                     double max_action_error) {
  using namespace dodont::exporter;
  std::string error;
  FileStorage storage;
  size_t size = 0;
  CalibrationSet calib;
  if (!read_file_aligned(checkpoint, &storage, &size, &error) ||
      !read_calibration(calib_path, &calib, &error)) {
    std::fprintf(stderr, "dodont-bench-runtime: %s\n", error.c_str());
    return 1;
  }
  const uint8_t* p = reinterpret_cast<const uint8_t*>(storage.data());
  const std::vector<Checkpoint> in = {{checkpoint, std::vector<uint8_t>(p, p + size)}};
  Model ck{};
  Error err;
  if (model_load(p, size, &ck, &err) != Status::kOk) {
    std::fprintf(stderr, "dodont-bench-runtime: %s: %s\n", checkpoint.c_str(), err.message);
    return 1;
  }
  if (model_find_graph(ck, "instruction") != format::kNone) return bench_instruction(ck, in, calib);
  ExportOptions options;
  options.max_action_error = max_action_error;
  std::vector<uint8_t> mixed_bytes, all_bytes;
  Report mixed_report, all_report;
  if (!export_model(in, calib, options, &mixed_bytes, &mixed_report, &error)) {
    std::fprintf(stderr, "dodont-bench-runtime: %s\n", error.c_str());
    return 1;
  }
  const GraphReport* g = nullptr;
  for (const GraphReport& r : mixed_report.graphs) g = r.graph == "policy" ? &r : g;
  if (!g) {
    std::fprintf(stderr, "dodont-bench-runtime: %s has no graph 'policy'\n", checkpoint.c_str());
    return 1;
  }
  std::string wide;
  for (const LayerPrecision& l : g->precision) {
    options.precision[l.layer] = "16x8";
    if (l.precision == "16x16") wide += " " + l.layer;
  }
  if (!export_model(in, calib, options, &all_bytes, &all_report, &error)) {
    std::fprintf(stderr, "dodont-bench-runtime: %s\n", error.c_str());
    return 1;
  }
  std::printf(
      "\nmixed precision, policy step against all-16x8 of the same policy:\n  %s: 16x16 layers:%s; "
      "held-out max action error %.3f %% (all-16x8 %.3f %%, budget %.3f %%)\n",
      checkpoint.c_str(), wide.empty() ? " none" : wide.c_str(),
      100.0 * g->action_max_error / g->action_range, 100.0 * g->action_error_all_16x8,
      100.0 * max_action_error);
  RuntimeNet all(all_bytes, "policy"), mixed(mixed_bytes, "policy");
  step_ratio(all, mixed, "policy of " + checkpoint);
  return 0;
}

int usage(const char* why) {
  std::fprintf(stderr,
               "dodont-bench-runtime: %s (usage: dodont-bench-runtime [--seconds S] "
               "[--checkpoint CKPT --calib FILE [--max-action-error F]])\n",
               why);
  return 2;
}

}  // namespace
}  // namespace dodont::bench

int main(int argc, char** argv) {
  using namespace dodont::bench;
  std::string checkpoint, calib;
  double max_action_error = 0.01;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
      char* end = nullptr;
      g_seconds = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(g_seconds > 0 && g_seconds <= 60))
        return usage("--seconds takes 0 < S <= 60");
    } else if (std::strcmp(argv[i], "--checkpoint") == 0 && i + 1 < argc) {
      checkpoint = argv[++i];
    } else if (std::strcmp(argv[i], "--calib") == 0 && i + 1 < argc) {
      calib = argv[++i];
    } else if (std::strcmp(argv[i], "--max-action-error") == 0 && i + 1 < argc) {
      char* end = nullptr;
      max_action_error = std::strtod(argv[++i], &end);
      if (*end != '\0' || !(max_action_error > 0 && max_action_error < 1))
        return usage("--max-action-error takes 0 < F < 1");
    } else {
      std::fprintf(stderr, "dodont-bench-runtime: unknown argument '%s'\n", argv[i]);
      return 2;
    }
  }
  if (checkpoint.empty() != calib.empty()) return usage("--checkpoint and --calib go together");
  // one core: stay on the CPU we start on
  cpu_set_t cpus;
  CPU_ZERO(&cpus);
  CPU_SET(sched_getcpu(), &cpus);
  if (sched_setaffinity(0, sizeof cpus, &cpus) != 0) std::fprintf(stderr, "warning: not pinned\n");
  if (!checkpoint.empty()) {  // only the trained policy's mixed-precision step
    std::printf("dodont-bench-runtime: batch 1, one thread pinned to CPU %d, warm cache\n",
                sched_getcpu());
    return bench_checkpoint(checkpoint, calib, max_action_error);
  }
  if (!xnnpack_init()) return 1;
  std::printf(
      "dodont-bench-runtime: batch 1, one thread pinned to CPU %d, warm cache, median of "
      "single-call wall times over ~%.1f s per row.\nMAC/cyc = MACs / (median x %.2f GHz, "
      "the effective core clock; no perf counters, TSC 2.096 GHz). \"x vs P\" = P's time / "
      "ours.\nkernel sets on this CPU:",
      sched_getcpu(), g_seconds, kCoreGhz);
  for (int i = 0; i < dodont::kernels_count(); ++i) std::printf(" %s", dodont::kernels_name(i));
  std::printf(" (auto: %s)\n", dodont::kernels_auto_name());
  bench_mlp({85, 1024, 1024, 12});
  bench_mlp({85, 256, 256, 12});
  bench_mixed_mlp({85, 256, 256, 12}, {0});
  bench_mixed_mlp({85, 256, 256, 12}, {0, 2});
  bench_mixed_mlp({85, 1024, 1024, 12}, {0});
  bench_cnn(CnnShape{64, 64, 6, {32, 64, 128, 256}, 4, 2, {256, 256, 1}});
  return 0;
}
