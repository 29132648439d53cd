// The writer: deterministic bytes, a compact arena plan the loader accepts, one clear error for
// graphs it cannot write.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>

#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "support/model_builders.h"

namespace dodont {
namespace {

using namespace format;

TEST(Writer, SameInputsGiveTheSameBytes) {
  EXPECT_EQ(testing::golden_every_op(), testing::golden_every_op());
  EXPECT_EQ(testing::golden_cnn_scorer(), testing::golden_cnn_scorer());
}

// A file with a 16x16 layer is 1.1, one without stays 1.0 (the lowest minor that holds it), and
// the 16x16 weights come back as written; the self-tests (computed by the reference kernels at
// finish) pass with every kernel set.
TEST(Writer, WritesVersion11OnlyForInt16Weights) {
  for (bool mixed : {false, true}) {
    ModelWriter w;
    w.set_string("dodont.kind", "deployable");
    testing::MlpSpec spec;
    spec.obs = 21;
    spec.hidden = {33, 64};
    if (mixed) spec.layers16 = {1};
    testing::add_mlp_policy(w, spec, 9);
    std::vector<uint8_t> bytes;
    std::string error;
    ASSERT_TRUE(w.finish(&bytes, &error)) << error;
    std::vector<uint64_t> words((bytes.size() + 7) / 8);
    std::memcpy(words.data(), bytes.data(), bytes.size());
    Model m;
    Error err;
    ASSERT_EQ(model_load(reinterpret_cast<uint8_t*>(words.data()), bytes.size(), &m, &err),
              Status::kOk)
        << err.message;
    EXPECT_EQ(m.version_minor, mixed ? 1 : 0);
    const TensorView t = model_tensor(m, model_find_tensor(m, "policy/fc1.weight"));
    EXPECT_EQ(t.dtype, static_cast<uint32_t>(mixed ? DType::kS16 : DType::kS8));
    EXPECT_EQ(t.dims[0], 64u);
    EXPECT_EQ(t.dims[1], 33u);
    if (mixed) {  // the builder's weights span the int16 range, not just int8
      int32_t top = 0;
      for (uint64_t i = 0; i < t.elements; ++i) {
        const int32_t v = static_cast<const int16_t*>(t.data)[i];
        top = std::max(top, v < 0 ? -v : v);
      }
      EXPECT_GT(top, 30000);
    }
    std::vector<uint64_t> arena((m.arena_bytes + 127) / 8);
    uint8_t* a =
        reinterpret_cast<uint8_t*>((reinterpret_cast<uintptr_t>(arena.data()) + 63) / 64 * 64);
    for (int k = 0; k < kernels_count(); ++k) {
      State s;
      ASSERT_EQ(state_init(m, a, m.arena_bytes, KernelChoice::kReference, &s, &err), Status::kOk);
      ASSERT_EQ(state_use_kernels(s, kernels_name(k), &err), Status::kOk) << err.message;
      EXPECT_EQ(model_selftest(m, s, &err), Status::kOk) << kernels_name(k) << ": " << err.message;
    }
  }
}

TEST(Writer, ArenaPlanReusesMemoryOfDeadValues) {
  ModelWriter w;
  w.set_string("dodont.kind", "deployable");
  testing::MlpSpec spec;
  spec.hidden = {256, 256, 256, 256};
  testing::add_mlp_policy(w, spec, 5);
  std::vector<uint8_t> bytes;
  std::string error;
  ASSERT_TRUE(w.finish(&bytes, &error)) << error;
  std::vector<uint64_t> words((bytes.size() + 7) / 8);
  std::memcpy(words.data(), bytes.data(), bytes.size());
  Model m;
  Error err;
  ASSERT_EQ(model_load(reinterpret_cast<uint8_t*>(words.data()), bytes.size(), &m, &err),
            Status::kOk);
  uint64_t sum = 0;
  for (uint32_t v = 0; v < m.value_count; ++v) sum += model_value(m, v).bytes;
  // four hidden layers of 512 bytes are never all live: the plan is well below their sum
  EXPECT_LT(m.activation_bytes, sum * 2 / 3) << "arena " << m.activation_bytes << " of " << sum;
}

TEST(Writer, ReportsAnOpOnAMissingValue) {
  ModelWriter w;
  const uint32_t g = w.add_graph("policy", false);
  const uint32_t x = w.add_value(g, DType::kS16, {1, 1, 4});
  w.add_op(g, OpSpec{OpType::kRelu, {x}, 7});
  w.set_graph_io(g, {x}, {7});
  std::vector<uint8_t> bytes;
  std::string error;
  EXPECT_FALSE(w.finish(&bytes, &error));
  EXPECT_NE(error.find("graph 'policy'"), std::string::npos) << error;
}

TEST(Writer, ReportsWhatTheLoaderRejects) {
  ModelWriter w;
  const uint32_t g = w.add_graph("policy", false);
  const uint32_t x = w.add_value(g, DType::kS16, {1, 1, 4});
  const uint32_t y = w.add_value(g, DType::kS8, {1, 1, 4});
  w.add_op(g, OpSpec{OpType::kRelu, {x}, y});  // relu cannot change dtype
  w.set_graph_io(g, {x}, {y});
  std::vector<uint8_t> bytes;
  std::string error;
  EXPECT_FALSE(w.finish(&bytes, &error));
  EXPECT_NE(error.find("does not load"), std::string::npos) << error;
}

TEST(Writer, DuplicateTensorNamesAreRejected) {
  ModelWriter w;
  const int32_t v = 1;
  w.add_tensor("a", DType::kS32, {1}, &v);
  w.add_tensor("a", DType::kS32, {1}, &v);
  std::vector<uint8_t> bytes;
  std::string error;
  EXPECT_FALSE(w.finish(&bytes, &error));
  EXPECT_NE(error.find("used twice"), std::string::npos);
}

}  // namespace
}  // namespace dodont
