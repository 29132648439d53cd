// The loader: valid files load; every kind of defect gets its own status and a message that says
// where; no mutation of a valid file crashes it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "dodont/runtime.h"
#include "support/model_builders.h"

namespace dodont {
namespace {

using namespace format;

// An 8-byte-aligned copy of a file that tests can damage.
struct File {
  explicit File(const std::vector<uint8_t>& b) : size(b.size()), words((b.size() + 7) / 8 + 1) {
    std::memcpy(words.data(), b.data(), b.size());
  }
  uint8_t* bytes() { return reinterpret_cast<uint8_t*>(words.data()); }
  void resize(size_t n) {
    words.resize(n / 8 + 2, 0);
    size = n;
  }
  // Recomputes the CRC so a test reaches the check after it.
  void recrc() {
    store_u32(bytes() + header::kCrc32c, 0);
    store_u32(bytes() + header::kCrc32c, crc32c(bytes(), size));
  }
  Status load(Model* m = nullptr, Error* err = nullptr) {
    Model local;
    Error e;
    return model_load(bytes(), size, m ? m : &local, err ? err : &e);
  }
  size_t size;
  std::vector<uint64_t> words;
};

class ModelFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    golden_ = testing::golden_every_op();
    file_ = std::make_unique<File>(golden_);
    Error err;
    ASSERT_EQ(file_->load(&model_, &err), Status::kOk) << err.message;
  }
  uint64_t section(SectionKind k) const { return model_.section_offsets[static_cast<uint32_t>(k)]; }
  // Loads a damaged copy (CRC fixed) and returns its status and message.
  Status damaged(uint64_t offset, const void* bytes, size_t n, std::string* message = nullptr) {
    File f(golden_);
    std::memcpy(f.bytes() + offset, bytes, n);
    f.recrc();
    Model m;
    Error err;
    const Status s = f.load(&m, &err);
    if (message) *message = err.message;
    EXPECT_NE(std::string(err.message), "") << "a defect must come with a message";
    return s;
  }
  Status damaged_u32(uint64_t offset, uint32_t v, std::string* message = nullptr) {
    uint8_t b[4];
    store_u32(b, v);
    return damaged(offset, b, 4, message);
  }
  uint32_t find_tensor(const char* name) {
    const uint32_t t = model_find_tensor(model_, name);
    EXPECT_NE(t, kNone) << name;
    return t;
  }
  uint64_t tensor_record(uint32_t t) const {
    return section(SectionKind::kTensors) + uint64_t{t} * kTensorRecordBytes;
  }
  uint64_t op_record(uint32_t o) const {
    return section(SectionKind::kOps) + uint64_t{o} * kOpRecordBytes;
  }
  uint64_t value_record(uint32_t v) const {
    return section(SectionKind::kValues) + uint64_t{v} * kValueRecordBytes;
  }

  std::vector<uint8_t> golden_;
  std::unique_ptr<File> file_;  // the bytes model_ views
  Model model_{};
};

TEST_F(ModelFileTest, ValidFileLoadsWithItsRecords) {
  EXPECT_EQ(model_.version_major, 1);
  EXPECT_EQ(model_.graph_count, 2u);
  EXPECT_NE(model_find_graph(model_, "safety"), kNone);
  EXPECT_NE(model_find_graph(model_, "policy"), kNone);
  EXPECT_EQ(model_find_graph(model_, "phi"), kNone);
  EXPECT_GT(model_.arena_bytes, 0u);
  const char* kind = nullptr;
  uint32_t bytes = 0;
  ASSERT_TRUE(model_meta_string(model_, "dodont.kind", &kind, &bytes));
  EXPECT_EQ(std::string(kind, bytes), "deployable");
  uint32_t u;
  EXPECT_FALSE(model_meta_u32(model_, "dodont.kind", &u));  // wrong type
  EXPECT_FALSE(model_meta_u32(model_, "no.such.key", &u));
}

TEST_F(ModelFileTest, RejectsTooSmallAndMisaligned) {
  File f(golden_);
  Model m;
  Error err;
  EXPECT_EQ(model_load(f.bytes(), 10, &m, &err), Status::kTooSmall);
  EXPECT_EQ(model_load(nullptr, 0, &m, &err), Status::kTooSmall);
  std::vector<uint64_t> shifted(golden_.size() / 8 + 2);
  uint8_t* odd = reinterpret_cast<uint8_t*>(shifted.data()) + 4;
  std::memcpy(odd, golden_.data(), golden_.size());
  EXPECT_EQ(model_load(odd, golden_.size(), &m, &err), Status::kMisalignedBuffer);
}

