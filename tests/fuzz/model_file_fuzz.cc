// libFuzzer target: any bytes through the loader, and any file that loads runs every graph and
// its self-tests: nothing may crash, overflow or read out of bounds.
//
// The mutator is structure-aware: half the time it sets one field of the header, the section
// table or a record (the named offsets of model_file.h) to an edge value and recomputes the
// CRC-32C, so the edit passes the checksum and reaches that field's own check (FORMAT.md §8);
// otherwise libFuzzer's byte mutations. A file whose checksum is wrong is loaded a second time
// with the check off, so byte mutations reach every check too.
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>

#include "dodont/model_file.h"
#include "dodont/runtime.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

namespace {

using namespace dodont::format;

struct Field {
  size_t offset, bytes;
};

// The fields of one record kind, arrays as their elements.
std::vector<Field> record_fields(uint32_t kind) {
  std::vector<Field> f;
  auto array = [&](size_t at, size_t n, size_t bytes) {
    for (size_t i = 0; i < n; ++i) f.push_back({at + i * bytes, bytes});
  };
  switch (static_cast<SectionKind>(kind)) {
    case SectionKind::kTensors:
      f = {{tensor_record::kName, 1},
           {tensor_record::kDtype, 4},
           {tensor_record::kRank, 4},
           {tensor_record::kDataOffset, 8}};
      array(tensor_record::kDims, 4, 4);
      break;
    case SectionKind::kValues:
      f = {{value_record::kDtype, 4},
           {value_record::kZeroPoint, 4},
           {value_record::kArenaOffset, 4},
           {value_record::kGraph, 4},
           {value_record::kReserved, 4}};
      array(value_record::kDims, 3, 4);
      break;
    case SectionKind::kOps:
      f = {{op_record::kOp, 4},      {op_record::kInputCount, 4}, {op_record::kOutput, 4},
           {op_record::kActMin, 4},  {op_record::kActMax, 4},     {op_record::kStrideH, 1},
           {op_record::kStrideW, 1}, {op_record::kPadH, 1},       {op_record::kPadW, 1}};
      array(op_record::kInputs, kMaxIo, 4);
      array(op_record::kTensors, kOpTensorSlots, 4);
      break;
    case SectionKind::kGraphs:
      f = {{graph_record::kName, 1},        {graph_record::kFirstOp, 4},
           {graph_record::kOpCount, 4},     {graph_record::kFirstValue, 4},
           {graph_record::kValueCount, 4},  {graph_record::kInputCount, 4},
           {graph_record::kOutputCount, 4}, {graph_record::kFlags, 4},
           {graph_record::kReserved, 4}};
      array(graph_record::kInputs, kMaxIo, 4);
      array(graph_record::kOutputs, kMaxIo, 4);
      break;
    case SectionKind::kSelftest:
      f = {{selftest_record::kGraph, 4},
           {selftest_record::kVectorCount, 4},
           {selftest_record::kReserved, 8}};
      array(selftest_record::kInputTensors, kMaxIo, 4);
      array(selftest_record::kOutputTensors, kMaxIo, 4);
      break;
    default:
      break;
  }
  return f;
}

size_t record_bytes(uint32_t kind) {
  switch (static_cast<SectionKind>(kind)) {
    case SectionKind::kTensors:
      return kTensorRecordBytes;
    case SectionKind::kValues:
      return kValueRecordBytes;
    case SectionKind::kOps:
      return kOpRecordBytes;
    case SectionKind::kGraphs:
      return kGraphRecordBytes;
    case SectionKind::kSelftest:
      return kSelftestRecordBytes;
    default:
      return 0;
  }
}

uint64_t load_le(const uint8_t* p, size_t bytes) {
  uint64_t v = 0;
  for (size_t i = 0; i < bytes; ++i) v |= uint64_t{p[i]} << (8 * i);
  return v;
}
void store_le(uint8_t* p, size_t bytes, uint64_t v) {
  for (size_t i = 0; i < bytes; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}

// Every field of the file that the header and section table let us find (bounds-checked: the
// bytes may be anything).
std::vector<Field> file_fields(const uint8_t* data, size_t size) {
  std::vector<Field> out = {{header::kVersionMajor, 2}, {header::kVersionMinor, 2},
                            {header::kHeaderBytes, 4},  {header::kSectionCount, 4},
                            {header::kFileBytes, 8},    {header::kSectionTableOffset, 8},
                            {header::kFlags, 4},        {header::kArenaBytes, 8}};
  const uint64_t table = load_le(data + header::kSectionTableOffset, 8);
  const uint64_t count = load_le(data + header::kSectionCount, 4);
  for (uint64_t i = 0; i < count && i < kMaxSections; ++i) {
    const uint64_t e = table + i * kSectionEntryBytes;
    if (table > size || e + kSectionEntryBytes > size) break;
    for (Field f : {Field{section_entry::kKind, 4}, Field{section_entry::kFlags, 4},
                    Field{section_entry::kOffset, 8}, Field{section_entry::kBytes, 8},
                    Field{section_entry::kCount, 8}}) {
      out.push_back({e + f.offset, f.bytes});
    }
    const uint32_t kind = static_cast<uint32_t>(load_le(data + e + section_entry::kKind, 4));
    const uint64_t at = load_le(data + e + section_entry::kOffset, 8);
    const uint64_t records = load_le(data + e + section_entry::kCount, 8);
    const size_t rb = record_bytes(kind);
    if (rb == 0 || at > size) continue;
    for (uint64_t r = 0; r < records && r < 4096 && at + (r + 1) * rb <= size; ++r) {
      for (const Field& f : record_fields(kind)) out.push_back({at + r * rb + f.offset, f.bytes});
    }
  }
  return out;
}

void recompute_crc(uint8_t* data, size_t size) {  // as the loader: the CRC field counted as 0
  const uint8_t zero[4] = {0, 0, 0, 0};
  uint32_t crc = crc32c(data, header::kCrc32c);
  crc = crc32c(zero, 4, crc);
  crc = crc32c(data + header::kCrc32c + 4, size - header::kCrc32c - 4, crc);
  store_le(data + header::kCrc32c, 4, crc);
}

}  // namespace

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size,
                                          unsigned int seed) {
  std::minstd_rand rng(seed);
  if (rng() % 2 == 0 || size < kHeaderBytes) return LLVMFuzzerMutate(data, size, max_size);
  const std::vector<Field> fields = file_fields(data, size);
  const Field f = fields[rng() % fields.size()];
  if (f.offset + f.bytes > size) return LLVMFuzzerMutate(data, size, max_size);
  const uint64_t old = load_le(data + f.offset, f.bytes);
  const uint64_t top = f.bytes == 8 ? ~uint64_t{0} : (uint64_t{1} << (8 * f.bytes)) - 1;
  const uint64_t edges[] = {0,
                            1,
                            old + 1,
                            old - 1,
                            top,
                            top >> 1,
                            (top >> 1) + 1,
                            255,
                            256,
                            65536,
                            old ^ (uint64_t{1} << (rng() % (8 * f.bytes)))};
  store_le(data + f.offset, f.bytes, edges[rng() % (sizeof edges / sizeof edges[0])]);
  recompute_crc(data, size);
  return size;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace dodont;
  std::vector<uint64_t> words(size / 8 + 1);
  if (size) std::memcpy(words.data(), data, size);
  const uint8_t* bytes = reinterpret_cast<const uint8_t*>(words.data());
  Model m;
  Error err;
  LoadOptions options;
  Status st = model_load(bytes, size, &m, &err, options);
  if (st == Status::kBadChecksum) {
    options.verify_checksum = false;
    st = model_load(bytes, size, &m, &err, options);
  }
  if (st != Status::kOk) return 0;
  if (m.arena_bytes > (64u << 20)) return 0;
  std::vector<uint64_t> arena_words(m.arena_bytes / 8 + 16);
  uint8_t* arena =
      reinterpret_cast<uint8_t*>((reinterpret_cast<uintptr_t>(arena_words.data()) + 63) / 64 * 64);
  State s;
  if (state_init(m, arena, m.arena_bytes, KernelChoice::kAuto, &s, &err) != Status::kOk) return 0;
  for (uint32_t g = 0; g < m.graph_count; ++g) graph_run(m, s, g);
  model_selftest(m, s, &err);
  for (uint32_t i = 0; i < m.metadata_count; ++i) model_meta(m, i);
  return 0;
}
