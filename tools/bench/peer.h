// The interface of the benchmark's peer implementations (Eigen, XNNPACK): build once, then run one
// batch-1 forward per call with every buffer preallocated.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

namespace dodont::bench {

class Peer {
 public:
  virtual ~Peer() = default;
  virtual void run() = 0;
  virtual float output0() const = 0;  // first output, so the work cannot be optimised away
};

// The benchmark's networks. MLP: dims[0] inputs, tanh after every hidden layer, linear output.
// CNN: HWC image, valid convolutions (kernel, stride) with relu, then relu fully connected
// layers and a sigmoid output of fc.back() units.
struct CnnShape {
  uint32_t height, width, channels;
  std::vector<uint32_t> conv;
  uint32_t kernel, stride;
  std::vector<uint32_t> fc;  // after the flattened last conv, e.g. {256, 256, 1}
};

// Eigen fp32 (eigen_peer.cc, built with -O3 -march=native).
std::unique_ptr<Peer> make_eigen_mlp(const std::vector<uint32_t>& dims);
std::unique_ptr<Peer> make_eigen_cnn(const CnnShape& shape);
// Eigen's vectorised tanh in place: XNNPACK's 2022 snapshot has no fp32 tanh.
void eigen_tanh_inplace(float* x, uint64_t n);

// XNNPACK (xnnpack_peer.cc); nullptr with a message on stderr when an operator cannot be made.
bool xnnpack_init();
std::unique_ptr<Peer> make_xnnpack_mlp_f32(const std::vector<uint32_t>& dims);
std::unique_ptr<Peer> make_xnnpack_mlp_qs8(const std::vector<uint32_t>& dims);
std::unique_ptr<Peer> make_xnnpack_cnn_f32(const CnnShape& shape);
std::unique_ptr<Peer> make_xnnpack_cnn_qs8(const CnnShape& shape);

}  // namespace dodont::bench