TEST_F(ModelFileTest, RejectsBadMagicAndUnknownMajorVersion) {
  EXPECT_EQ(damaged(0, "GGUF", 4), Status::kBadMagic);
  std::string msg;
  const uint8_t v2[2] = {2, 0};
  EXPECT_EQ(damaged(header::kVersionMajor, v2, 2, &msg), Status::kUnsupportedVersion);
  EXPECT_NE(msg.find("2.0"), std::string::npos) << msg;
}

TEST_F(ModelFileTest, AcceptsANewerMinorVersion) {
  File f(golden_);
  store_u16(f.bytes() + header::kVersionMinor, 7);
  f.recrc();
  Model m;
  EXPECT_EQ(f.load(&m), Status::kOk);
  EXPECT_EQ(m.version_minor, 7);
}

TEST_F(ModelFileTest, RejectsTruncationAndTrailingBytes) {
  File f(golden_);
  Model m;
  Error err;
  EXPECT_EQ(model_load(f.bytes(), golden_.size() - 1, &m, &err), Status::kSizeMismatch);
  EXPECT_NE(std::string(err.message).find("truncated"), std::string::npos) << err.message;
  f.resize(golden_.size() + 1);
  EXPECT_EQ(f.load(), Status::kSizeMismatch);
}

// §1: every byte belongs to the header, the table, a section or the zero padding that aligns the
// next section. Zero bytes appended after the last section (file_bytes and CRC made to match) are
// none of these.
TEST_F(ModelFileTest, RejectsBytesAfterTheLastSection) {
  File f(golden_);
  f.resize(golden_.size() + 128);
  std::memset(f.bytes() + golden_.size(), 0, 128);
  store_u64(f.bytes() + header::kFileBytes, f.size);
  f.recrc();
  Model m;
  Error err;
  EXPECT_EQ(f.load(&m, &err), Status::kBadSection);
  EXPECT_NE(std::string(err.message).find("128 bytes after the last section"), std::string::npos)
      << err.message;
}

TEST_F(ModelFileTest, RejectsCorruptionThroughTheChecksum) {
  File f(golden_);
  f.bytes()[golden_.size() - 1] ^= 0x10;  // last byte of tensor data
  Error err;
  EXPECT_EQ(f.load(nullptr, &err), Status::kBadChecksum);
  EXPECT_NE(std::string(err.message).find("CRC"), std::string::npos);
  // the same bytes load when the caller skips the checksum (fuzzing, repair tools)
  Model m;
  LoadOptions no_crc;
  no_crc.verify_checksum = false;
  EXPECT_EQ(model_load(f.bytes(), f.size, &m, &err, no_crc), Status::kOk) << err.message;
}

TEST_F(ModelFileTest, RejectsABadSectionTable) {
  EXPECT_EQ(damaged_u32(header::kSectionCount, 0), Status::kBadSectionTable);
  EXPECT_EQ(damaged_u32(header::kSectionCount, 1000), Status::kBadSectionTable);
  uint8_t big[8];
  store_u64(big, ~uint64_t{0} - 8);  // offset + size overflows
  EXPECT_EQ(damaged(header::kSectionTableOffset, big, 8), Status::kBadSectionTable);
}

TEST_F(ModelFileTest, RejectsBadSections) {
  const uint64_t first_entry = kHeaderBytes;
  uint8_t far[8];
  store_u64(far, golden_.size() + 64);
  EXPECT_EQ(damaged(first_entry + 8, far, 8), Status::kBadSection);
  EXPECT_EQ(damaged_u32(first_entry, 99), Status::kBadSection);  // unknown, not optional
  // the second entry claims the first's kind: a duplicate
  File f(golden_);
  const uint32_t kind0 = load_u32(f.bytes() + first_entry);
  EXPECT_EQ(damaged_u32(first_entry + kSectionEntryBytes, kind0), Status::kBadSection);
}

TEST_F(ModelFileTest, SkipsAnUnknownOptionalSection) {
  // move the section table to the end, add an optional section of an unknown kind after it
  File f(golden_);
  const uint32_t count = load_u32(f.bytes() + header::kSectionCount);
  std::vector<uint8_t> table(f.bytes() + kHeaderBytes,
                             f.bytes() + kHeaderBytes + count * kSectionEntryBytes);
  std::memset(f.bytes() + kHeaderBytes, 0, table.size());
  const size_t table_at = (golden_.size() + 7) / 8 * 8;
  const size_t extra_at = table_at + (count + 1) * kSectionEntryBytes;
  f.resize(extra_at + 16);
  std::memset(f.bytes() + golden_.size(), 0, f.size - golden_.size());
  std::memcpy(f.bytes() + table_at, table.data(), table.size());
  uint8_t* e = f.bytes() + table_at + count * kSectionEntryBytes;
  store_u32(e, 200);
  store_u32(e + 4, kSectionFlagOptional);
  store_u64(e + 8, extra_at);
  store_u64(e + 16, 16);
  store_u64(e + 24, 1);
  std::memset(f.bytes() + extra_at, 0xAB, 16);
  store_u32(f.bytes() + header::kSectionCount, count + 1);
  store_u64(f.bytes() + header::kSectionTableOffset, table_at);
  store_u64(f.bytes() + header::kFileBytes, f.size);
  f.recrc();
  Error err;
  EXPECT_EQ(f.load(nullptr, &err), Status::kOk) << err.message;
  store_u32(e + 4, 0);  // the same section, required: rejected
  f.recrc();
  EXPECT_EQ(f.load(), Status::kBadSection);
}

