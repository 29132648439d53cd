// Same seed, same bytes: initialisation and training steps of the NN library are deterministic,
// with one thread and with two.
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "nn/adam.h"
#include "nn/losses.h"
#include "nn/matmul.h"
#include "nn/sequential.h"

namespace dodont::nn {
namespace {

// Parameters after 10 Adam steps of a 2-layer MLP regression from `seed`, as raw bytes.
std::vector<uint8_t> train_bytes(uint64_t seed, Index width) {
  Rng rng(seed);
  MlpSpec spec;
  spec.in = 20;
  spec.hidden = {width, width};
  spec.out = 3;
  Sequential net = make_mlp(spec, rng);
  Matrix x(20, 256), y(3, 256), g(3, 256);
  for (Index i = 0; i < x.size(); ++i) x.data()[i] = rng.uniform(-1.0f, 1.0f);
  for (Index i = 0; i < y.size(); ++i) y.data()[i] = rng.normal();
  Adam adam(net.params());
  for (int step = 0; step < 10; ++step) {
    adam.zero_grad();
    mse_loss(net.forward(x), y, g);
    net.backward(g, false);
    adam.step();
  }
  std::vector<uint8_t> bytes;
  for (const ParamRef& p : net.params()) {
    const auto* b = reinterpret_cast<const uint8_t*>(p.value);
    bytes.insert(bytes.end(), b, b + p.size * static_cast<Index>(sizeof(float)));
  }
  return bytes;
}

TEST(Determinism, SameSeedSameBytes) {
  set_num_threads(1);
  EXPECT_EQ(train_bytes(7, 64), train_bytes(7, 64));
  EXPECT_NE(train_bytes(7, 64), train_bytes(8, 64));
}

// Wide enough that the two-way split of matmul_add really runs.
TEST(Determinism, SameSeedSameBytesWithTwoThreads) {
  set_num_threads(2);
  const std::vector<uint8_t> a = train_bytes(7, 256), b = train_bytes(7, 256);
  set_num_threads(1);
  EXPECT_EQ(a, b);
}

TEST(Determinism, RngStreamIsFixed) {
  // splitmix64 from seed 0: the first output is a published constant of the generator.
  Rng rng(0);
  EXPECT_EQ(rng.next_u64(), 0xE220A8397B1DCDAFull);
}

}  // namespace
}  // namespace dodont::nn
