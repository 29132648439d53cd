// The dodont fixed-point runtime: load a model file in place, then run its integer graphs in one
// caller-provided arena.
//
// Lifetimes and ownership (all of it belongs to the caller):
//   - the file bytes: read in place, never written, must outlive the Model and be 8-byte aligned;
//   - the Model: a plain view of those bytes, filled by model_load(), immutable afterwards;
//   - the arena: every mutable byte (the activations, then the ops decoded by state_init); at
//   least model.arena_bytes bytes, 64-byte aligned.
// Nothing here allocates, throws, uses floating point or calls libm. Functions that read the model
// take it first; functions that change state take the State second (MuJoCo's mj_ convention).
#pragma once

#include <cstddef>
#include <cstdint>

#include "dodont/model_file.h"

namespace dodont {

// Every kind of defect the loader can find has its own code; the message says where and why.
enum class Status : int {
  kOk = 0,
  kTooSmall,
  kBadMagic,
  kUnsupportedVersion,
  kBadHeader,
  kSizeMismatch,
  kBadChecksum,
  kBadSectionTable,
  kBadSection,
  kMissingSection,
  kBadMetadata,
  kBadTensor,
  kBadValue,
  kBadOp,
  kBadGraph,
  kBadQuantization,
  kAccumulatorOverflow,
  kBadArenaPlan,
  kBadSelftest,
  kMisalignedBuffer,
  kNotFound,
  kFloatGraph,
  kArenaTooSmall,
  kSelftestMismatch,
};
const char* status_name(Status s);

// A caller-provided buffer for the one-line error message (MuJoCo's error/error_sz).
struct Error {
  char message[256];
};

// Views decoded from validated records. Pointers point into the file.
struct TensorView {
  char name[format::kTensorNameBytes];  // NUL-terminated copy
  uint32_t dtype;
  uint32_t rank;
  uint32_t dims[4];
  uint64_t elements;
  uint64_t bytes;
  uint64_t file_offset;  // absolute offset of the data in the file
  const void* data;
};

struct ValueView {
  uint32_t dtype;
  uint32_t dims[3];  // height, width, channels
  int32_t zero_point;
  uint32_t arena_offset;
  uint32_t graph;
  uint64_t elements;
  uint64_t bytes;
};

struct OpView {
  uint32_t op;
  uint32_t input_count;
  uint32_t inputs[format::kMaxIo];
  uint32_t output;
  uint32_t tensors[format::kOpTensorSlots];
  int32_t act_min, act_max;
  uint8_t stride_h, stride_w, pad_h, pad_w;
};

struct GraphView {
  char name[format::kGraphNameBytes];  // NUL-terminated copy
  uint32_t first_op, op_count;
  uint32_t first_value, value_count;
  uint32_t input_count, output_count;
  uint32_t inputs[format::kMaxIo];
  uint32_t outputs[format::kMaxIo];
  uint32_t flags;
};

struct SelftestView {
  uint32_t graph;
  uint32_t vector_count;
  uint32_t input_tensors[format::kMaxIo];
  uint32_t output_tensors[format::kMaxIo];
};

struct MetaView {
  const uint8_t* key;  // not NUL-terminated
  uint32_t key_bytes;
  uint32_t type;         // format::MetaType
  uint32_t array_type;   // element type when type is kArray
  uint32_t count;        // string bytes, array elements, 1 for scalars
  const uint8_t* value;  // first byte of the value (after the length fields)
  const uint8_t* raw;    // the value as encoded (after the type field), for copying entries
  uint64_t raw_bytes;
};

// A loaded, validated model: a view of the file's bytes (the immutable half, like mjModel).
struct Model {
  const uint8_t* file;
  uint64_t file_bytes;
  uint16_t version_major, version_minor;
  uint64_t activation_bytes;  // the header's arena_bytes: the activations' plan (FORMAT.md §6)
  // What state_init needs: the activations rounded up to 64 bytes, then one decoded record per op
  // (the op plan, executor/op_plan.h), so graph_run reads no file record.
  uint64_t arena_bytes;
  const uint8_t* sections[format::kSectionKindCount];  // nullptr when absent
  uint64_t section_bytes[format::kSectionKindCount];
  uint64_t section_offsets[format::kSectionKindCount];
  uint32_t metadata_count, tensor_count, value_count, op_count, graph_count, selftest_count;
};

struct LoadOptions {
  bool verify_checksum = true;  // false only for fuzzing and for repairing tools
};

// Validates every byte of `data` (FORMAT.md §8) and fills `out`. On failure returns the defect's
// code, writes one line to `err` (nullable) and leaves `out` unusable.
Status model_load(const uint8_t* data, size_t size, Model* out, Error* err,
                  const LoadOptions& options = LoadOptions{});

// Record accessors for a loaded model. Indices must be below the matching count.
TensorView model_tensor(const Model& m, uint32_t index);
ValueView model_value(const Model& m, uint32_t index);
OpView model_op(const Model& m, uint32_t index);
GraphView model_graph(const Model& m, uint32_t index);
SelftestView model_selftest(const Model& m, uint32_t index);
MetaView model_meta(const Model& m, uint32_t index);

// Lookups by name; return format::kNone when absent.
uint32_t model_find_graph(const Model& m, const char* name);
uint32_t model_find_tensor(const Model& m, const char* name);
uint32_t model_find_meta(const Model& m, const char* key);
// Typed metadata getters; return false when the key is absent or of another type.
bool model_meta_u32(const Model& m, const char* key, uint32_t* out);
bool model_meta_i64(const Model& m, const char* key, int64_t* out);
bool model_meta_string(const Model& m, const char* key, const char** out, uint32_t* bytes);

// Which kernels run the ops. Every set produces the reference's bytes exactly.
enum class KernelChoice : int {
  kAuto = 0,       // the fastest the CPU supports
  kReference = 1,  // the scalar specification
};
// Name of the kernel set that kAuto selects on this machine ("reference", "avx2", "avx512vnni",
// "neon").
const char* kernels_auto_name();
// The kernel sets this build and CPU can run, slowest first: index 0 is "reference", the last one
// is what kAuto picks. kernels_name() returns nullptr for an index out of [0, kernels_count()).
int kernels_count();
const char* kernels_name(int index);

struct PreparedOp;  // an op decoded for the executor (executor/op_plan.h)

// The mutable half (like mjData): the arena and the chosen kernels.
struct State {
  uint8_t* arena;
  size_t arena_bytes;
  int kernels;             // internal kernel-set index
  const PreparedOp* plan;  // model.op_count records in the arena, after the activations
};

// Binds an arena to a model and decodes every op of its integer graphs into the arena's op plan
// (once, like TFLM's Prepare), so graph_run only dispatches. Fails when the arena is too small or
// not 64-byte aligned. The arena must not move while the state is used, and the caller writes only
// graph inputs into it (the op plan lives past model.activation_bytes).
Status state_init(const Model& m, uint8_t* arena, size_t arena_bytes, KernelChoice kernels,
                  State* out, Error* err);

// Switches an initialised state to the kernel set called `name` (one of kernels_name()); fails
// with kNotFound, and leaves the state as it was, when that set is absent.
Status state_use_kernels(State& s, const char* name, Error* err);

// Where the caller writes graph input `i` and reads graph output `i` (in the arena).
void* graph_input(const Model& m, State& s, uint32_t graph, uint32_t i);
const void* graph_output(const Model& m, const State& s, uint32_t graph, uint32_t i);

// Runs one integer graph on the inputs already in the arena. Fails only for float graphs.
Status graph_run(const Model& m, State& s, uint32_t graph);

// Runs only op `k` (0-based within the graph): layer-by-layer debugging runs k = 0, 1, ... in order
// and reads each op's output with value_data() before the next op may reuse its memory.
Status graph_run_op(const Model& m, State& s, uint32_t graph, uint32_t k);

// Bytes of value `v` in the arena (for layer-by-layer debugging).
const void* value_data(const Model& m, const State& s, uint32_t v);

// Runs every self-test vector of the model. On a mismatch, names the graph, vector, output and
// element in `err` and returns kSelftestMismatch.
Status model_selftest(const Model& m, State& s, Error* err);

}  // namespace dodont
