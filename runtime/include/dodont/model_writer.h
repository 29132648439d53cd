// Host-side writer of model files (models/FORMAT.md): used by the exporter, the trainer and tests.
// It allocates freely and is never linked into robot binaries. Every file it produces is loaded
// back through the runtime's validating reader before finish() returns, and its self-test outputs
// are computed by the runtime's reference kernels.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "dodont/model_file.h"

namespace dodont {

struct OpSpec {
  format::OpType op;
  std::vector<uint32_t> inputs;  // graph-local value indices
  uint32_t output;               // graph-local value index
  std::array<uint32_t, format::kOpTensorSlots> tensors = {
      format::kNone, format::kNone, format::kNone, format::kNone, format::kNone, format::kNone};
  int32_t act_min = 0, act_max = 0;  // integer graphs: the output clamp
  uint8_t stride_h = 0, stride_w = 0, pad_h = 0, pad_w = 0;
};

class ModelWriter {
 public:
  // Metadata (FORMAT.md §5.1); a key set twice keeps the last value.
  void set_u32(const std::string& key, uint32_t v);
  void set_i32(const std::string& key, int32_t v);
  void set_u64(const std::string& key, uint64_t v);
  void set_i64(const std::string& key, int64_t v);
  void set_f32(const std::string& key, float v);
  void set_f64(const std::string& key, double v);
  void set_string(const std::string& key, const std::string& v);
  void set_array_i32(const std::string& key, const std::vector<int32_t>& v);
  void set_array_f32(const std::string& key, const std::vector<float>& v);
  void set_array_string(const std::string& key, const std::vector<std::string>& v);
  // Copies an entry as encoded in a file (MetaView::type and raw bytes), e.g. from a checkpoint
  // into the deployable exported from it.
  void set_raw(const std::string& key, uint32_t type, const uint8_t* raw, uint64_t raw_bytes);

  // Adds a tensor (data copied, dims outermost first) and returns its handle for OpSpec::tensors.
  // `data` holds the tensor's bytes as stored: for s8_blocked, pack_blocked_s8's output.
  uint32_t add_tensor(const std::string& name, format::DType dtype,
                      const std::vector<uint32_t>& dims, const void* data);

  // Graphs are built from graph-local value indices; finish() lays them out.
  uint32_t add_graph(const std::string& name, bool is_float);
  uint32_t add_value(uint32_t graph, format::DType dtype, std::array<uint32_t, 3> dims,
                     int32_t zero_point = 0);
  void add_op(uint32_t graph, const OpSpec& op);
  void set_graph_io(uint32_t graph, const std::vector<uint32_t>& inputs,
                    const std::vector<uint32_t>& outputs);
  // Self-test inputs for an integer graph: one byte vector per graph input, holding
  // vector_count inputs back to back in the input's dtype. finish() computes the outputs.
  void add_selftest(uint32_t graph, uint32_t vector_count,
                    const std::vector<std::vector<uint8_t>>& inputs);

  // Serialises, plans the arena, computes self-test outputs, validates the result with the
  // runtime's loader. Returns false with a one-line message on any defect.
  bool finish(std::vector<uint8_t>* out, std::string* error) const;

 private:
  struct Tensor {
    std::string name;
    format::DType dtype;
    std::vector<uint32_t> dims;
    std::vector<uint8_t> bytes;
  };
  struct Value {
    format::DType dtype;
    std::array<uint32_t, 3> dims;
    int32_t zero_point;
  };
  struct Selftest {
    uint32_t vector_count;
    std::vector<std::vector<uint8_t>> inputs;
  };
  struct Graph {
    std::string name;
    bool is_float;
    std::vector<Value> values;
    std::vector<OpSpec> ops;
    std::vector<uint32_t> inputs, outputs;
    std::vector<Selftest> selftests;
  };
  void set_meta(const std::string& key, format::MetaType type, std::vector<uint8_t> value);
  bool serialise(const std::vector<Tensor>& tensors, const std::vector<uint8_t>* selftests,
                 uint32_t selftest_count, std::vector<uint8_t>* out, std::string* error) const;

  std::map<std::string, std::vector<uint8_t>> meta_;  // key -> type and value bytes
  std::vector<Tensor> tensors_;
  std::vector<Graph> graphs_;
};

// Writes bytes atomically (temporary file, then rename), so an existing file is never left half
// written.
bool write_file_atomic(const std::string& path, const std::vector<uint8_t>& bytes,
                       std::string* error);

// Row-major s8 weights [n, k] in the s8_blocked layout (FORMAT.md §5.2), padding zero.
std::vector<int8_t> pack_blocked_s8(const int8_t* row_major, uint32_t n, uint32_t k);

// Whether the writers store a 16x8 layer of n output channels s8_blocked: from one whole block of
// 16 channels up. A narrower layer fills one block partly and leaves the kernel a single latency
// chain, so row-major is faster there (dodont-bench-runtime, avx512vnni: 1024->12 0.15 us
// row-major against 0.23 us blocked, 256->12 0.08 against 0.10).
constexpr bool blocked_weights_pay(uint32_t n) {
  return n >= format::kBlockChannels;
}

}  // namespace dodont
