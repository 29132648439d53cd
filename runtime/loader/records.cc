// Decoding of the file's records into views, and lookups by name. Callers pass indices below the
// model's counts; the loader has checked every record before any of these is used.
#include <cstring>

#include "dodont/runtime.h"
#include "loader/records.h"

namespace dodont {

using namespace format;

namespace {

const uint8_t* record(const Model& m, SectionKind kind, size_t record_bytes, uint32_t index) {
  return m.sections[static_cast<uint32_t>(kind)] + static_cast<uint64_t>(index) * record_bytes;
}

// Bytewise comparison of a NUL-padded field with a NUL-terminated string (strcmp order).
int compare_name(const uint8_t* field, size_t field_bytes, const char* name) {
  for (size_t i = 0; i < field_bytes; ++i) {
    const uint8_t a = field[i];
    const uint8_t b = static_cast<uint8_t>(name[i]);
    if (a != b) return a < b ? -1 : 1;
    if (a == 0) return 0;
  }
  return name[field_bytes] == '\0' ? 0 : -1;
}

}  // namespace

TensorView model_tensor(const Model& m, uint32_t index) {
  const uint8_t* r = record(m, SectionKind::kTensors, kTensorRecordBytes, index);
  TensorView t{};
  std::memcpy(t.name, r + tensor_record::kName, kTensorNameBytes);
  t.name[kTensorNameBytes - 1] = '\0';
  t.dtype = load_u32(r + tensor_record::kDtype);
  t.rank = load_u32(r + tensor_record::kRank);
  t.elements = 1;
  for (uint32_t d = 0; d < 4; ++d) {
    t.dims[d] = load_u32(r + tensor_record::kDims + 4 * d);
    if (d < t.rank) t.elements *= t.dims[d];
  }
  t.bytes = tensor_bytes(t.dtype, t.elements, t.dims);
  t.file_offset = m.section_offsets[static_cast<uint32_t>(SectionKind::kData)] +
                  load_u64(r + tensor_record::kDataOffset);
  t.data = m.file + t.file_offset;
  return t;
}

ValueView model_value(const Model& m, uint32_t index) {
  const uint8_t* r = record(m, SectionKind::kValues, kValueRecordBytes, index);
  ValueView v{};
  v.dtype = load_u32(r + value_record::kDtype);
  for (uint32_t d = 0; d < 3; ++d) v.dims[d] = load_u32(r + value_record::kDims + 4 * d);
  v.zero_point = load_i32(r + value_record::kZeroPoint);
  v.arena_offset = load_u32(r + value_record::kArenaOffset);
  v.graph = load_u32(r + value_record::kGraph);
  v.elements = uint64_t{v.dims[0]} * v.dims[1] * v.dims[2];
  v.bytes = v.elements * dtype_size(v.dtype);
  return v;
}

OpView model_op(const Model& m, uint32_t index) {
  const uint8_t* r = record(m, SectionKind::kOps, kOpRecordBytes, index);
  OpView o{};
  o.op = load_u32(r + op_record::kOp);
  o.input_count = load_u32(r + op_record::kInputCount);
  for (uint32_t i = 0; i < kMaxIo; ++i) o.inputs[i] = load_u32(r + op_record::kInputs + 4 * i);
  o.output = load_u32(r + op_record::kOutput);
  for (uint32_t i = 0; i < kOpTensorSlots; ++i)
    o.tensors[i] = load_u32(r + op_record::kTensors + 4 * i);
  o.act_min = load_i32(r + op_record::kActMin);
  o.act_max = load_i32(r + op_record::kActMax);
  o.stride_h = r[op_record::kStrideH];
  o.stride_w = r[op_record::kStrideW];
  o.pad_h = r[op_record::kPadH];
  o.pad_w = r[op_record::kPadW];
  return o;
}

GraphView model_graph(const Model& m, uint32_t index) {
  const uint8_t* r = record(m, SectionKind::kGraphs, kGraphRecordBytes, index);
  GraphView g{};
  std::memcpy(g.name, r + graph_record::kName, kGraphNameBytes);
  g.name[kGraphNameBytes - 1] = '\0';
  g.first_op = load_u32(r + graph_record::kFirstOp);
  g.op_count = load_u32(r + graph_record::kOpCount);
  g.first_value = load_u32(r + graph_record::kFirstValue);
  g.value_count = load_u32(r + graph_record::kValueCount);
  g.input_count = load_u32(r + graph_record::kInputCount);
  g.output_count = load_u32(r + graph_record::kOutputCount);
  for (uint32_t i = 0; i < kMaxIo; ++i) {
    g.inputs[i] = load_u32(r + graph_record::kInputs + 4 * i);
    g.outputs[i] = load_u32(r + graph_record::kOutputs + 4 * i);
  }
  g.flags = load_u32(r + graph_record::kFlags);
  return g;
}

SelftestView model_selftest(const Model& m, uint32_t index) {
  const uint8_t* r = record(m, SectionKind::kSelftest, kSelftestRecordBytes, index);
  SelftestView s{};
  s.graph = load_u32(r + selftest_record::kGraph);
  s.vector_count = load_u32(r + selftest_record::kVectorCount);
  for (uint32_t i = 0; i < kMaxIo; ++i) {
    s.input_tensors[i] = load_u32(r + selftest_record::kInputTensors + 4 * i);
    s.output_tensors[i] = load_u32(r + selftest_record::kOutputTensors + 4 * i);
  }
  return s;
}

bool meta_decode(const uint8_t* p, uint64_t remaining, MetaView* out, uint64_t* entry_bytes) {
  // key_bytes, key, type
  if (remaining < 8) return false;
  const uint32_t key_bytes = load_u32(p);
  if (key_bytes > remaining - 8) return false;
  uint64_t at = 4 + uint64_t{key_bytes};
  MetaView v{};
  v.key = p + 4;
  v.key_bytes = key_bytes;
  v.type = load_u32(p + at);
  at += 4;
  uint64_t value_bytes = 0;
  const auto scalar_size = [](uint32_t type) -> uint64_t {
    switch (static_cast<MetaType>(type)) {
      case MetaType::kU32:
      case MetaType::kI32:
      case MetaType::kF32:
        return 4;
      case MetaType::kU64:
      case MetaType::kI64:
      case MetaType::kF64:
        return 8;
      default:
        return 0;
    }
  };
  if (v.type == static_cast<uint32_t>(MetaType::kString)) {
    if (remaining - at < 4) return false;
    v.count = load_u32(p + at);
    at += 4;
    value_bytes = v.count;
  } else if (v.type == static_cast<uint32_t>(MetaType::kArray)) {
    if (remaining - at < 8) return false;
    v.array_type = load_u32(p + at);
    v.count = load_u32(p + at + 4);
    at += 8;
    if (v.array_type == static_cast<uint32_t>(MetaType::kString)) {
      // an array of strings: each element is u32 length + bytes
      uint64_t walk = at;
      for (uint32_t i = 0; i < v.count; ++i) {
        if (remaining - walk < 4) return false;
        const uint32_t len = load_u32(p + walk);
        if (len > remaining - walk - 4) return false;
        walk += 4 + uint64_t{len};
      }
      value_bytes = walk - at;
    } else {
      const uint64_t size = scalar_size(v.array_type);
      if (size == 0) return false;
      value_bytes = size * v.count;
    }
  } else {
    value_bytes = scalar_size(v.type);
    if (value_bytes == 0) return false;
    v.count = 1;
  }
  if (value_bytes > remaining - at) return false;
  v.value = p + at;
  v.raw = p + 8 + key_bytes;
  v.raw_bytes = at + value_bytes - 8 - key_bytes;
  *out = v;
  *entry_bytes = at + value_bytes;
  return true;
}

MetaView model_meta(const Model& m, uint32_t index) {
  const uint8_t* p = m.sections[static_cast<uint32_t>(SectionKind::kMetadata)];
  uint64_t remaining = m.section_bytes[static_cast<uint32_t>(SectionKind::kMetadata)];
  MetaView v{};
  uint64_t bytes = 0;
  for (uint32_t i = 0; i <= index; ++i) {
    if (!meta_decode(p, remaining, &v, &bytes)) return MetaView{};
    p += bytes;
    remaining -= bytes;
  }
  return v;
}

uint32_t model_find_tensor(const Model& m, const char* name) {
  // tensor records are sorted by name (FORMAT.md §5.2): binary search
  const uint8_t* base = m.sections[static_cast<uint32_t>(SectionKind::kTensors)];
  uint32_t lo = 0, hi = m.tensor_count;
  while (lo < hi) {
    const uint32_t mid = lo + (hi - lo) / 2;
    const int c = compare_name(base + uint64_t{mid} * kTensorRecordBytes, kTensorNameBytes, name);
    if (c == 0) return mid;
    if (c < 0) {
      lo = mid + 1;
    } else {
      hi = mid;
    }
  }
  return kNone;
}

uint32_t model_find_graph(const Model& m, const char* name) {
  const uint8_t* base = m.sections[static_cast<uint32_t>(SectionKind::kGraphs)];
  for (uint32_t g = 0; g < m.graph_count; ++g) {
    if (compare_name(base + uint64_t{g} * kGraphRecordBytes, kGraphNameBytes, name) == 0) return g;
  }
  return kNone;
}

uint32_t model_find_meta(const Model& m, const char* key) {
  const size_t key_bytes = std::strlen(key);
  const uint8_t* p = m.sections[static_cast<uint32_t>(SectionKind::kMetadata)];
  uint64_t remaining = m.section_bytes[static_cast<uint32_t>(SectionKind::kMetadata)];
  for (uint32_t i = 0; i < m.metadata_count; ++i) {
    MetaView v{};
    uint64_t bytes = 0;
    if (!meta_decode(p, remaining, &v, &bytes)) return kNone;
    if (v.key_bytes == key_bytes && std::memcmp(v.key, key, key_bytes) == 0) return i;
    p += bytes;
    remaining -= bytes;
  }
  return kNone;
}

bool model_meta_u32(const Model& m, const char* key, uint32_t* out) {
  const uint32_t i = model_find_meta(m, key);
  if (i == kNone) return false;
  const MetaView v = model_meta(m, i);
  if (v.type != static_cast<uint32_t>(MetaType::kU32)) return false;
  *out = load_u32(v.value);
  return true;
}

bool model_meta_i64(const Model& m, const char* key, int64_t* out) {
  const uint32_t i = model_find_meta(m, key);
  if (i == kNone) return false;
  const MetaView v = model_meta(m, i);
  if (v.type != static_cast<uint32_t>(MetaType::kI64)) return false;
  *out = load_i64(v.value);
  return true;
}

bool model_meta_string(const Model& m, const char* key, const char** out, uint32_t* bytes) {
  const uint32_t i = model_find_meta(m, key);
  if (i == kNone) return false;
  const MetaView v = model_meta(m, i);
  if (v.type != static_cast<uint32_t>(MetaType::kString)) return false;
  *out = reinterpret_cast<const char*>(v.value);
  *bytes = v.count;
  return true;
}

}  // namespace dodont
