// The model file's constants and record layouts, mirroring models/FORMAT.md field for field.
// Writer, reader and inspector all use these, so the three cannot disagree.
#pragma once

#include <cstddef>
#include <cstdint>

namespace dodont::format {

inline constexpr uint8_t kMagic[4] = {'D', 'D', 'N', 'T'};
inline constexpr uint16_t kVersionMajor = 1;
// The newest minor this reader knows; the writer writes the lowest minor that holds a file's
// content (1.0 unless an op needs a later one, FORMAT.md §9).
inline constexpr uint16_t kVersionMinor = 2;
inline constexpr uint16_t kVersionMinor16x16 = 1;    // first minor with 16x16 fully_connected
inline constexpr uint16_t kVersionMinorBlocked = 2;  // first minor with s8_blocked weights
inline constexpr uint32_t kNone = 0xFFFFFFFFu;       // absent index

inline constexpr size_t kHeaderBytes = 64;
inline constexpr size_t kSectionEntryBytes = 32;
inline constexpr size_t kTensorRecordBytes = 96;
inline constexpr size_t kValueRecordBytes = 32;
inline constexpr size_t kOpRecordBytes = 64;
inline constexpr size_t kGraphRecordBytes = 96;
inline constexpr size_t kSelftestRecordBytes = 48;

inline constexpr size_t kDataAlignment = 64;    // tensor data and arena offsets
inline constexpr size_t kSectionAlignment = 8;  // every section offset
inline constexpr size_t kTensorNameBytes = 64;  // including the NUL padding
inline constexpr size_t kGraphNameBytes = 32;
inline constexpr size_t kMaxKeyBytes = 255;
inline constexpr size_t kMaxStringBytes = 65535;
inline constexpr uint32_t kMaxArrayCount = 1u << 20;
inline constexpr uint32_t kMaxSections = 64;
inline constexpr uint32_t kMaxGraphOps = 256;
inline constexpr uint32_t kMaxGraphValues = 256;
inline constexpr uint32_t kMaxIo = 4;  // graph inputs/outputs, op inputs
inline constexpr uint32_t kMaxSelftestVectors = 4096;
inline constexpr uint64_t kMaxValueElements = 1u << 24;
inline constexpr uint64_t kMaxTensorElements = 1ull << 32;

// Header field offsets (FORMAT.md §2).
namespace header {
inline constexpr size_t kMagic = 0, kVersionMajor = 4, kVersionMinor = 6, kHeaderBytes = 8,
                        kSectionCount = 12, kFileBytes = 16, kSectionTableOffset = 24, kCrc32c = 32,
                        kFlags = 36, kArenaBytes = 40;
}

// Section-table and record field offsets (FORMAT.md §3, §5.2-5.6). The loader reads and the writer
// writes every field at these names, so the two cannot drift apart; arrays are consecutive u32 from
// their offset.
namespace section_entry {  // §3, kSectionEntryBytes
inline constexpr size_t kKind = 0, kFlags = 4, kOffset = 8, kBytes = 16, kCount = 24;
}
namespace tensor_record {  // §5.2, kTensorRecordBytes
inline constexpr size_t kName = 0, kDtype = 64, kRank = 68, kDims = 72, kDataOffset = 88;
}
namespace value_record {  // §5.3, kValueRecordBytes
inline constexpr size_t kDtype = 0, kDims = 4, kZeroPoint = 16, kArenaOffset = 20, kGraph = 24,
                        kReserved = 28;
}
namespace op_record {  // §5.4, kOpRecordBytes
inline constexpr size_t kOp = 0, kInputCount = 4, kInputs = 8, kOutput = 24, kTensors = 28,
                        kActMin = 52, kActMax = 56, kStrideH = 60, kStrideW = 61, kPadH = 62,
                        kPadW = 63;
}
namespace graph_record {  // §5.5, kGraphRecordBytes
inline constexpr size_t kName = 0, kFirstOp = 32, kOpCount = 36, kFirstValue = 40, kValueCount = 44,
                        kInputCount = 48, kOutputCount = 52, kInputs = 56, kOutputs = 72,
                        kFlags = 88, kReserved = 92;
}
namespace selftest_record {  // §5.6, kSelftestRecordBytes
inline constexpr size_t kGraph = 0, kVectorCount = 4, kInputTensors = 8, kOutputTensors = 24,
                        kReserved = 40;
}

// Section kinds (FORMAT.md §4). Numbers are never reused.
enum class SectionKind : uint32_t {
  kMetadata = 1,
  kTensors = 2,
  kData = 3,
  kValues = 4,
  kOps = 5,
  kGraphs = 6,
  kSelftest = 7,
};
inline constexpr uint32_t kSectionKindCount = 8;  // one past the last known kind
inline constexpr uint32_t kSectionFlagOptional = 1u;

// Metadata value types (FORMAT.md §5.1).
enum class MetaType : uint32_t {
  kU32 = 1,
  kI32 = 2,
  kU64 = 3,
  kI64 = 4,
  kF32 = 5,
  kF64 = 6,
  kString = 7,
  kArray = 8,
};

// Element types of tensors and values (FORMAT.md §5.2).
enum class DType : uint32_t {
  kF32 = 1,
  kS8 = 2,
  kS16 = 3,
  kS32 = 4,
  kS64 = 5,
  // 16x8 fully_connected weights [N, K] stored with output channels in vector lanes (1.2):
  // [ceil(N/16)][ceil(K/4)][16][4], zero padded; element [n, k] at blocked_index(n, k, K).
  kS8Blocked = 6,
};

// The s8_blocked layout: 16 output channels a block (one 512-bit vector of int32 lanes), 4 inputs
// a group (the 4 bytes vpdpbusd and sdot sum into one lane).
inline constexpr uint32_t kBlockChannels = 16;
inline constexpr uint32_t kBlockTaps = 4;
constexpr uint64_t round_up(uint64_t x, uint64_t to) {
  return (x + to - 1) / to * to;
}
constexpr uint64_t blocked_index(uint64_t n, uint64_t k, uint64_t input_elements) {
  const uint64_t groups = round_up(input_elements, kBlockTaps) / kBlockTaps;
  return ((n / kBlockChannels * groups + k / kBlockTaps) * kBlockChannels + n % kBlockChannels) *
             kBlockTaps +
         k % kBlockTaps;
}
// Bytes of an s8_blocked [n, k] tensor, padding included.
constexpr uint64_t blocked_bytes(uint64_t n, uint64_t k) {
  return round_up(n, kBlockChannels) * round_up(k, kBlockTaps);
}
// Row-major s8 weights [n, k] into the caller's blocked_bytes(n, k) bytes at `out`, padding zero
// (the one packing loop: the writer's pack_blocked_s8 and the kernel harness use it).
inline void pack_blocked(const int8_t* row_major, uint64_t n, uint64_t k, int8_t* out) {
  for (uint64_t i = 0; i < blocked_bytes(n, k); ++i) out[i] = 0;
  for (uint64_t r = 0; r < n; ++r) {
    for (uint64_t c = 0; c < k; ++c) out[blocked_index(r, c, k)] = row_major[r * k + c];
  }
}

// Ops (FORMAT.md §7).
enum class OpType : uint32_t {
  kFullyConnected = 1,
  kConv2d = 2,
  kRelu = 3,
  kTanh = 4,
  kSigmoid = 5,
  kElu = 6,
  kConcat = 7,
  kRequantize = 8,
};
inline constexpr uint32_t kOpTypeCount = 9;  // one past the last known op

// Slots of an op record's tensor array (FORMAT.md §5.4).
enum OpTensorSlot : uint32_t {
  kSlotWeights = 0,
  kSlotBias = 1,
  kSlotMultiplier = 2,
  kSlotShift = 3,
  kSlotTable = 4,
  kSlotInputOffset = 5,
  kOpTensorSlots = 6,
};

inline constexpr uint32_t kGraphFlagFloat = 1u;

// Table sizes of the activation lookups (FORMAT.md §7).
inline constexpr uint32_t kTableEntriesS8 = 256;
inline constexpr uint32_t kTableEntriesS16 = 513;

// Requantisation domain (FORMAT.md §7).
inline constexpr int64_t kMultiplierMin = int64_t{1} << 30;
inline constexpr int64_t kMultiplierMax = (int64_t{1} << 31) - 1;
inline constexpr int32_t kShiftMin = 30;
inline constexpr int32_t kShiftMax = 62;
inline constexpr int64_t kAccBound16x8 = int64_t{1} << 47;  // |acc| must stay below
inline constexpr int64_t kAccBound8x8 = int64_t{1} << 31;
// 16x16 weights stop at +-32767 so that a pair of products (what vpmaddwd, vpdpwssd and two
// vmlal_s16 add into one int32 lane) stays below 2^31: 2 * 32767 * 32768 = 2^31 - 2^16.
inline constexpr int32_t kWeightMax16x16 = 32767;

// Bytes per element, 0 for an unknown dtype.
constexpr size_t dtype_size(uint32_t dtype) {
  switch (static_cast<DType>(dtype)) {
    case DType::kF32:
      return 4;
    case DType::kS8:
    case DType::kS8Blocked:
      return 1;
    case DType::kS16:
      return 2;
    case DType::kS32:
      return 4;
    case DType::kS64:
      return 8;
  }
  return 0;
}

// Bytes of a tensor's data: elements x dtype size, but an s8_blocked tensor (rank 2) holds its
// padding too.
constexpr uint64_t tensor_bytes(uint32_t dtype, uint64_t elements, const uint32_t* dims) {
  return dtype == static_cast<uint32_t>(DType::kS8Blocked) ? blocked_bytes(dims[0], dims[1])
                                                           : elements * dtype_size(dtype);
}

// Human-readable names, for messages and the inspector ("?" when unknown).
const char* dtype_name(uint32_t dtype);
const char* op_name(uint32_t op);
const char* section_name(uint32_t kind);

// Little-endian byte loads and stores: every field of the file is read through these.
inline uint16_t load_u16(const uint8_t* p) {
  return static_cast<uint16_t>(p[0] | (p[1] << 8));
}
inline uint32_t load_u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
inline uint64_t load_u64(const uint8_t* p) {
  return static_cast<uint64_t>(load_u32(p)) | (static_cast<uint64_t>(load_u32(p + 4)) << 32);
}
inline int32_t load_i32(const uint8_t* p) {
  return static_cast<int32_t>(load_u32(p));
}
inline int64_t load_i64(const uint8_t* p) {
  return static_cast<int64_t>(load_u64(p));
}
inline void store_u16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
inline void store_u32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
inline void store_u64(uint8_t* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}

// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78). Pass the previous result to continue.
uint32_t crc32c(const uint8_t* data, size_t size, uint32_t crc = 0);

}  // namespace dodont::format
