// Float checkpoints: an MLP and a CNN written as float graphs of the model file, loaded by the
// runtime's validating loader, and read back with the same bytes and the same outputs.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "nn/checkpoint.h"
#include "nn/conv2d.h"
#include "nn/init.h"
#include "nn/linear.h"

namespace dodont::nn {
namespace {

Sequential policy_like(Rng& rng) {
  MlpSpec spec;
  spec.in = 22;
  spec.hidden = {32, 32};
  spec.out = 12;
  spec.hidden_act = Act::kTanh;
  spec.out_act = Act::kNone;
  return make_mlp(spec, rng);
}

Sequential cnn_like(Rng& rng) {
  Sequential net;
  pytorch_default_init(net.emplace<Conv2d>(Conv2dSpec{16, 16, 6, 4, 4, 2, 1}), rng);
  net.emplace<Elu>();
  pytorch_default_init(net.emplace<Conv2d>(Conv2dSpec{8, 8, 4, 8, 4, 2, 0}), rng);
  net.emplace<Relu>();
  xavier_uniform_init(net.emplace<Linear>(3 * 3 * 8, 16), rng);
  net.emplace<Sigmoid>();
  xavier_uniform_init(net.emplace<Linear>(16, 1), rng);
  net.emplace<Tanh>();
  return net;
}

// Builds the file and keeps it in 8-byte-aligned storage, as the loader requires.
struct File {
  std::vector<uint64_t> storage;
  size_t size = 0;
  Model model{};
};

void finish_and_load(const ModelWriter& w, File* f) {
  std::vector<uint8_t> bytes;
  std::string error;
  ASSERT_TRUE(w.finish(&bytes, &error)) << error;
  f->size = bytes.size();
  f->storage.assign((bytes.size() + 7) / 8, 0);
  std::memcpy(f->storage.data(), bytes.data(), bytes.size());
  Error err;
  ASSERT_EQ(
      model_load(reinterpret_cast<const uint8_t*>(f->storage.data()), f->size, &f->model, &err),
      Status::kOk)
      << err.message;
}

void expect_same_params(Sequential& a, Sequential& b) {
  const std::vector<ParamRef> pa = a.params(), pb = b.params();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) {
    EXPECT_EQ(pa[i].name, pb[i].name);
    ASSERT_EQ(pa[i].size, pb[i].size) << pa[i].name;
    EXPECT_EQ(std::memcmp(pa[i].value, pb[i].value, sizeof(float) * pa[i].size), 0) << pa[i].name;
  }
}

TEST(Checkpoint, MlpAndCnnRoundTrip) {
  Rng rng(5);
  Sequential policy = policy_like(rng), cnn = cnn_like(rng);
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  w.set_string("dodont.producer", "nn_checkpoint_test");
  std::string error;
  ASSERT_TRUE(write_sequential(w, "policy", policy, &error)) << error;
  ASSERT_TRUE(write_sequential(w, "instruction", cnn, &error)) << error;
  File f;
  finish_and_load(w, &f);
  ASSERT_FALSE(HasFatalFailure());

  // The tensor names and layout the exporter relies on.
  const uint32_t t = model_find_tensor(f.model, "policy/fc0.weight");
  ASSERT_NE(t, format::kNone);
  const TensorView tv = model_tensor(f.model, t);
  EXPECT_EQ(tv.rank, 2u);
  EXPECT_EQ(tv.dims[0], 32u);
  EXPECT_EQ(tv.dims[1], 22u);
  const Linear& fc0 = static_cast<const Linear&>(policy.layer(0));
  EXPECT_EQ(std::memcmp(tv.data, fc0.weight.data(), tv.bytes), 0);  // row-major [N, K]
  EXPECT_NE(model_find_tensor(f.model, "instruction/conv1.weight"), format::kNone);

  Sequential policy2, cnn2;
  ASSERT_TRUE(read_sequential(f.model, "policy", &policy2, &error)) << error;
  ASSERT_TRUE(read_sequential(f.model, "instruction", &cnn2, &error)) << error;
  ASSERT_EQ(policy2.size(), policy.size());
  ASSERT_EQ(cnn2.size(), cnn.size());
  for (size_t i = 0; i < cnn.size(); ++i) {
    EXPECT_STREQ(cnn2.layer(i).kind(), cnn.layer(i).kind()) << "layer " << i;
  }
  expect_same_params(policy, policy2);
  expect_same_params(cnn, cnn2);

  // Same network, same outputs, bit for bit.
  Matrix x(22, 5), img(16 * 16 * 6, 3);
  for (Index i = 0; i < x.size(); ++i) x.data()[i] = rng.uniform(-1.0f, 1.0f);
  for (Index i = 0; i < img.size(); ++i) img.data()[i] = rng.uniform(0.0f, 1.0f);
  const Matrix y1 = policy.forward(x), y2 = policy2.forward(x);
  EXPECT_EQ(y1, y2);
  const Matrix c1 = cnn.forward(img), c2 = cnn2.forward(img);
  EXPECT_EQ(c1, c2);
}

TEST(Checkpoint, ReadErrorsSayWhatIsWrong) {
  Rng rng(6);
  Sequential policy = policy_like(rng);
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  std::string error;
  ASSERT_TRUE(write_sequential(w, "policy", policy, &error)) << error;
  File f;
  finish_and_load(w, &f);
  ASSERT_FALSE(HasFatalFailure());
  Sequential out;
  EXPECT_FALSE(read_sequential(f.model, "phi", &out, &error));
  EXPECT_NE(error.find("no graph 'phi'"), std::string::npos) << error;
  EXPECT_EQ(out.size(), 0u);
}

TEST(Checkpoint, WriteRejectsAnEmptyNetwork) {
  ModelWriter w;
  Sequential empty;
  std::string error;
  EXPECT_FALSE(write_sequential(w, "phi", empty, &error));
  EXPECT_NE(error.find("no layers"), std::string::npos) << error;
}

}  // namespace
}  // namespace dodont::nn