TEST_F(ModelFileTest, RejectsNonZeroPadding) {
  // the byte before the data section is padding in files from the writer
  const uint64_t data = section(SectionKind::kData);
  File f(golden_);
  ASSERT_EQ(f.bytes()[data - 1], 0);
  const uint8_t x = 1;
  EXPECT_EQ(damaged(data - 1, &x, 1), Status::kBadSection);
}

TEST_F(ModelFileTest, RejectsBadMetadata) {
  const uint64_t meta = section(SectionKind::kMetadata);
  EXPECT_EQ(damaged_u32(meta, 100000), Status::kBadMetadata);  // key longer than the section
  const uint8_t upper = 'D';
  EXPECT_EQ(damaged(meta + 4, &upper, 1), Status::kBadMetadata);  // 'Dodont.kind'
  const uint8_t late = 'z';
  EXPECT_EQ(damaged(meta + 4, &late, 1), Status::kBadMetadata);  // 'zodont.kind': out of order
  EXPECT_EQ(damaged_u32(meta + 4 + load_u32(golden_.data() + meta), 42), Status::kBadMetadata);
}

TEST_F(ModelFileTest, RejectsBadTensors) {
  const uint32_t t = find_tensor("safety/fc0.weight");
  const uint64_t r = tensor_record(t);
  std::string msg;
  EXPECT_EQ(damaged_u32(r + 64, 9), Status::kBadTensor);  // dtype
  EXPECT_EQ(damaged_u32(r + 68, 5), Status::kBadTensor);  // rank
  EXPECT_EQ(damaged_u32(r + 72, 0), Status::kBadTensor);  // zero dim
  EXPECT_EQ(damaged_u32(r + 84, 3), Status::kBadTensor);  // dim beyond rank
  EXPECT_EQ(damaged_u32(r + 88, load_u32(golden_.data() + r + 88) + 1, &msg), Status::kBadTensor);
  EXPECT_NE(msg.find("safety/fc0.weight"), std::string::npos) << msg;
  const uint8_t bad_name[2] = {' ', 0};
  EXPECT_EQ(damaged(r, bad_name, 2), Status::kBadTensor);
  const uint8_t first = 'a';  // 'aafety/...' sorts before its predecessor
  EXPECT_EQ(damaged(r, &first, 1), Status::kBadTensor);
}

TEST_F(ModelFileTest, RejectsQuantisationOutsideTheDomain) {
  const TensorView mult = model_tensor(model_, find_tensor("safety/fc0.multiplier"));
  const TensorView shift = model_tensor(model_, find_tensor("safety/fc0.shift"));
  std::string msg;
  EXPECT_EQ(damaged_u32(mult.file_offset, 5, &msg), Status::kBadQuantization);
  EXPECT_NE(msg.find("graph 'safety'"), std::string::npos) << msg;
  EXPECT_EQ(damaged_u32(shift.file_offset + 4, 63), Status::kBadQuantization);
  EXPECT_EQ(damaged_u32(shift.file_offset, 29), Status::kBadQuantization);
  const TensorView w = model_tensor(model_, find_tensor("safety/fc0.weight"));
  const uint8_t minus128 = 0x80;
  EXPECT_EQ(damaged(w.file_offset + 3, &minus128, 1), Status::kBadQuantization);
}

TEST_F(ModelFileTest, RejectsAnAccumulatorThatCouldOverflow) {
  const TensorView b16 = model_tensor(model_, find_tensor("safety/fc0.bias"));
  uint8_t big[8];
  store_u64(big, uint64_t{1} << 47);
  EXPECT_EQ(damaged(b16.file_offset, big, 8), Status::kAccumulatorOverflow);
  store_u64(big, (uint64_t{1} << 47) - 1000);  // bias fits, bias + weights do not
  EXPECT_EQ(damaged(b16.file_offset, big, 8), Status::kAccumulatorOverflow);
  const TensorView b8 = model_tensor(model_, find_tensor("safety/fc2.bias"));
  EXPECT_EQ(damaged_u32(b8.file_offset, INT32_MAX - 10), Status::kAccumulatorOverflow);
}

