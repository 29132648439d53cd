// Host-side model-file writer: lays out sections, sorts tensors, plans the arena, computes the
// self-test outputs with the reference kernels and validates the result with the runtime's loader.
#include "dodont/model_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <numeric>

#include "dodont/runtime.h"

namespace dodont {

using namespace format;

namespace {

// resize-then-store (not push_back loops): gcc 12 warns falsely on the latter at -O3
void put_u32(std::vector<uint8_t>& b, uint32_t v) {
  const size_t n = b.size();
  b.resize(n + 4);
  store_u32(b.data() + n, v);
}
// One zeroed record of `bytes` at the end of b, whose fields are then stored at their named
// offsets (model_file.h). The pointer is valid until b grows again.
uint8_t* add_record(std::vector<uint8_t>& b, size_t bytes) {
  const size_t n = b.size();
  b.resize(n + bytes, 0);
  return b.data() + n;
}
// A name field of `field_bytes`, NUL-padded (add_record zeroed it); a longer name is cut, and
// the loader then refuses the file as it refused the old writer's.
void store_name(uint8_t* field, size_t field_bytes, const std::string& name) {
  std::memcpy(field, name.data(), std::min(name.size(), field_bytes));
}
uint64_t align_up(uint64_t v, uint64_t a) {
  return (v + a - 1) / a * a;
}
void pad_to(std::vector<uint8_t>& b, uint64_t alignment) {
  b.resize(align_up(b.size(), alignment), 0);
}

template <typename T>
std::vector<uint8_t> bytes_of(const T& v) {
  std::vector<uint8_t> b(sizeof(T));
  std::memcpy(b.data(), &v, sizeof(T));  // little-endian hosts only (checked in the runtime)
  return b;
}

// Live range of each graph-local value in op positions: inputs from -1, outputs to op_count.
struct LiveRange {
  int64_t first = -2, last = -2;
};

}  // namespace

void ModelWriter::set_meta(const std::string& key, MetaType type, std::vector<uint8_t> value) {
  std::vector<uint8_t> entry;
  put_u32(entry, static_cast<uint32_t>(type));
  entry.insert(entry.end(), value.begin(), value.end());
  meta_[key] = std::move(entry);
}
void ModelWriter::set_u32(const std::string& k, uint32_t v) {
  set_meta(k, MetaType::kU32, bytes_of(v));
}
void ModelWriter::set_i32(const std::string& k, int32_t v) {
  set_meta(k, MetaType::kI32, bytes_of(v));
}
void ModelWriter::set_u64(const std::string& k, uint64_t v) {
  set_meta(k, MetaType::kU64, bytes_of(v));
}
void ModelWriter::set_i64(const std::string& k, int64_t v) {
  set_meta(k, MetaType::kI64, bytes_of(v));
}
void ModelWriter::set_f32(const std::string& k, float v) {
  set_meta(k, MetaType::kF32, bytes_of(v));
}
void ModelWriter::set_f64(const std::string& k, double v) {
  set_meta(k, MetaType::kF64, bytes_of(v));
}
void ModelWriter::set_string(const std::string& k, const std::string& v) {
  std::vector<uint8_t> b;
  put_u32(b, static_cast<uint32_t>(v.size()));
  b.insert(b.end(), v.begin(), v.end());
  set_meta(k, MetaType::kString, std::move(b));
}
void ModelWriter::set_array_i32(const std::string& k, const std::vector<int32_t>& v) {
  std::vector<uint8_t> b;
  put_u32(b, static_cast<uint32_t>(MetaType::kI32));
  put_u32(b, static_cast<uint32_t>(v.size()));
  for (int32_t x : v) put_u32(b, static_cast<uint32_t>(x));
  set_meta(k, MetaType::kArray, std::move(b));
}
void ModelWriter::set_array_f32(const std::string& k, const std::vector<float>& v) {
  std::vector<uint8_t> b;
  put_u32(b, static_cast<uint32_t>(MetaType::kF32));
  put_u32(b, static_cast<uint32_t>(v.size()));
  for (float x : v) {
    uint32_t bits;
    std::memcpy(&bits, &x, 4);
    put_u32(b, bits);
  }
  set_meta(k, MetaType::kArray, std::move(b));
}
void ModelWriter::set_array_string(const std::string& k, const std::vector<std::string>& v) {
  std::vector<uint8_t> b;
  put_u32(b, static_cast<uint32_t>(MetaType::kString));
  put_u32(b, static_cast<uint32_t>(v.size()));
  for (const std::string& s : v) {
    put_u32(b, static_cast<uint32_t>(s.size()));
    b.insert(b.end(), s.begin(), s.end());
  }
  set_meta(k, MetaType::kArray, std::move(b));
}

void ModelWriter::set_raw(const std::string& k, uint32_t type, const uint8_t* raw,
                          uint64_t raw_bytes) {
  set_meta(k, static_cast<MetaType>(type), std::vector<uint8_t>(raw, raw + raw_bytes));
}

uint32_t ModelWriter::add_tensor(const std::string& name, DType dtype,
                                 const std::vector<uint32_t>& dims, const void* data) {
  uint64_t elements = 1;
  for (uint32_t d : dims) elements *= d;
  uint32_t d4[4] = {0, 0, 0, 0};
  for (size_t i = 0; i < dims.size() && i < 4; ++i) d4[i] = dims[i];
  Tensor t{name, dtype, dims,
           std::vector<uint8_t>(tensor_bytes(static_cast<uint32_t>(dtype), elements, d4))};
  if (!t.bytes.empty()) std::memcpy(t.bytes.data(), data, t.bytes.size());
  tensors_.push_back(std::move(t));
  return static_cast<uint32_t>(tensors_.size() - 1);
}

uint32_t ModelWriter::add_graph(const std::string& name, bool is_float) {
  graphs_.push_back(Graph{name, is_float, {}, {}, {}, {}, {}});
  return static_cast<uint32_t>(graphs_.size() - 1);
}

uint32_t ModelWriter::add_value(uint32_t graph, DType dtype, std::array<uint32_t, 3> dims,
                                int32_t zero_point) {
  graphs_[graph].values.push_back(Value{dtype, dims, zero_point});
  return static_cast<uint32_t>(graphs_[graph].values.size() - 1);
}

void ModelWriter::add_op(uint32_t graph, const OpSpec& op) {
  graphs_[graph].ops.push_back(op);
}

void ModelWriter::set_graph_io(uint32_t graph, const std::vector<uint32_t>& inputs,
                               const std::vector<uint32_t>& outputs) {
  graphs_[graph].inputs = inputs;
  graphs_[graph].outputs = outputs;
}

void ModelWriter::add_selftest(uint32_t graph, uint32_t vector_count,
                               const std::vector<std::vector<uint8_t>>& inputs) {
  graphs_[graph].selftests.push_back(Selftest{vector_count, inputs});
}

// Serialises everything with the given tensor list (the caller's tensors plus self-test tensors,
// handles in `tensors` order). `selftests`, when given, holds `selftest_count` 48-byte records
// whose tensor fields are handles.
bool ModelWriter::serialise(const std::vector<Tensor>& tensors,
                            const std::vector<uint8_t>* selftests, uint32_t selftest_count,
                            std::vector<uint8_t>* out, std::string* error) const {
  // tensor order: sorted by name (FORMAT.md §5.2); handle -> file index
  std::vector<uint32_t> order(tensors.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(),
            [&](uint32_t a, uint32_t b) { return tensors[a].name < tensors[b].name; });
  std::vector<uint32_t> index_of(tensors.size());
  for (uint32_t i = 0; i < order.size(); ++i) index_of[order[i]] = i;
  for (uint32_t i = 1; i < order.size(); ++i) {
    if (tensors[order[i]].name == tensors[order[i - 1]].name) {
      *error = "tensor name '" + tensors[order[i]].name + "' is used twice";
      return false;
    }
  }
  const auto map_tensor = [&](uint32_t h) { return h == kNone ? kNone : index_of.at(h); };

  // arena plan: per integer graph, greedy (largest value first, lowest non-colliding offset);
  // graphs stacked one after the other so none overwrites another's values
  std::vector<std::vector<uint64_t>> offsets(graphs_.size());
  uint64_t arena = 0;
  for (size_t gi = 0; gi < graphs_.size(); ++gi) {
    const Graph& g = graphs_[gi];
    offsets[gi].assign(g.values.size(), 0);
    if (g.is_float) continue;
    std::vector<LiveRange> live(g.values.size());
    for (uint32_t v : g.inputs) live.at(v).first = -1;
    for (size_t k = 0; k < g.ops.size(); ++k) {
      live.at(g.ops[k].output).first = static_cast<int64_t>(k);
      for (uint32_t v : g.ops[k].inputs) live.at(v).last = static_cast<int64_t>(k);
    }
    for (uint32_t v : g.outputs) live.at(v).last = static_cast<int64_t>(g.ops.size());
    for (LiveRange& r : live) r.last = std::max(r.last, r.first);
    const auto bytes = [&](size_t v) {
      const Value& x = g.values[v];
      return uint64_t{x.dims[0]} * x.dims[1] * x.dims[2] *
             dtype_size(static_cast<uint32_t>(x.dtype));
    };
    std::vector<size_t> by_size(g.values.size());
    std::iota(by_size.begin(), by_size.end(), size_t{0});
    std::stable_sort(by_size.begin(), by_size.end(),
                     [&](size_t a, size_t b) { return bytes(a) > bytes(b); });
    std::vector<size_t> placed;
    uint64_t region = 0;
    for (size_t v : by_size) {
      std::vector<uint64_t> candidates = {0};
      for (size_t p : placed)
        candidates.push_back(align_up(offsets[gi][p] + bytes(p), kDataAlignment));
      std::sort(candidates.begin(), candidates.end());
      for (uint64_t c : candidates) {
        bool ok = true;
        for (size_t p : placed) {
          const bool together = live[v].first <= live[p].last && live[p].first <= live[v].last;
          const bool overlap = c < offsets[gi][p] + bytes(p) && offsets[gi][p] < c + bytes(v);
          if (together && overlap) {
            ok = false;
            break;
          }
        }
        if (ok) {
          offsets[gi][v] = c;
          break;
        }
      }
      placed.push_back(v);
      region = std::max(region, offsets[gi][v] + bytes(v));
    }
    for (uint64_t& o : offsets[gi]) o += arena;
    arena = align_up(arena + region, kDataAlignment);
  }

  // sections: metadata, tensors, values, ops, graphs, selftest, then data (64-aligned)
  std::vector<uint8_t> meta;
  for (const auto& [key, entry] : meta_) {
    put_u32(meta, static_cast<uint32_t>(key.size()));
    meta.insert(meta.end(), key.begin(), key.end());
    meta.insert(meta.end(), entry.begin(), entry.end());
  }
  std::vector<uint8_t> data, trecords;
  for (uint32_t h : order) {
    const Tensor& t = tensors[h];
    pad_to(data, kDataAlignment);
    uint8_t* r = add_record(trecords, kTensorRecordBytes);
    store_name(r + tensor_record::kName, kTensorNameBytes, t.name);
    store_u32(r + tensor_record::kDtype, static_cast<uint32_t>(t.dtype));
    store_u32(r + tensor_record::kRank, static_cast<uint32_t>(t.dims.size()));
    for (size_t d = 0; d < t.dims.size(); ++d)
      store_u32(r + tensor_record::kDims + 4 * d, t.dims[d]);
    store_u64(r + tensor_record::kDataOffset, data.size());
    data.insert(data.end(), t.bytes.begin(), t.bytes.end());
  }
  std::vector<uint8_t> vrecords, orecords, grecords;
  uint32_t value_base = 0, op_base = 0;
  for (size_t gi = 0; gi < graphs_.size(); ++gi) {
    const Graph& g = graphs_[gi];
    for (size_t v = 0; v < g.values.size(); ++v) {
      uint8_t* r = add_record(vrecords, kValueRecordBytes);
      store_u32(r + value_record::kDtype, static_cast<uint32_t>(g.values[v].dtype));
      for (size_t d = 0; d < 3; ++d)
        store_u32(r + value_record::kDims + 4 * d, g.values[v].dims[d]);
      store_u32(r + value_record::kZeroPoint, static_cast<uint32_t>(g.values[v].zero_point));
      store_u32(r + value_record::kArenaOffset, static_cast<uint32_t>(offsets[gi][v]));
      store_u32(r + value_record::kGraph, static_cast<uint32_t>(gi));
    }
    for (const OpSpec& o : g.ops) {
      uint8_t* r = add_record(orecords, kOpRecordBytes);
      store_u32(r + op_record::kOp, static_cast<uint32_t>(o.op));
      store_u32(r + op_record::kInputCount, static_cast<uint32_t>(o.inputs.size()));
      for (size_t i = 0; i < kMaxIo; ++i) {
        store_u32(r + op_record::kInputs + 4 * i,
                  i < o.inputs.size() ? o.inputs[i] + value_base : kNone);
      }
      store_u32(r + op_record::kOutput, o.output + value_base);
      for (size_t i = 0; i < kOpTensorSlots; ++i) {
        store_u32(r + op_record::kTensors + 4 * i, map_tensor(o.tensors[i]));
      }
      store_u32(r + op_record::kActMin, static_cast<uint32_t>(o.act_min));
      store_u32(r + op_record::kActMax, static_cast<uint32_t>(o.act_max));
      r[op_record::kStrideH] = o.stride_h;
      r[op_record::kStrideW] = o.stride_w;
      r[op_record::kPadH] = o.pad_h;
      r[op_record::kPadW] = o.pad_w;
    }
    uint8_t* r = add_record(grecords, kGraphRecordBytes);
    store_name(r + graph_record::kName, kGraphNameBytes, g.name);
    store_u32(r + graph_record::kFirstOp, op_base);
    store_u32(r + graph_record::kOpCount, static_cast<uint32_t>(g.ops.size()));
    store_u32(r + graph_record::kFirstValue, value_base);
    store_u32(r + graph_record::kValueCount, static_cast<uint32_t>(g.values.size()));
    store_u32(r + graph_record::kInputCount, static_cast<uint32_t>(g.inputs.size()));
    store_u32(r + graph_record::kOutputCount, static_cast<uint32_t>(g.outputs.size()));
    for (size_t i = 0; i < kMaxIo; ++i) {
      store_u32(r + graph_record::kInputs + 4 * i,
                i < g.inputs.size() ? g.inputs[i] + value_base : kNone);
      store_u32(r + graph_record::kOutputs + 4 * i,
                i < g.outputs.size() ? g.outputs[i] + value_base : kNone);
    }
    store_u32(r + graph_record::kFlags, g.is_float ? kGraphFlagFloat : 0);
    value_base += static_cast<uint32_t>(g.values.size());
    op_base += static_cast<uint32_t>(g.ops.size());
  }
  std::vector<uint8_t> srecords;
  if (selftests) {
    srecords = *selftests;
    for (uint32_t s = 0; s < selftest_count; ++s) {
      for (size_t slot = 0; slot < 2 * kMaxIo; ++slot) {
        uint8_t* p = srecords.data() + s * kSelftestRecordBytes + selftest_record::kInputTensors +
                     4 * slot;  // the input and then the output tensor slots
        store_u32(p, map_tensor(load_u32(p)));
      }
    }
  }

  struct Section {
    SectionKind kind;
    const std::vector<uint8_t>* bytes;
    uint64_t count;
  };
  std::vector<Section> sections = {
      {SectionKind::kMetadata, &meta, meta_.size()},
      {SectionKind::kTensors, &trecords, tensors.size()},
  };
  if (!graphs_.empty()) {
    sections.push_back({SectionKind::kValues, &vrecords, value_base});
    sections.push_back({SectionKind::kOps, &orecords, op_base});
    sections.push_back({SectionKind::kGraphs, &grecords, graphs_.size()});
  }
  if (selftests && selftest_count)
    sections.push_back({SectionKind::kSelftest, &srecords, selftest_count});
  sections.push_back({SectionKind::kData, &data, 0});

  // the lowest minor that holds the content (FORMAT.md §9): 1.1 for 16x16 fully_connected, 1.2
  // for s8_blocked weights
  uint16_t minor = 0;
  for (const Graph& g : graphs_) {
    for (const OpSpec& o : g.ops) {
      const uint32_t w = o.tensors[kSlotWeights];
      if (!g.is_float && o.op == OpType::kFullyConnected && w != kNone && w < tensors.size() &&
          tensors[w].dtype == DType::kS16) {
        minor = std::max(minor, kVersionMinor16x16);
      }
    }
  }
  for (const Tensor& t : tensors) {
    if (t.dtype == DType::kS8Blocked) minor = std::max(minor, kVersionMinorBlocked);
  }
  std::vector<uint8_t> file(kHeaderBytes, 0);
  std::memcpy(file.data(), kMagic, 4);
  store_u16(file.data() + header::kVersionMajor, kVersionMajor);
  store_u16(file.data() + header::kVersionMinor, minor);
  store_u32(file.data() + header::kHeaderBytes, kHeaderBytes);
  store_u32(file.data() + header::kSectionCount, static_cast<uint32_t>(sections.size()));
  store_u64(file.data() + header::kSectionTableOffset, kHeaderBytes);
  store_u64(file.data() + header::kArenaBytes, arena);
  file.resize(kHeaderBytes + sections.size() * kSectionEntryBytes, 0);
  for (size_t i = 0; i < sections.size(); ++i) {
    const bool is_data = sections[i].kind == SectionKind::kData;
    pad_to(file, is_data ? kDataAlignment : kSectionAlignment);
    uint8_t* e = file.data() + kHeaderBytes + i * kSectionEntryBytes;
    store_u32(e + section_entry::kKind, static_cast<uint32_t>(sections[i].kind));
    store_u64(e + section_entry::kOffset, file.size());
    store_u64(e + section_entry::kBytes, sections[i].bytes->size());
    store_u64(e + section_entry::kCount, sections[i].count);
    file.insert(file.end(), sections[i].bytes->begin(), sections[i].bytes->end());
  }
  store_u64(file.data() + header::kFileBytes, file.size());
  store_u32(file.data() + header::kCrc32c, crc32c(file.data(), file.size()));
  *out = std::move(file);
  return true;
}

bool ModelWriter::finish(std::vector<uint8_t>* out, std::string* error) const {
  std::string ignored;
  if (!error) error = &ignored;
  for (const Graph& g : graphs_) {
    const auto bad = [&](uint32_t v) { return v >= g.values.size(); };
    for (const OpSpec& o : g.ops) {
      if (bad(o.output) || std::any_of(o.inputs.begin(), o.inputs.end(), bad)) {
        *error = "graph '" + g.name + "': an op names a value that was not added";
        return false;
      }
      for (uint32_t t : o.tensors) {
        if (t != kNone && t >= tensors_.size()) {
          *error = "graph '" + g.name + "': an op names a tensor that was not added";
          return false;
        }
      }
    }
    if (std::any_of(g.inputs.begin(), g.inputs.end(), bad) ||
        std::any_of(g.outputs.begin(), g.outputs.end(), bad)) {
      *error = "graph '" + g.name + "': an input or output names a value that was not added";
      return false;
    }
  }
  const auto load = [&](const std::vector<uint8_t>& file, Model* m) {
    Error err{};
    const Status s = model_load(file.data(), file.size(), m, &err);
    if (s != Status::kOk) *error = std::string("the written file does not load: ") + err.message;
    return s == Status::kOk;
  };

  // pass 1: without self-test outputs, to run the inputs through the reference kernels
  std::vector<uint8_t> first;
  if (!serialise(tensors_, nullptr, 0, &first, error)) return false;
  bool any_selftest = false;
  for (const Graph& g : graphs_) any_selftest |= !g.selftests.empty();
  if (!any_selftest) {
    Model m{};
    if (!load(first, &m)) return false;
    *out = std::move(first);
    return true;
  }
  std::vector<uint64_t> storage((first.size() + 7) / 8);
  std::memcpy(storage.data(), first.data(), first.size());
  const uint8_t* bytes = reinterpret_cast<const uint8_t*>(storage.data());
  Model m{};
  {
    Error err{};
    if (model_load(bytes, first.size(), &m, &err) != Status::kOk) {
      *error = std::string("the written file does not load: ") + err.message;
      return false;
    }
  }
  std::vector<uint64_t> arena_storage(m.arena_bytes / 8 + 16);
  uint8_t* arena = reinterpret_cast<uint8_t*>(
      align_up(reinterpret_cast<uintptr_t>(arena_storage.data()), kDataAlignment));
  State state{};
  {
    Error err{};
    if (state_init(m, arena, m.arena_bytes, KernelChoice::kReference, &state, &err) !=
        Status::kOk) {
      *error = err.message;
      return false;
    }
  }
  std::vector<Tensor> tensors = tensors_;
  std::vector<uint8_t> records;
  uint32_t count = 0;
  for (uint32_t gi = 0; gi < graphs_.size(); ++gi) {
    const Graph& g = graphs_[gi];
    for (size_t si = 0; si < g.selftests.size(); ++si) {
      const Selftest& st = g.selftests[si];
      if (g.is_float || st.inputs.size() != g.inputs.size() || st.vector_count == 0) {
        *error = "graph '" + g.name + "': self-tests need an integer graph and one input each";
        return false;
      }
      std::vector<std::vector<uint8_t>> outputs(g.outputs.size());
      const GraphView gv = model_graph(m, gi);
      for (uint32_t vec = 0; vec < st.vector_count; ++vec) {
        for (size_t i = 0; i < g.inputs.size(); ++i) {
          const uint64_t n = model_value(m, gv.inputs[i]).bytes;
          if (st.inputs[i].size() != n * st.vector_count) {
            *error = "graph '" + g.name + "': self-test input " + std::to_string(i) + " holds " +
                     std::to_string(st.inputs[i].size()) + " bytes, expected " +
                     std::to_string(n * st.vector_count);
            return false;
          }
          std::memcpy(graph_input(m, state, gi, static_cast<uint32_t>(i)),
                      st.inputs[i].data() + vec * n, n);
        }
        graph_run(m, state, gi);
        for (size_t o = 0; o < g.outputs.size(); ++o) {
          const uint64_t n = model_value(m, gv.outputs[o]).bytes;
          const uint8_t* y =
              static_cast<const uint8_t*>(graph_output(m, state, gi, static_cast<uint32_t>(o)));
          outputs[o].insert(outputs[o].end(), y, y + n);
        }
      }
      uint8_t* rec = add_record(records, kSelftestRecordBytes);
      store_u32(rec + selftest_record::kGraph, gi);
      store_u32(rec + selftest_record::kVectorCount, st.vector_count);
      const std::string prefix = "selftest/" + g.name + "/" + std::to_string(si) + "/";
      for (size_t side = 0; side < 2; ++side) {
        const auto& ids = side == 0 ? g.inputs : g.outputs;
        uint8_t* slots =
            rec + (side == 0 ? selftest_record::kInputTensors : selftest_record::kOutputTensors);
        for (size_t i = 0; i < kMaxIo; ++i) {
          if (i >= ids.size()) {
            store_u32(slots + 4 * i, kNone);
            continue;
          }
          const Value& v = g.values[ids[i]];
          const uint32_t elements = v.dims[0] * v.dims[1] * v.dims[2];
          const std::vector<uint8_t>& src = side == 0 ? st.inputs[i] : outputs[i];
          store_u32(slots + 4 * i, static_cast<uint32_t>(tensors.size()));
          tensors.push_back(Tensor{prefix + (side == 0 ? "in" : "out") + std::to_string(i),
                                   v.dtype,
                                   {st.vector_count, elements},
                                   src});
        }
      }
      ++count;
    }
  }
  std::vector<uint8_t> final_file;
  if (!serialise(tensors, &records, count, &final_file, error)) return false;
  Model check{};
  std::vector<uint64_t> check_storage((final_file.size() + 7) / 8);
  std::memcpy(check_storage.data(), final_file.data(), final_file.size());
  {
    Error err{};
    if (model_load(reinterpret_cast<const uint8_t*>(check_storage.data()), final_file.size(),
                   &check, &err) != Status::kOk) {
      *error = std::string("the written file does not load: ") + err.message;
      return false;
    }
  }
  *out = std::move(final_file);
  return true;
}

bool write_file_atomic(const std::string& path, const std::vector<uint8_t>& bytes,
                       std::string* error) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) {
    *error = tmp + ": " + std::strerror(errno);
    return false;
  }
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size() &&
                  std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  std::fclose(f);
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    *error = path + ": " + std::strerror(errno);
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

std::vector<int8_t> pack_blocked_s8(const int8_t* row_major, uint32_t n, uint32_t k) {
  std::vector<int8_t> packed(static_cast<size_t>(format::blocked_bytes(n, k)));
  format::pack_blocked(row_major, n, k, packed.data());
  return packed;
}

}  // namespace dodont
