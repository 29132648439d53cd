// The op plan: every op of a model decoded once, at state_init, into a fixed-size record in the
// arena (TFLM's Prepare caching op data). graph_run then reads these records only: no file record,
// section table or tensor lookup per step (0.09 us of a 256-wide policy's 1.41 us step).
#pragma once

#include <cstdint>

#include "dodont/model_file.h"
#include "dodont/runtime.h"
#include "kernels/kernel_params.h"

namespace dodont {

// Which kernel runs the op; the kernel set itself is chosen at run time (state_use_kernels), so a
// plan is valid for every set.
enum class Step : uint32_t {
  kNone = 0,  // an op of a float graph: the executor never runs it
  kFullyConnected16x8,
  kFullyConnected16x8Blocked,
  kFullyConnected16x16,
  kFullyConnected8x8,
  kConv2d8x8,
  kRelu8,
  kRelu16,
  kRelu32,
  kLookup8,   // tanh, sigmoid, elu through the file's table
  kLookup16,  // the same, 513 entries with interpolation
  kConcat,
  kRequantize,
};

struct ElementwiseParams {
  const void* table;  // lookups only
  uint64_t elements;
  int32_t zero_point;  // relu only
};

struct RequantizeParams {
  const int32_t* offset;  // nullptr when the op has none
  const int32_t* multiplier;
  const int32_t* shift;
  uint64_t elements;
  uint32_t input_dtype, output_dtype;
  int32_t output_zero_point;
  int32_t act_min, act_max;
};

struct ConcatParams {
  uint32_t input_count;
  const uint8_t* inputs[format::kMaxIo];  // in the arena
  uint64_t bytes[format::kMaxIo];
};

struct PreparedOp {
  Step step;
  const uint8_t* input;  // the first input's bytes in the arena
  uint8_t* output;
  union {
    FullyConnectedParams fully_connected;
    Conv2dParams conv2d;
    ElementwiseParams elementwise;
    RequantizeParams requantize;
    ConcatParams concat;
  };
};

// Every op gets a record of this size (a multiple of the 64-byte alignment, so records start on
// cache lines); the plan starts at the activations' size rounded up to 64.
inline constexpr uint64_t kPreparedOpBytes = 128;
static_assert(sizeof(PreparedOp) <= kPreparedOpBytes, "a prepared op must fit its record");

constexpr uint64_t plan_offset(uint64_t activation_bytes) {
  return format::round_up(activation_bytes, format::kDataAlignment);
}

// How many records the plan holds: one per op (indexed like the ops) when any graph is integer,
// none for a file of float graphs only, whose arena stays empty.
inline uint32_t planned_op_count(const Model& m) {
  for (uint32_t g = 0; g < m.graph_count; ++g)
    if (!(model_graph(m, g).flags & format::kGraphFlagFloat)) return m.op_count;
  return 0;
}

// What Model::arena_bytes holds: the activations, then the op plan.
constexpr uint64_t executor_arena_bytes(uint64_t activation_bytes, uint32_t planned_ops) {
  return planned_ops == 0
             ? activation_bytes
             : plan_offset(activation_bytes) + uint64_t{planned_ops} * kPreparedOpBytes;
}

}  // namespace dodont