// Format 1.1: 16x16 fully connected layers (int16 weights) in the mixed-precision golden policy.
// Loads `golden` with n bytes at byte `at` of tensor `tensor`'s data replaced (nothing when tensor
// is null) and the header's minor version set to `minor`.
Status load_damaged(const std::vector<uint8_t>& golden, const char* tensor, uint64_t at,
                    const void* bytes, size_t n, uint16_t minor, std::string* message) {
  File f(golden);
  Model m;
  EXPECT_EQ(f.load(&m), Status::kOk);
  if (tensor) {
    const uint32_t t = model_find_tensor(m, tensor);
    EXPECT_NE(t, kNone) << tensor;
    std::memcpy(f.bytes() + model_tensor(m, t).file_offset + at, bytes, n);
  }
  store_u16(f.bytes() + header::kVersionMinor, minor);
  f.recrc();
  Error err;
  const Status s = f.load(&m, &err);
  if (message) *message = err.message;
  return s;
}

// What the writer says of a one-layer 8x8 graph whose weights [1, 2] are `weights` of `dtype`.
std::string finish_8x8_layer(DType dtype, const void* weights) {
  ModelWriter w;
  const uint32_t g = w.add_graph("safety", false);
  const uint32_t x = w.add_value(g, DType::kS8, {1, 1, 2});
  const uint32_t y = w.add_value(g, DType::kS8, {1, 1, 1});
  OpSpec op{OpType::kFullyConnected, {x}, y};
  const int32_t bias = 0, mult = 1 << 30, shift = 30;
  op.tensors[kSlotWeights] = w.add_tensor("safety/fc0.weight", dtype, {1, 2}, weights);
  op.tensors[kSlotBias] = w.add_tensor("safety/fc0.bias", DType::kS32, {1}, &bias);
  op.tensors[kSlotMultiplier] = w.add_tensor("safety/fc0.multiplier", DType::kS32, {1}, &mult);
  op.tensors[kSlotShift] = w.add_tensor("safety/fc0.shift", DType::kS32, {1}, &shift);
  op.act_min = -128;
  op.act_max = 127;
  w.add_op(g, op);
  w.set_graph_io(g, {x}, {y});
  std::vector<uint8_t> bytes;
  std::string error;
  EXPECT_FALSE(w.finish(&bytes, &error));
  return error;
}

class Mixed16x16Test : public ::testing::Test {
 protected:
  void SetUp() override { golden_ = testing::golden_policy_mixed(); }
  Status damaged(const char* tensor, uint64_t at, const void* bytes, size_t n,
                 std::string* message = nullptr, uint16_t minor = 1) {
    return load_damaged(golden_, tensor, at, bytes, n, minor, message);
  }
  std::vector<uint8_t> golden_;
};

TEST_F(Mixed16x16Test, LoadsAsVersion11WithInt16Weights) {
  File f(golden_);
  Model m;
  Error err;
  ASSERT_EQ(f.load(&m, &err), Status::kOk) << err.message;
  EXPECT_EQ(m.version_minor, 1);
  EXPECT_EQ(model_tensor(m, model_find_tensor(m, "policy/fc0.weight")).dtype,
            static_cast<uint32_t>(DType::kS16));
  EXPECT_EQ(model_tensor(m, model_find_tensor(m, "policy/fc1.weight")).dtype,
            static_cast<uint32_t>(DType::kS8));
}

TEST_F(Mixed16x16Test, RejectsAWeightOfMinus32768) {
  std::string msg;
  const uint8_t minus32768[2] = {0x00, 0x80};
  EXPECT_EQ(damaged("policy/fc0.weight", 2 * 5, minus32768, 2, &msg), Status::kBadQuantization);
  EXPECT_NE(msg.find("-32768"), std::string::npos) << msg;
  EXPECT_NE(msg.find("[-32767, 32767]"), std::string::npos) << msg;
  const uint8_t minus32767[2] = {0x01, 0x80};  // the most negative allowed weight loads
  EXPECT_EQ(damaged("policy/fc0.weight", 2 * 5, minus32767, 2), Status::kOk);
}

