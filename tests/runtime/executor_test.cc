// The executor: self-tests pass on every kernel set, graphs compute what the reference ops say,
// float graphs and small arenas are refused.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "kernels/kernel_set.h"
#include "support/model_builders.h"

namespace dodont {
namespace {

using namespace format;

struct Loaded {
  explicit Loaded(const std::vector<uint8_t>& b) : words((b.size() + 7) / 8), arena_words(1) {
    std::memcpy(words.data(), b.data(), b.size());
    Error err;
    status = model_load(reinterpret_cast<uint8_t*>(words.data()), b.size(), &model, &err);
    arena_words.resize(model.arena_bytes / 8 + 16);
  }
  uint8_t* arena() {
    return reinterpret_cast<uint8_t*>((reinterpret_cast<uintptr_t>(arena_words.data()) + 63) / 64 *
                                      64);
  }
  std::vector<uint64_t> words;
  std::vector<uint64_t> arena_words;
  Model model{};
  Status status;
};

TEST(Executor, SelftestsPassWithReferenceAndAutoKernels) {
  for (const auto& file :
       {testing::golden_policy_mlp(), testing::golden_cnn_scorer(), testing::golden_every_op()}) {
    Loaded l(file);
    ASSERT_EQ(l.status, Status::kOk);
    for (KernelChoice k : {KernelChoice::kReference, KernelChoice::kAuto}) {
      State s;
      Error err;
      ASSERT_EQ(state_init(l.model, l.arena(), l.model.arena_bytes, k, &s, &err), Status::kOk);
      EXPECT_EQ(model_selftest(l.model, s, &err), Status::kOk) << err.message;
    }
  }
}

TEST(Executor, SelftestReportsTheFirstMismatch) {
  std::vector<uint8_t> file = testing::golden_policy_mlp();
  Loaded good(file);
  const SelftestView st = model_selftest(good.model, 0);
  const TensorView out = model_tensor(good.model, st.output_tensors[0]);
  file[out.file_offset + 2 * 3] ^= 1;  // vector 0, element 3
  store_u32(file.data() + header::kCrc32c, 0);
  store_u32(file.data() + header::kCrc32c, crc32c(file.data(), file.size()));
  Loaded bad(file);
  ASSERT_EQ(bad.status, Status::kOk);
  State s;
  Error err;
  ASSERT_EQ(
      state_init(bad.model, bad.arena(), bad.model.arena_bytes, KernelChoice::kAuto, &s, &err),
      Status::kOk);
  EXPECT_EQ(model_selftest(bad.model, s, &err), Status::kSelftestMismatch);
  EXPECT_NE(std::string(err.message).find("graph 'policy' vector 0 output 0 element 3"),
            std::string::npos)
      << err.message;
}

TEST(Executor, RefusesSmallOrMisalignedArenas) {
  Loaded l(testing::golden_policy_mlp());
  State s;
  Error err;
  EXPECT_EQ(state_init(l.model, l.arena(), l.model.arena_bytes - 1, KernelChoice::kAuto, &s, &err),
            Status::kArenaTooSmall);
  EXPECT_EQ(state_init(l.model, l.arena() + 8, l.model.arena_bytes, KernelChoice::kAuto, &s, &err),
            Status::kArenaTooSmall);
}

// A hand-computed 16x8 layer: y = clamp(requantize(b + w.x)), then concat, relu.
TEST(Executor, ComputesAHandCheckedGraph) {
  ModelWriter w;
  w.set_string("dodont.kind", "deployable");
  const uint32_t g = w.add_graph("policy", false);
  const uint32_t a = w.add_value(g, DType::kS16, {1, 1, 2});
  const uint32_t b = w.add_value(g, DType::kS16, {1, 1, 1});
  const uint32_t x = w.add_value(g, DType::kS16, {1, 1, 3});
  const uint32_t y = w.add_value(g, DType::kS16, {1, 1, 2});
  const uint32_t r = w.add_value(g, DType::kS16, {1, 1, 2});
  w.add_op(g, OpSpec{OpType::kConcat, {a, b}, x});
  OpSpec fc{OpType::kFullyConnected, {x}, y};
  const int8_t weights[6] = {1, 2, 3, -4, 5, -6};
  const int64_t bias[2] = {10, -10};
  const int32_t mult[2] = {1 << 30, 1 << 30};  // x 1/2
  const int32_t shift[2] = {31, 31};
  fc.tensors[kSlotWeights] = w.add_tensor("fc.w", DType::kS8, {2, 3}, weights);
  fc.tensors[kSlotBias] = w.add_tensor("fc.b", DType::kS64, {2}, bias);
  fc.tensors[kSlotMultiplier] = w.add_tensor("fc.m", DType::kS32, {2}, mult);
  fc.tensors[kSlotShift] = w.add_tensor("fc.s", DType::kS32, {2}, shift);
  fc.act_min = -32768;
  fc.act_max = 32767;
  w.add_op(g, fc);
  w.add_op(g, OpSpec{OpType::kRelu, {y}, r});
  w.set_graph_io(g, {a, b}, {y, r});
  std::vector<uint8_t> bytes;
  std::string error;
  ASSERT_TRUE(w.finish(&bytes, &error)) << error;
  Loaded l(bytes);
  ASSERT_EQ(l.status, Status::kOk);
  State s;
  Error err;
  ASSERT_EQ(state_init(l.model, l.arena(), l.model.arena_bytes, KernelChoice::kAuto, &s, &err),
            Status::kOk);
  const int16_t in_a[2] = {100, -7};
  const int16_t in_b[1] = {3};
  std::memcpy(graph_input(l.model, s, 0, 0), in_a, sizeof in_a);
  std::memcpy(graph_input(l.model, s, 0, 1), in_b, sizeof in_b);
  ASSERT_EQ(graph_run(l.model, s, 0), Status::kOk);
  const int16_t* out = static_cast<const int16_t*>(graph_output(l.model, s, 0, 0));
  const int16_t* relu = static_cast<const int16_t*>(graph_output(l.model, s, 0, 1));
  // row 0: 10 + 100 - 14 + 9 = 105 -> 52.5 -> 53; row 1: -10 - 400 - 35 - 18 = -463 -> -231.5 ->
  // -231
  EXPECT_EQ(out[0], 53);
  EXPECT_EQ(out[1], -231);
  EXPECT_EQ(relu[0], 53);
  EXPECT_EQ(relu[1], 0);
}

TEST(Executor, RefusesToRunFloatGraphs) {
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  const uint32_t g = w.add_graph("phi", true);
  const uint32_t x = w.add_value(g, DType::kF32, {1, 1, 2});
  const uint32_t y = w.add_value(g, DType::kF32, {1, 1, 1});
  OpSpec fc{OpType::kFullyConnected, {x}, y};
  const float weights[2] = {0.5f, -1.0f};
  const float bias[1] = {0.25f};
  fc.tensors[kSlotWeights] = w.add_tensor("phi/fc0.weight", DType::kF32, {1, 2}, weights);
  fc.tensors[kSlotBias] = w.add_tensor("phi/fc0.bias", DType::kF32, {1}, bias);
  w.add_op(g, fc);
  w.set_graph_io(g, {x}, {y});
  std::vector<uint8_t> bytes;
  std::string error;
  ASSERT_TRUE(w.finish(&bytes, &error)) << error;
  Loaded l(bytes);
  ASSERT_EQ(l.status, Status::kOk);
  EXPECT_EQ(l.model.arena_bytes, 0u);
  State s;
  Error err;
  ASSERT_EQ(state_init(l.model, nullptr, 0, KernelChoice::kAuto, &s, &err), Status::kOk);
  EXPECT_EQ(graph_run(l.model, s, 0), Status::kFloatGraph);
}

TEST(Executor, GraphsDoNotOverwriteEachOthersOutputs) {
  Loaded l(testing::golden_every_op());
  State s;
  Error err;
  ASSERT_EQ(state_init(l.model, l.arena(), l.model.arena_bytes, KernelChoice::kAuto, &s, &err),
            Status::kOk);
  const uint32_t safety = model_find_graph(l.model, "safety");
  const uint32_t policy = model_find_graph(l.model, "policy");
  std::memset(l.arena(), 0x11, l.model.activation_bytes);  // the activations, not the op plan
  graph_run(l.model, s, safety);
  const ValueView out = model_value(l.model, model_graph(l.model, safety).outputs[1]);
  std::vector<uint8_t> before(
      static_cast<const uint8_t*>(graph_output(l.model, s, safety, 1)),
      static_cast<const uint8_t*>(graph_output(l.model, s, safety, 1)) + out.bytes);
  graph_run(l.model, s, policy);
  EXPECT_EQ(std::memcmp(before.data(), graph_output(l.model, s, safety, 1), out.bytes), 0);
}

// The arena is the activations' plan (the header's arena_bytes) rounded up to 64, then one
// 128-byte record per op: the size a host allocates, known at load.
TEST(Executor, ArenaHoldsTheActivationsThenOneRecordPerOp) {
  for (const auto& file : {testing::golden_policy_mlp(), testing::golden_every_op()}) {
    Loaded l(file);
    ASSERT_EQ(l.status, Status::kOk);
    EXPECT_EQ(l.model.activation_bytes, load_u64(file.data() + header::kArenaBytes));
    EXPECT_EQ(l.model.arena_bytes,
              round_up(l.model.activation_bytes, 64) + uint64_t{l.model.op_count} * 128);
  }
}

// state_init decodes every op; graph_run reads no op record after it. Proof: with the file's op
// records overwritten after state_init, every graph still gives the self-test outputs, on every
// kernel set (the plan names no set).
TEST(Executor, RunsFromTheOpPlanWithoutReadingOpRecords) {
  Loaded l(testing::golden_every_op());
  ASSERT_EQ(l.status, Status::kOk);
  State s;
  Error err;
  ASSERT_EQ(state_init(l.model, l.arena(), l.model.arena_bytes, KernelChoice::kReference, &s, &err),
            Status::kOk);
  auto* ops = reinterpret_cast<uint8_t*>(l.words.data()) +
              l.model.section_offsets[static_cast<uint32_t>(SectionKind::kOps)];
  std::memset(ops, 0xA5, l.model.section_bytes[static_cast<uint32_t>(SectionKind::kOps)]);
  for (int k = 0; k < kernels_count(); ++k) {
    ASSERT_EQ(state_use_kernels(s, kernels_name(k), &err), Status::kOk);
    std::memset(l.arena(), 0, l.model.activation_bytes);
    EXPECT_EQ(model_selftest(l.model, s, &err), Status::kOk)
        << kernels_name(k) << ": " << err.message;
  }
}

}  // namespace
}  // namespace dodont
