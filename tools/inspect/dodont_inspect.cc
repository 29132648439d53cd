// dodont-inspect: prints a model file's records with their offsets, verifies its self-test vectors,
// or runs one of its graphs on integer inputs read from stdin.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "dodont/file_io.h"
#include "dodont/runtime.h"

namespace {

using namespace dodont;
using namespace dodont::format;

[[noreturn]] void die(const std::string& message) {
  std::fprintf(stderr, "dodont-inspect: %s\n", message.c_str());
  std::exit(1);
}

std::string dims_text(const uint32_t* dims, uint32_t rank) {
  std::string s;
  for (uint32_t i = 0; i < rank; ++i) s += (i ? "x" : "") + std::to_string(dims[i]);
  return s;
}

std::string meta_value_text(const MetaView& v) {
  const auto scalar = [](uint32_t type, const uint8_t* p) -> std::string {
    switch (static_cast<MetaType>(type)) {
      case MetaType::kU32:
        return std::to_string(load_u32(p));
      case MetaType::kI32:
        return std::to_string(load_i32(p));
      case MetaType::kU64:
        return std::to_string(load_u64(p));
      case MetaType::kI64:
        return std::to_string(load_i64(p));
      case MetaType::kF32: {
        const uint32_t bits = load_u32(p);
        float f;
        std::memcpy(&f, &bits, 4);
        std::ostringstream o;
        o << f;
        return o.str();
      }
      case MetaType::kF64: {
        const uint64_t bits = load_u64(p);
        double d;
        std::memcpy(&d, &bits, 8);
        std::ostringstream o;
        o << d;
        return o.str();
      }
      default:
        return "?";
    }
  };
  if (v.type == static_cast<uint32_t>(MetaType::kString)) {
    return "\"" + std::string(reinterpret_cast<const char*>(v.value), v.count) + "\"";
  }
  if (v.type != static_cast<uint32_t>(MetaType::kArray)) return scalar(v.type, v.value);
  std::string s = "[";
  const uint8_t* p = v.value;
  for (uint32_t i = 0; i < v.count; ++i) {
    if (i) s += ", ";
    if (i == 16) {
      s += "... " + std::to_string(v.count) + " elements";
      break;
    }
    if (v.array_type == static_cast<uint32_t>(MetaType::kString)) {
      const uint32_t len = load_u32(p);
      s += "\"" + std::string(reinterpret_cast<const char*>(p + 4), len) + "\"";
      p += 4 + len;
    } else {
      s += scalar(v.array_type, p);
      const bool wide = v.array_type == static_cast<uint32_t>(MetaType::kU64) ||
                        v.array_type == static_cast<uint32_t>(MetaType::kI64) ||
                        v.array_type == static_cast<uint32_t>(MetaType::kF64);
      p += wide ? 8 : 4;
    }
  }
  return s + "]";
}

// Quantisation of a weighted op: multiplier and shift ranges, as real multiplier bounds.
std::string quant_text(const Model& m, const OpView& o) {
  if (o.tensors[kSlotMultiplier] == kNone) return "";
  const TensorView mt = model_tensor(m, o.tensors[kSlotMultiplier]);
  const TensorView st = model_tensor(m, o.tensors[kSlotShift]);
  const int32_t* mult = static_cast<const int32_t*>(mt.data);
  const int32_t* shift = static_cast<const int32_t*>(st.data);
  double lo = 1e300, hi = 0;
  for (uint64_t c = 0; c < mt.elements; ++c) {
    const double r = std::ldexp(static_cast<double>(mult[c]), -shift[c]);
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  char buf[96];
  std::snprintf(buf, sizeof buf, " requant x[%.3g, %.3g] over %" PRIu64 " channels", lo, hi,
                mt.elements);
  return buf;
}

void print_summary(const Model& m) {
  std::printf("dodont model file, format %u.%u, %" PRIu64 " bytes, crc32c %08x\n", m.version_major,
              m.version_minor, m.file_bytes, load_u32(m.file + header::kCrc32c));
  std::printf("arena: %" PRIu64 " bytes (%" PRIu64 " of activations, then the decoded ops)\n",
              m.arena_bytes, m.activation_bytes);
  std::printf("\nsections:\n");
  for (uint32_t k = 1; k < kSectionKindCount; ++k) {
    if (!m.sections[k]) continue;
    std::printf("  %-9s at %8" PRIu64 "  %8" PRIu64 " bytes\n", section_name(k),
                m.section_offsets[k], m.section_bytes[k]);
  }
  std::printf("\nmetadata (%u):\n", m.metadata_count);
  for (uint32_t i = 0; i < m.metadata_count; ++i) {
    const MetaView v = model_meta(m, i);
    std::printf("  %.*s = %s\n", static_cast<int>(v.key_bytes),
                reinterpret_cast<const char*>(v.key), meta_value_text(v).c_str());
  }
  std::printf("\ntensors (%u):\n", m.tensor_count);
  for (uint32_t t = 0; t < m.tensor_count; ++t) {
    const TensorView v = model_tensor(m, t);
    std::printf("  %3u %-40s %-4s %-16s at %8" PRIu64 " %8" PRIu64 " bytes\n", t, v.name,
                dtype_name(v.dtype), dims_text(v.dims, v.rank).c_str(), v.file_offset, v.bytes);
  }
  for (uint32_t g = 0; g < m.graph_count; ++g) {
    const GraphView gv = model_graph(m, g);
    const bool is_float = gv.flags & kGraphFlagFloat;
    uint64_t begin = UINT64_MAX, end = 0;
    for (uint32_t v = gv.first_value; v < gv.first_value + gv.value_count; ++v) {
      const ValueView val = model_value(m, v);
      begin = std::min<uint64_t>(begin, val.arena_offset);
      end = std::max<uint64_t>(end, val.arena_offset + val.bytes);
    }
    std::printf("\ngraph '%s' (%s): %u ops, %u values", gv.name, is_float ? "float" : "integer",
                gv.op_count, gv.value_count);
    if (!is_float) std::printf(", arena %" PRIu64 "..%" PRIu64, begin, end);
    std::printf("\n  inputs:");
    for (uint32_t i = 0; i < gv.input_count; ++i) {
      const ValueView v = model_value(m, gv.inputs[i]);
      std::printf(" v%u %s %s zp %d;", gv.inputs[i], dtype_name(v.dtype),
                  dims_text(v.dims, 3).c_str(), v.zero_point);
    }
    std::printf("\n  outputs:");
    for (uint32_t i = 0; i < gv.output_count; ++i) {
      const ValueView v = model_value(m, gv.outputs[i]);
      std::printf(" v%u %s %s zp %d;", gv.outputs[i], dtype_name(v.dtype),
                  dims_text(v.dims, 3).c_str(), v.zero_point);
    }
    std::printf("\n");
    for (uint32_t k = 0; k < gv.op_count; ++k) {
      const OpView o = model_op(m, gv.first_op + k);
      const ValueView out = model_value(m, o.output);
      std::string ins;
      for (uint32_t i = 0; i < o.input_count; ++i) {
        const ValueView v = model_value(m, o.inputs[i]);
        ins += (i ? ", v" : "v") + std::to_string(o.inputs[i]) + " " + dtype_name(v.dtype) + " " +
               dims_text(v.dims, 3);
      }
      std::string weights;
      if (o.tensors[kSlotWeights] != kNone) {
        const TensorView w = model_tensor(m, o.tensors[kSlotWeights]);
        weights = std::string(" weights ") + dtype_name(w.dtype) + " " + dims_text(w.dims, w.rank);
      }
      std::string extra;
      if (o.op == static_cast<uint32_t>(OpType::kConv2d)) {
        extra = " stride " + std::to_string(o.stride_h) + "x" + std::to_string(o.stride_w) +
                " pad " + std::to_string(o.pad_h) + "x" + std::to_string(o.pad_w);
      }
      const bool clamps = o.op == static_cast<uint32_t>(OpType::kFullyConnected) ||
                          o.op == static_cast<uint32_t>(OpType::kConv2d) ||
                          o.op == static_cast<uint32_t>(OpType::kRequantize);
      const std::string clamp = is_float || !clamps ? ""
                                                    : " clamp [" + std::to_string(o.act_min) +
                                                          ", " + std::to_string(o.act_max) + "]";
      std::printf("  op%-3u %-15s %s -> v%u %s %s zp %d%s%s%s%s\n", k, op_name(o.op), ins.c_str(),
                  o.output, dtype_name(out.dtype), dims_text(out.dims, 3).c_str(), out.zero_point,
                  weights.c_str(), extra.c_str(), quant_text(m, o).c_str(), clamp.c_str());
    }
  }
  std::printf("\nself-tests: %u\n", m.selftest_count);
  for (uint32_t s = 0; s < m.selftest_count; ++s) {
    const SelftestView st = model_selftest(m, s);
    std::printf("  graph '%s': %u vectors\n", model_graph(m, st.graph).name, st.vector_count);
  }
}

std::string tok_text(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

int64_t element(const ValueView& v, const void* p, uint64_t i) {
  switch (static_cast<DType>(v.dtype)) {
    case DType::kS8:
      return static_cast<const int8_t*>(p)[i];
    case DType::kS16:
      return static_cast<const int16_t*>(p)[i];
    default:
      return static_cast<const int32_t*>(p)[i];
  }
}

void set_element(const ValueView& v, void* p, uint64_t i, int64_t x) {
  switch (static_cast<DType>(v.dtype)) {
    case DType::kS8:
      static_cast<int8_t*>(p)[i] = static_cast<int8_t>(x);
      return;
    case DType::kS16:
      static_cast<int16_t*>(p)[i] = static_cast<int16_t>(x);
      return;
    default:
      static_cast<int32_t*>(p)[i] = static_cast<int32_t>(x);
      return;
  }
}

// The quantisation the exporter publishes for a graph input or output (models/FORMAT.md §10):
// real = (q - zero_point) * scale. False when the model does not carry it.
bool io_quant(const Model& m, const std::string& key, uint64_t elements, std::vector<double>* scale,
              std::vector<double>* zero_point) {
  const uint32_t si = model_find_meta(m, (key + ".scale").c_str());
  const uint32_t zi = model_find_meta(m, (key + ".zero_point").c_str());
  if (si == kNone || zi == kNone) return false;
  const MetaView sv = model_meta(m, si), zv = model_meta(m, zi);
  if (sv.type != static_cast<uint32_t>(MetaType::kArray) ||
      sv.array_type != static_cast<uint32_t>(MetaType::kF32) ||
      zv.type != static_cast<uint32_t>(MetaType::kArray) ||
      zv.array_type != static_cast<uint32_t>(MetaType::kI32) || sv.count != elements ||
      zv.count != elements) {
    return false;
  }
  scale->clear();
  zero_point->clear();
  for (uint32_t e = 0; e < sv.count; ++e) {
    const uint32_t bits = load_u32(sv.value + 4 * e);
    float f;
    std::memcpy(&f, &bits, 4);
    scale->push_back(f);
    zero_point->push_back(load_i32(zv.value + 4 * e));
  }
  return true;
}

int run_graph(const Model& m, State& s, const std::string& name, bool real) {
  const uint32_t g = model_find_graph(m, name.c_str());
  if (g == kNone) {
    std::string names;
    for (uint32_t i = 0; i < m.graph_count; ++i)
      names += std::string(i ? ", " : "") + model_graph(m, i).name;
    die("no graph '" + name + "' in the model (it has: " + (names.empty() ? "none" : names) + ")");
  }
  const GraphView gv = model_graph(m, g);
  if (gv.flags & kGraphFlagFloat) die("graph '" + name + "' is a float graph; export it to run it");
  uint64_t want = 0;
  for (uint32_t i = 0; i < gv.input_count; ++i) want += model_value(m, gv.inputs[i]).elements;
  // --real: inputs and outputs in real units through the published quantisation
  std::vector<std::vector<double>> in_scale(gv.input_count), in_zp(gv.input_count);
  std::vector<std::vector<double>> out_scale(gv.output_count), out_zp(gv.output_count);
  if (real) {
    for (uint32_t i = 0; i < gv.input_count; ++i) {
      const std::string key = name + ".input" + std::to_string(i);
      if (!io_quant(m, key, model_value(m, gv.inputs[i]).elements, &in_scale[i], &in_zp[i])) {
        die("--real needs the metadata " + key + ".scale/.zero_point (written by dodont-export)");
      }
    }
    for (uint32_t o = 0; o < gv.output_count; ++o) {
      const std::string key = name + ".output" + std::to_string(o);
      if (!io_quant(m, key, model_value(m, gv.outputs[o]).elements, &out_scale[o], &out_zp[o])) {
        die("--real needs the metadata " + key + ".scale/.zero_point (written by dodont-export)");
      }
    }
  }
  std::string line;
  uint64_t line_no = 0;
  while (std::getline(std::cin, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream in(line);
    std::vector<double> xs;
    std::string tok;
    while (in >> tok) {
      char* end = nullptr;
      errno = 0;
      const double x = real ? std::strtod(tok.c_str(), &end)
                            : static_cast<double>(std::strtoll(tok.c_str(), &end, 10));
      if (*end || errno || !std::isfinite(x)) {
        die("stdin line " + std::to_string(line_no) + ": '" + tok + "' is not " +
            (real ? "a number" : "an integer"));
      }
      xs.push_back(x);
    }
    if (xs.size() != want) {
      die("stdin line " + std::to_string(line_no) + ": expected " + std::to_string(want) +
          " values (all inputs of graph '" + name + "' in order), got " +
          std::to_string(xs.size()));
    }
    uint64_t at = 0;
    for (uint32_t i = 0; i < gv.input_count; ++i) {
      const ValueView v = model_value(m, gv.inputs[i]);
      const int64_t lo = v.dtype == static_cast<uint32_t>(DType::kS8)    ? -128
                         : v.dtype == static_cast<uint32_t>(DType::kS16) ? -32768
                                                                         : INT32_MIN;
      const int64_t hi = v.dtype == static_cast<uint32_t>(DType::kS8)    ? 127
                         : v.dtype == static_cast<uint32_t>(DType::kS16) ? 32767
                                                                         : INT32_MAX;
      void* dst = graph_input(m, s, g, i);
      for (uint64_t e = 0; e < v.elements; ++e, ++at) {
        // real inputs are rounded and saturated as a robot host would; integers must fit
        const double q = real ? std::round(xs[at] / in_scale[i][e]) + in_zp[i][e] : xs[at];
        if (!real && (q < static_cast<double>(lo) || q > static_cast<double>(hi))) {
          die("stdin line " + std::to_string(line_no) + ": value " + tok_text(xs[at]) +
              " of input " + std::to_string(i) + " is outside " + dtype_name(v.dtype));
        }
        set_element(
            v, dst, e,
            static_cast<int64_t>(std::clamp(q, static_cast<double>(lo), static_cast<double>(hi))));
      }
    }
    graph_run(m, s, g);
    std::string out;
    for (uint32_t o = 0; o < gv.output_count; ++o) {
      const ValueView v = model_value(m, gv.outputs[o]);
      const void* src = graph_output(m, s, g, o);
      for (uint64_t e = 0; e < v.elements; ++e) {
        const int64_t q = element(v, src, e);
        out += (out.empty() ? "" : " ") +
               (real ? tok_text((static_cast<double>(q) - out_zp[o][e]) * out_scale[o][e])
                     : std::to_string(q));
      }
    }
    std::printf("%s\n", out.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "dodont-inspect: look inside a dodont model file (.ddnt).\n\n"
      "Examples:\n"
      "  dodont-inspect policy.ddnt                    records, shapes, quantisation, arena\n"
      "  dodont-inspect --self-test policy.ddnt        verify the stored self-test vectors\n"
      "  echo '1 2 3 ...' | dodont-inspect --run policy policy.ddnt\n"
      "                                                one input vector per line (all graph\n"
      "                                                inputs in order, integers), one output\n"
      "                                                line each\n"
      "  echo '0.1 -0.3 ...' | dodont-inspect --run policy --real policy.ddnt\n"
      "                                                the same in real units, quantised with the\n"
      "                                                scales dodont-export published"};
  std::string path, run;
  bool self_test = false, real = false;
  std::string kernels = "auto";
  app.add_option("MODEL", path, "model file")->required();
  app.add_flag("--self-test", self_test,
               "run the self-test vectors; prints 'self-test: pass' or the first mismatch");
  app.add_option("--run", run, "run GRAPH on integer inputs from stdin");
  app.add_flag("--real", real,
               "with --run: inputs and outputs in real units (the exported quantisation)");
  app.add_option("--kernels", kernels, "kernel set: auto (fastest this CPU runs) or reference")
      ->check(CLI::IsMember({"auto", "reference"}));
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "dodont-inspect: %s (see --help)\n", e.what());
    return 2;
  }
  FileStorage storage;
  size_t size = 0;
  std::string error;
  if (!read_file_aligned(path, &storage, &size, &error)) die(error);
  Model m;
  Error err;
  if (model_load(reinterpret_cast<const uint8_t*>(storage.data()), size, &m, &err) != Status::kOk) {
    die(path + ": " + err.message);
  }
  std::vector<uint64_t> arena_storage(m.arena_bytes / 8 + 16);
  uint8_t* arena = reinterpret_cast<uint8_t*>(
      (reinterpret_cast<uintptr_t>(arena_storage.data()) + 63) / 64 * 64);
  State s;
  const KernelChoice choice =
      kernels == "reference" ? KernelChoice::kReference : KernelChoice::kAuto;
  if (state_init(m, arena, m.arena_bytes, choice, &s, &err) != Status::kOk) die(err.message);
  if (self_test) {
    if (m.selftest_count == 0) die(path + ": the model has no self-test vectors");
    if (model_selftest(m, s, &err) != Status::kOk) {
      std::printf("self-test: FAIL: %s\n", err.message);
      return 1;
    }
    uint64_t vectors = 0;
    for (uint32_t i = 0; i < m.selftest_count; ++i) vectors += model_selftest(m, i).vector_count;
    std::printf("self-test: pass (%" PRIu64 " vectors over %u graphs, kernels %s)\n", vectors,
                m.selftest_count,
                choice == KernelChoice::kReference ? "reference" : kernels_auto_name());
    return 0;
  }
  if (!run.empty()) return run_graph(m, s, run, real);
  print_summary(m);
  return 0;
}