TEST_F(Mixed16x16Test, RejectsAnAccumulatorThatCouldOverflow) {
  // 19 inputs of |x| <= 32768 with weights near 32767 add about 2^34 at most; a bias just below
  // 2^47 leaves no room for them
  std::string msg;
  uint8_t big[8];
  store_u64(big, (uint64_t{1} << 47) - (uint64_t{1} << 20));
  EXPECT_EQ(damaged("policy/fc0.bias", 8 * 3, big, 8, &msg), Status::kAccumulatorOverflow);
  EXPECT_NE(msg.find("2^47"), std::string::npos) << msg;
  // the same row at full weights: |bias| + 32768 * sum|w| just under 2^47 still loads
  File f(golden_);
  Model m;
  ASSERT_EQ(f.load(&m), Status::kOk);
  const TensorView w = model_tensor(m, model_find_tensor(m, "policy/fc0.weight"));
  int64_t sum_abs = 0;
  for (uint32_t k = 0; k < w.dims[1]; ++k) {
    const int64_t v = static_cast<const int16_t*>(w.data)[3 * w.dims[1] + k];
    sum_abs += v < 0 ? -v : v;
  }
  store_u64(big, static_cast<uint64_t>((int64_t{1} << 47) - 1 - 32768 * sum_abs));
  EXPECT_EQ(damaged("policy/fc0.bias", 8 * 3, big, 8), Status::kOk);
  store_u64(big, static_cast<uint64_t>((int64_t{1} << 47) - 32768 * sum_abs));
  EXPECT_EQ(damaged("policy/fc0.bias", 8 * 3, big, 8), Status::kAccumulatorOverflow);
}

TEST_F(Mixed16x16Test, RejectsInt16WeightsInAVersion10File) {
  std::string msg;
  EXPECT_EQ(damaged(nullptr, 0, nullptr, 0, &msg, 0), Status::kBadOp);
  EXPECT_NE(msg.find("version 1.1"), std::string::npos) << msg;
}

TEST_F(Mixed16x16Test, RejectsInt16WeightsOnInt8Activations) {
  // the 16x16 weights tensor named by an 8x8 layer: s16 weights need s16 activations
  const int16_t wt[2] = {1, 2};
  const std::string error = finish_8x8_layer(DType::kS16, wt);
  EXPECT_NE(error.find("weights must be s8"), std::string::npos) << error;
}

// What loads after a one-byte change also runs (the loader's promise: no kernel can overflow or
// read out of bounds), here for 16x16 layers: run under ASan/UBSan in the sanitizer builds.
TEST_F(Mixed16x16Test, SurvivesEverySingleByteMutationAndRunsWhatLoads) {
  File f(golden_);
  testing::Rng rng(12);
  size_t rejected = 0, ran = 0;
  std::vector<uint64_t> arena_words(4096 + 8);
  uint8_t* arena =
      reinterpret_cast<uint8_t*>((reinterpret_cast<uintptr_t>(arena_words.data()) + 63) / 64 * 64);
  for (size_t pos = 0; pos < golden_.size(); pos += 1 + pos / 2048) {
    const uint8_t saved = f.bytes()[pos];
    f.bytes()[pos] = static_cast<uint8_t>(rng.next());
    if (f.bytes()[pos] == saved) f.bytes()[pos] ^= 1;
    f.recrc();
    Model m;
    Error err;
    if (model_load(f.bytes(), f.size, &m, &err) != Status::kOk) {
      ++rejected;
      ASSERT_NE(std::string(err.message), "") << "at byte " << pos;
    } else if (m.arena_bytes <= 4096 * 8) {
      State st;
      ASSERT_EQ(state_init(m, arena, m.arena_bytes, KernelChoice::kAuto, &st, &err), Status::kOk)
          << err.message;
      for (uint32_t g = 0; g < m.graph_count; ++g) graph_run(m, st, g);
      ++ran;
    }
    f.bytes()[pos] = saved;
  }
  EXPECT_GT(rejected, 0u);
  EXPECT_GT(ran, 0u);
}

// Format 1.2: golden_policy_blocked() holds golden_policy_mlp()'s weights as s8_blocked.
class BlockedWeightsTest : public ::testing::Test {
 protected:
  void SetUp() override { golden_ = testing::golden_policy_blocked(); }
  // Loads the golden file with `n` bytes at element [row, col] of fc0's weights replaced (none
  // when bytes is null) and the header's minor version set to `minor`.
  Status damaged(uint64_t row, uint64_t col, const void* bytes, size_t n, std::string* message,
                 uint16_t minor = 2) {
    constexpr uint64_t kInputs = 22;  // fc0's K: obs 20 + skill 2
    return load_damaged(golden_, bytes ? "policy/fc0.weight" : nullptr,
                        blocked_index(row, col, kInputs), bytes, n, minor, message);
  }
  std::vector<uint8_t> golden_;
};

TEST_F(BlockedWeightsTest, LoadsAsVersion12WithPaddedWeights) {
  File f(golden_);
  Model m;
  Error err;
  ASSERT_EQ(f.load(&m, &err), Status::kOk) << err.message;
  EXPECT_EQ(m.version_minor, 2);
  const TensorView w = model_tensor(m, model_find_tensor(m, "policy/fc0.weight"));
  EXPECT_EQ(w.dtype, static_cast<uint32_t>(DType::kS8Blocked));
  EXPECT_EQ(w.dims[0], 48u);
  EXPECT_EQ(w.dims[1], 22u);              // obs 20 + skill 2
  EXPECT_EQ(w.bytes, uint64_t{48} * 24);  // K padded to whole groups of 4
  const TensorView out = model_tensor(m, model_find_tensor(m, "policy/fc2.weight"));
  EXPECT_EQ(out.bytes, uint64_t{16} * 40);  // 6 outputs padded to one block of 16
}

