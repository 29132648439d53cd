// The benchmark's integer models, written with the model writer like an exported file: a 16x8
// MLP policy with tanh hidden layers and an 8x8 CNN scorer (peer.h gives the shapes).
#pragma once

#include <cstdint>
#include <vector>

#include "peer.h"

namespace dodont::bench {

// Graph "policy": s16 input of dims[0], fully connected + s16 tanh per hidden layer, linear output;
// the fully connected layers listed in layers16 (0 = first) take int16 weights (16x16), the others
// s8 weights, s8_blocked as the exporter writes them unless `row_major` (the format 1.1 layout).
std::vector<uint8_t> build_mlp_16x8(const std::vector<uint32_t>& dims, uint64_t seed,
                                    const std::vector<uint32_t>& layers16 = {},
                                    bool row_major = false);
// Graph "scorer": s8 HWC image, conv + relu layers, fully connected + relu, a last fully connected
// layer and an s8 sigmoid.
std::vector<uint8_t> build_cnn_8x8(const CnnShape& shape, uint64_t seed);

uint64_t mlp_macs(const std::vector<uint32_t>& dims);
uint64_t cnn_macs(const CnnShape& shape);

}  // namespace dodont::bench