// The blocked file and the row-major one compute the same bytes on every kernel set, for inputs
// the self-tests do not hold.
TEST_F(BlockedWeightsTest, GivesTheRowMajorFilesOutputsOnEveryKernelSet) {
  File blocked(golden_), row_major(testing::golden_policy_mlp());
  Model mb, mr;
  ASSERT_EQ(blocked.load(&mb), Status::kOk);
  ASSERT_EQ(row_major.load(&mr), Status::kOk);
  std::vector<uint64_t> wb(mb.arena_bytes / 8 + 16), wr(mr.arena_bytes / 8 + 16);
  const auto align = [](std::vector<uint64_t>& v) {
    return reinterpret_cast<uint8_t*>((reinterpret_cast<uintptr_t>(v.data()) + 63) / 64 * 64);
  };
  State sb, sr;
  Error err;
  ASSERT_EQ(state_init(mb, align(wb), mb.arena_bytes, KernelChoice::kAuto, &sb, &err), Status::kOk);
  ASSERT_EQ(state_init(mr, align(wr), mr.arena_bytes, KernelChoice::kAuto, &sr, &err), Status::kOk);
  const uint32_t gb = model_find_graph(mb, "policy"), gr = model_find_graph(mr, "policy");
  testing::Rng rng(5);
  for (int set = 0; set < kernels_count(); ++set) {
    ASSERT_EQ(state_use_kernels(sb, kernels_name(set), &err), Status::kOk);
    ASSERT_EQ(state_use_kernels(sr, kernels_name(set), &err), Status::kOk);
    ASSERT_EQ(model_selftest(mb, sb, &err), Status::kOk)
        << kernels_name(set) << ": " << err.message;
    for (int trial = 0; trial < 50; ++trial) {
      for (uint32_t i = 0; i < 2; ++i) {
        auto* xb = static_cast<int16_t*>(graph_input(mb, sb, gb, i));
        auto* xr = static_cast<int16_t*>(graph_input(mr, sr, gr, i));
        const uint64_t n = model_value(mb, model_graph(mb, gb).inputs[i]).elements;
        for (uint64_t e = 0; e < n; ++e) {
          xb[e] = xr[e] = static_cast<int16_t>(rng.uniform(-32768, 32767));
        }
      }
      graph_run(mb, sb, gb);
      graph_run(mr, sr, gr);
      const ValueView y = model_value(mb, model_graph(mb, gb).outputs[0]);
      ASSERT_EQ(std::memcmp(graph_output(mb, sb, gb, 0), graph_output(mr, sr, gr, 0), y.bytes), 0)
          << kernels_name(set) << " trial " << trial;
    }
  }
}

TEST_F(BlockedWeightsTest, RejectsNonZeroPadding) {
  std::string msg;
  const int8_t one = 1;
  EXPECT_EQ(damaged(0, 22, &one, 1, &msg), Status::kBadQuantization);  // input padding
  EXPECT_NE(msg.find("padding"), std::string::npos) << msg;
  EXPECT_EQ(damaged(0, 3, &one, 1, nullptr), Status::kOk);  // the same byte one group earlier
}

TEST_F(BlockedWeightsTest, RejectsAWeightOfMinus128) {
  std::string msg;
  const int8_t minus128 = -128;
  EXPECT_EQ(damaged(3, 5, &minus128, 1, &msg), Status::kBadQuantization);
  EXPECT_NE(msg.find("weight [3, 5] is -128"), std::string::npos) << msg;
}

TEST_F(BlockedWeightsTest, RejectsBlockedWeightsInAVersion11File) {
  std::string msg;
  EXPECT_EQ(damaged(0, 0, nullptr, 0, &msg, 1), Status::kBadTensor);
  EXPECT_NE(msg.find("version 1.2"), std::string::npos) << msg;
}

TEST_F(BlockedWeightsTest, RejectsABlockedTensorOfRankOtherThanTwo) {
  ModelWriter w;
  const int8_t bytes[4] = {1, 2, 3, 4};
  w.add_tensor("x", DType::kS8Blocked, {4}, bytes);
  std::vector<uint8_t> out;
  std::string error;
  EXPECT_FALSE(w.finish(&out, &error));
  EXPECT_NE(error.find("rank 2"), std::string::npos) << error;
}

// s8_blocked weights on 8x8 activations are refused: only the 16x8 kernel reads them.
TEST_F(BlockedWeightsTest, RejectsBlockedWeightsOnInt8Activations) {
  const int8_t row[2] = {1, 2};
  const std::string error = finish_8x8_layer(DType::kS8Blocked, pack_blocked_s8(row, 1, 2).data());
  EXPECT_NE(error.find("weights must be s8 ["), std::string::npos) << error;
}

TEST_F(ModelFileTest, RejectsBrokenGraphs) {
  const uint32_t g = model_find_graph(model_, "safety");
  const GraphView gv = model_graph(model_, g);
  const uint64_t first = op_record(gv.first_op);
  std::string msg;
  EXPECT_EQ(damaged_u32(first, 77), Status::kBadOp);  // unknown op
  EXPECT_EQ(damaged_u32(first + 8, gv.first_value + gv.value_count),
            Status::kBadOp);  // foreign value
  // the second op (concat) reads a value computed only later
  EXPECT_EQ(
      damaged_u32(op_record(gv.first_op + 1) + 8, model_op(model_, gv.first_op + 3).output, &msg),
      Status::kBadOp);
  EXPECT_NE(msg.find("not yet computed"), std::string::npos) << msg;
  const uint64_t graphs = section(SectionKind::kGraphs) + uint64_t{g} * kGraphRecordBytes;
  EXPECT_EQ(damaged_u32(graphs + 36, 0), Status::kBadGraph);                        // no ops
  EXPECT_EQ(damaged_u32(graphs + 48, 5), Status::kBadGraph);                        // five inputs
  EXPECT_EQ(damaged_u32(value_record(gv.first_value) + 24, 1), Status::kBadValue);  // wrong owner
  EXPECT_EQ(damaged_u32(value_record(gv.first_value) + 16, 3), Status::kBadValue);  // s32 with zp
}

// FORMAT.md §7: a concat's output is 1 x 1 x (the inputs' elements), not merely as many elements.
TEST_F(ModelFileTest, RejectsAConcatWhoseOutputIsNotAVector) {
  const GraphView gv = model_graph(model_, model_find_graph(model_, "safety"));
  const OpView concat = model_op(model_, gv.first_op + 1);
  ASSERT_EQ(concat.op, static_cast<uint32_t>(OpType::kConcat));
  const ValueView out = model_value(model_, concat.output);
  ASSERT_EQ(out.dims[2] % 2, 0u);
  uint8_t dims[12];
  store_u32(dims, 2);
  store_u32(dims + 4, 1);
  store_u32(dims + 8, out.dims[2] / 2);  // same element count, 2 x 1 x N/2
  std::string msg;
  EXPECT_EQ(damaged(value_record(concat.output) + 4, dims, sizeof dims, &msg), Status::kBadOp);
  EXPECT_NE(msg.find("must be 1 x 1 x"), std::string::npos) << msg;
}

// FORMAT.md §5.5: a graph output is written by an op, and listed once. A file that names a graph
// input as its output, or one value as two outputs, is refused.
TEST_F(ModelFileTest, RejectsGraphOutputsThatAreInputsOrRepeated) {
  const uint32_t g = model_find_graph(model_, "safety");
  const GraphView gv = model_graph(model_, g);
  const uint64_t graphs = section(SectionKind::kGraphs) + uint64_t{g} * kGraphRecordBytes;
  std::string msg;
  EXPECT_EQ(damaged_u32(graphs + 72, gv.inputs[0], &msg), Status::kBadGraph);  // outputs[0]
  EXPECT_NE(msg.find("is a graph input"), std::string::npos) << msg;
  uint8_t rec[36];  // output_count, inputs[4], outputs[4]
  std::memcpy(rec, golden_.data() + graphs + 52, sizeof rec);
  store_u32(rec, 2);
  store_u32(rec + 24, gv.outputs[0]);  // outputs[1] = outputs[0]
  EXPECT_EQ(damaged(graphs + 52, rec, sizeof rec, &msg), Status::kBadGraph);
  EXPECT_NE(msg.find("the same value as output 0"), std::string::npos) << msg;
}

TEST_F(ModelFileTest, RejectsAnOverlappingArenaPlan) {
  const GraphView gv = model_graph(model_, model_find_graph(model_, "safety"));
  // the two graph inputs are live together: give them one offset
  const ValueView a = model_value(model_, gv.inputs[0]);
  std::string msg;
  EXPECT_EQ(damaged_u32(value_record(gv.inputs[1]) + 20, a.arena_offset, &msg),
            Status::kBadArenaPlan);
  EXPECT_NE(msg.find("overlap"), std::string::npos) << msg;
  EXPECT_EQ(damaged_u32(value_record(gv.inputs[1]) + 20, a.arena_offset + 8),
            Status::kBadArenaPlan);
  uint8_t small[8];
  store_u64(small, 64);
  EXPECT_EQ(damaged(header::kArenaBytes, small, 8), Status::kBadArenaPlan);
  // more than the plan needs (2^31 - 1, as a hostile file had it): a host would allocate it
  uint8_t big[8];
  store_u64(big, (uint64_t{1} << 31) - 1);
  EXPECT_EQ(damaged(header::kArenaBytes, big, 8, &msg), Status::kBadArenaPlan);
  EXPECT_NE(msg.find("more than the plan needs"), std::string::npos) << msg;
  store_u64(big, model_.activation_bytes + 64);
  EXPECT_EQ(damaged(header::kArenaBytes, big, 8), Status::kBadArenaPlan);
}

TEST_F(ModelFileTest, RejectsBadSelftestRecords) {
  const uint64_t st = section(SectionKind::kSelftest);
  EXPECT_EQ(damaged_u32(st + 4, 0), Status::kBadSelftest);
  EXPECT_EQ(damaged_u32(st, 9), Status::kBadSelftest);
  EXPECT_EQ(damaged_u32(st + 8, load_u32(golden_.data() + st + 12)), Status::kBadSelftest);
}

// Every single-byte change of a valid file (CRC fixed so the checks behind it run) either loads
// or is rejected with a message: never a crash (ASan/UBSan builds run this too).
TEST_F(ModelFileTest, SurvivesEverySingleByteMutation) {
  File f(golden_);
  testing::Rng rng(11);
  size_t rejected = 0;
  for (size_t pos = 0; pos < golden_.size(); pos += 1 + pos / 512) {
    const uint8_t saved = f.bytes()[pos];
    f.bytes()[pos] = static_cast<uint8_t>(rng.next());
    if (f.bytes()[pos] == saved) f.bytes()[pos] ^= 1;
    f.recrc();
    Model m;
    Error err;
    if (model_load(f.bytes(), f.size, &m, &err) != Status::kOk) {
      ++rejected;
      ASSERT_NE(std::string(err.message), "") << "at byte " << pos;
    }
    f.bytes()[pos] = saved;
  }
  EXPECT_GT(rejected, 0u);
}

// FORMAT.md §5.1: metadata strings are UTF-8 without NUL. A file whose string (or string-array
// element) was edited to hold a NUL, a stray continuation byte, an overlong form or a surrogate,
// the CRC recomputed, is refused; the unedited file and real multi-byte text load.
TEST(ModelFileStrings, NulAndInvalidUtf8InMetadataStringsAreRefused) {
  ModelWriter w;
  w.set_string("dodont.note", "abc \xC2\xB5s \xE2\x82\xAC \xF0\x9F\xA4\x96");  // µs € and a robot
  w.set_array_string("runner.action", {"hip", "knee"});
  const float t[1] = {1.0f};
  w.add_tensor("t", DType::kF32, {1}, t);
  std::vector<uint8_t> bytes;
  std::string error;
  ASSERT_TRUE(w.finish(&bytes, &error)) << error;
  const auto load = [&](const std::vector<uint8_t>& b, std::string* msg) {
    File f(b);
    f.recrc();
    Model m;
    Error err;
    const Status s = f.load(&m, &err);
    *msg = err.message;
    return s;
  };
  std::string msg;
  ASSERT_EQ(load(bytes, &msg), Status::kOk) << msg;
  const auto at = [&](const std::string& text) {
    const auto it = std::search(bytes.begin(), bytes.end(), text.begin(), text.end());
    EXPECT_NE(it, bytes.end()) << text;
    return static_cast<size_t>(it - bytes.begin());
  };
  const size_t note = at("abc "), knee = at("knee");
  const struct {
    size_t offset;
    std::vector<uint8_t> edit;
  } cases[] = {
      {note + 1, {0x00}},                     // NUL
      {note + 1, {0x80}},                     // a continuation byte alone
      {note + 4, {0xC0, 0x80}},               // overlong (2 bytes for what needs 1), over "µ"
      {note + 8, {0xED, 0xA0, 0x80}},         // a UTF-16 surrogate, over "€"
      {note + 12, {0xF4, 0x90, 0x80, 0x80}},  // above U+10FFFF, over the robot
      {knee + 1, {0x00}},                     // NUL inside a string-array element
  };
  for (const auto& c : cases) {
    std::vector<uint8_t> b = bytes;
    std::copy(c.edit.begin(), c.edit.end(), b.begin() + static_cast<std::ptrdiff_t>(c.offset));
    EXPECT_EQ(load(b, &msg), Status::kBadMetadata) << c.offset;
    EXPECT_NE(msg.find("a string holds a NUL or is not UTF-8"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace dodont
