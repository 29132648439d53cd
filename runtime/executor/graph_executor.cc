// The graph executor: runs a validated integer graph op by op in the caller's arena, and checks
// the file's self-test vectors. state_init decodes the ops once (executor/op_plan.h); graph_run
// only dispatches. No allocation, no floating point, no error path but float graphs.
#include <cstring>
#include <new>

#include "dodont/runtime.h"
#include "executor/op_plan.h"
#include "kernels/kernel_set.h"
#include "kernels/reference/elementwise.h"
#include "loader/message.h"

namespace dodont {

using namespace format;
using detail::Fail;

namespace {

template <typename T>
const T* tensor_data(const Model& m, uint32_t t) {
  return static_cast<const T*>(model_tensor(m, t).data);
}

uint8_t* value_ptr(const Model& m, const State& s, uint32_t v) {
  return s.arena + model_value(m, v).arena_offset;
}

FullyConnectedParams fc_params(const Model& m, const OpView& o, const ValueView& in,
                               const ValueView& out) {
  FullyConnectedParams p{};
  p.input_elements = static_cast<uint32_t>(in.elements);
  p.output_elements = static_cast<uint32_t>(out.elements);
  const TensorView w = model_tensor(m, o.tensors[kSlotWeights]);
  if (w.dtype == static_cast<uint32_t>(DType::kS16)) {
    p.weights16 = static_cast<const int16_t*>(w.data);
  } else if (w.dtype == static_cast<uint32_t>(DType::kS8Blocked)) {
    p.weights_blocked = static_cast<const int8_t*>(w.data);
  } else {
    p.weights = static_cast<const int8_t*>(w.data);
  }
  p.bias = model_tensor(m, o.tensors[kSlotBias]).data;
  p.multiplier = tensor_data<int32_t>(m, o.tensors[kSlotMultiplier]);
  p.shift = tensor_data<int32_t>(m, o.tensors[kSlotShift]);
  p.output_zero_point = out.zero_point;
  p.act_min = o.act_min;
  p.act_max = o.act_max;
  return p;
}

Conv2dParams conv_params(const Model& m, const OpView& o, const ValueView& in,
                         const ValueView& out) {
  const TensorView w = model_tensor(m, o.tensors[kSlotWeights]);
  Conv2dParams p{};
  p.in_h = in.dims[0];
  p.in_w = in.dims[1];
  p.in_c = in.dims[2];
  p.out_h = out.dims[0];
  p.out_w = out.dims[1];
  p.out_c = out.dims[2];
  p.kernel_h = w.dims[1];
  p.kernel_w = w.dims[2];
  p.stride_h = o.stride_h;
  p.stride_w = o.stride_w;
  p.pad_h = o.pad_h;
  p.pad_w = o.pad_w;
  p.input_zero_point = in.zero_point;
  p.weights = static_cast<const int8_t*>(w.data);
  p.bias = tensor_data<int32_t>(m, o.tensors[kSlotBias]);
  p.multiplier = tensor_data<int32_t>(m, o.tensors[kSlotMultiplier]);
  p.shift = tensor_data<int32_t>(m, o.tensors[kSlotShift]);
  p.output_zero_point = out.zero_point;
  p.act_min = o.act_min;
  p.act_max = o.act_max;
  return p;
}

template <typename In>
void requantize_from(const RequantizeParams& p, const In* x, uint8_t* y) {
  if (p.output_dtype == static_cast<uint32_t>(DType::kS8)) {
    ref::requantize_elements(x, reinterpret_cast<int8_t*>(y), p.elements, p.offset, p.multiplier,
                             p.shift, p.output_zero_point, p.act_min, p.act_max);
  } else {
    ref::requantize_elements(x, reinterpret_cast<int16_t*>(y), p.elements, p.offset, p.multiplier,
                             p.shift, p.output_zero_point, p.act_min, p.act_max);
  }
}

// Decodes op `index` of a validated model into `p`: the only place that reads op records for the
// executor.
void prepare_op(const Model& m, uint8_t* arena, uint32_t index, PreparedOp* p) {
  const OpView o = model_op(m, index);
  const ValueView in = model_value(m, o.inputs[0]);
  const ValueView out = model_value(m, o.output);
  p->input = arena + in.arena_offset;
  p->output = arena + out.arena_offset;
  const bool is16 = in.dtype == static_cast<uint32_t>(DType::kS16);
  switch (static_cast<OpType>(o.op)) {
    case OpType::kFullyConnected:
      p->fully_connected = fc_params(m, o, in, out);
      p->step = !is16                                ? Step::kFullyConnected8x8
                : p->fully_connected.weights16       ? Step::kFullyConnected16x16
                : p->fully_connected.weights_blocked ? Step::kFullyConnected16x8Blocked
                                                     : Step::kFullyConnected16x8;
      return;
    case OpType::kConv2d:
      p->conv2d = conv_params(m, o, in, out);
      p->step = Step::kConv2d8x8;
      return;
    case OpType::kRelu:
      p->elementwise = ElementwiseParams{nullptr, in.elements, in.zero_point};
      p->step = is16                                            ? Step::kRelu16
                : in.dtype == static_cast<uint32_t>(DType::kS8) ? Step::kRelu8
                                                                : Step::kRelu32;
      return;
    case OpType::kTanh:
    case OpType::kSigmoid:
    case OpType::kElu:
      p->elementwise =
          ElementwiseParams{model_tensor(m, o.tensors[kSlotTable]).data, in.elements, 0};
      p->step = is16 ? Step::kLookup16 : Step::kLookup8;
      return;
    case OpType::kConcat:
      p->concat = ConcatParams{};
      p->concat.input_count = o.input_count;
      for (uint32_t i = 0; i < o.input_count; ++i) {
        const ValueView v = model_value(m, o.inputs[i]);
        p->concat.inputs[i] = arena + v.arena_offset;
        p->concat.bytes[i] = v.bytes;
      }
      p->step = Step::kConcat;
      return;
    case OpType::kRequantize: {
      RequantizeParams& r = p->requantize;
      r.offset = o.tensors[kSlotInputOffset] == kNone
                     ? nullptr
                     : tensor_data<int32_t>(m, o.tensors[kSlotInputOffset]);
      r.multiplier = tensor_data<int32_t>(m, o.tensors[kSlotMultiplier]);
      r.shift = tensor_data<int32_t>(m, o.tensors[kSlotShift]);
      r.elements = out.elements;
      r.input_dtype = in.dtype;
      r.output_dtype = out.dtype;
      r.output_zero_point = out.zero_point;
      r.act_min = o.act_min;
      r.act_max = o.act_max;
      p->step = Step::kRequantize;
      return;
    }
  }
}

void run_op(const KernelSet& k, const PreparedOp& p) {
  const uint8_t* x = p.input;
  uint8_t* y = p.output;
  const auto* x16 = reinterpret_cast<const int16_t*>(x);
  auto* y16 = reinterpret_cast<int16_t*>(y);
  const auto* x8 = reinterpret_cast<const int8_t*>(x);
  auto* y8 = reinterpret_cast<int8_t*>(y);
  const ElementwiseParams& e = p.elementwise;
  switch (p.step) {
    case Step::kNone:
      return;
    case Step::kFullyConnected16x8:
      k.fully_connected_16x8(p.fully_connected, x16, y16);
      return;
    case Step::kFullyConnected16x8Blocked:
      k.fully_connected_16x8_blocked(p.fully_connected, x16, y16);
      return;
    case Step::kFullyConnected16x16:
      k.fully_connected_16x16(p.fully_connected, x16, y16);
      return;
    case Step::kFullyConnected8x8:
      k.fully_connected_8x8(p.fully_connected, x8, y8);
      return;
    case Step::kConv2d8x8:
      k.conv2d_8x8(p.conv2d, x8, y8);
      return;
    case Step::kRelu8:
      ref::relu(x8, y8, e.elements, e.zero_point);
      return;
    case Step::kRelu16:
      ref::relu(x16, y16, e.elements, e.zero_point);
      return;
    case Step::kRelu32:
      ref::relu(reinterpret_cast<const int32_t*>(x), reinterpret_cast<int32_t*>(y), e.elements,
                e.zero_point);
      return;
    case Step::kLookup8:
      k.lookup_s8(static_cast<const int8_t*>(e.table), x8, y8, e.elements);
      return;
    case Step::kLookup16:
      k.lookup_s16(static_cast<const int16_t*>(e.table), x16, y16, e.elements);
      return;
    case Step::kConcat: {
      uint64_t at = 0;
      for (uint32_t i = 0; i < p.concat.input_count; ++i) {
        std::memcpy(y + at, p.concat.inputs[i], static_cast<size_t>(p.concat.bytes[i]));
        at += p.concat.bytes[i];
      }
      return;
    }
    case Step::kRequantize:
      switch (static_cast<DType>(p.requantize.input_dtype)) {
        case DType::kS8:
          requantize_from(p.requantize, x8, y);
          return;
        case DType::kS16:
          requantize_from(p.requantize, x16, y);
          return;
        default:
          requantize_from(p.requantize, reinterpret_cast<const int32_t*>(x), y);
          return;
      }
  }
}

}  // namespace

const char* kernels_auto_name() {
  return kernel_set(kernel_set_auto())->name;
}

int kernels_count() {
  return kernel_set_count();
}

const char* kernels_name(int index) {
  const KernelSet* k = kernel_set(index);
  return k ? k->name : nullptr;
}

Status state_use_kernels(State& s, const char* name, Error* err) {
  if (err) err->message[0] = '\0';
  const int index = kernel_set_find(name);
  if (index < 0) {
    return Fail(err, Status::kNotFound)
        .s("kernel set '")
        .s(name ? name : "(null)")
        .s("' is not built or this CPU cannot run it");
  }
  s.kernels = index;
  return Status::kOk;
}

Status state_init(const Model& m, uint8_t* arena, size_t arena_bytes, KernelChoice kernels,
                  State* out, Error* err) {
  if (err) err->message[0] = '\0';
  if (arena_bytes < m.arena_bytes) {
    return Fail(err, Status::kArenaTooSmall)
        .s("arena of ")
        .u(arena_bytes)
        .s(" bytes is smaller than the model's plan of ")
        .u(m.arena_bytes);
  }
  if (m.arena_bytes && (!arena || reinterpret_cast<uintptr_t>(arena) % kDataAlignment != 0)) {
    return Fail(err, Status::kArenaTooSmall).s("arena is null or not 64-byte aligned");
  }
  out->arena = arena;
  out->arena_bytes = arena_bytes;
  out->kernels = kernels == KernelChoice::kReference ? kKernelSetReference : kernel_set_auto();
  out->plan = nullptr;
  const uint32_t planned = planned_op_count(m);
  if (planned == 0) return Status::kOk;
  // The records go where the loader sized them (Model::arena_bytes); placement new only.
  auto* plan = reinterpret_cast<PreparedOp*>(arena + plan_offset(m.activation_bytes));
  for (uint32_t i = 0; i < planned; ++i) new (&plan[i]) PreparedOp{};
  for (uint32_t gi = 0; gi < m.graph_count; ++gi) {
    const GraphView g = model_graph(m, gi);
    if (g.flags & kGraphFlagFloat) continue;  // float graphs run in the host's float code
    for (uint32_t oi = g.first_op; oi < g.first_op + g.op_count; ++oi)
      prepare_op(m, arena, oi, &plan[oi]);
  }
  out->plan = plan;
  return Status::kOk;
}

void* graph_input(const Model& m, State& s, uint32_t graph, uint32_t i) {
  return value_ptr(m, s, model_graph(m, graph).inputs[i]);
}

const void* graph_output(const Model& m, const State& s, uint32_t graph, uint32_t i) {
  return value_ptr(m, s, model_graph(m, graph).outputs[i]);
}

const void* value_data(const Model& m, const State& s, uint32_t v) {
  return value_ptr(m, s, v);
}

Status graph_run(const Model& m, State& s, uint32_t graph) {
  const GraphView g = model_graph(m, graph);
  if (g.flags & kGraphFlagFloat) return Status::kFloatGraph;
  const KernelSet& k = *kernel_set(s.kernels);
  const PreparedOp* plan = s.plan + g.first_op;
  for (uint32_t i = 0; i < g.op_count; ++i) run_op(k, plan[i]);
  return Status::kOk;
}

Status graph_run_op(const Model& m, State& s, uint32_t graph, uint32_t k) {
  const GraphView g = model_graph(m, graph);
  if (g.flags & kGraphFlagFloat) return Status::kFloatGraph;
  if (k >= g.op_count) return Status::kNotFound;
  run_op(*kernel_set(s.kernels), s.plan[g.first_op + k]);
  return Status::kOk;
}

Status model_selftest(const Model& m, State& s, Error* err) {
  if (err) err->message[0] = '\0';
  for (uint32_t si = 0; si < m.selftest_count; ++si) {
    const SelftestView st = model_selftest(m, si);
    const GraphView g = model_graph(m, st.graph);
    for (uint32_t vec = 0; vec < st.vector_count; ++vec) {
      for (uint32_t i = 0; i < g.input_count; ++i) {
        const ValueView v = model_value(m, g.inputs[i]);
        const uint8_t* src = static_cast<const uint8_t*>(model_tensor(m, st.input_tensors[i]).data);
        std::memcpy(graph_input(m, s, st.graph, i), src + uint64_t{vec} * v.bytes,
                    static_cast<size_t>(v.bytes));
      }
      graph_run(m, s, st.graph);
      for (uint32_t o = 0; o < g.output_count; ++o) {
        const ValueView v = model_value(m, g.outputs[o]);
        const uint8_t* want =
            static_cast<const uint8_t*>(model_tensor(m, st.output_tensors[o]).data) +
            uint64_t{vec} * v.bytes;
        const uint8_t* got = static_cast<const uint8_t*>(graph_output(m, s, st.graph, o));
        if (std::memcmp(want, got, static_cast<size_t>(v.bytes)) == 0) continue;
        const size_t size = dtype_size(v.dtype);
        uint64_t e = 0;
        while (std::memcmp(want + e * size, got + e * size, size) == 0) ++e;
        int64_t a = 0, b = 0;
        switch (static_cast<DType>(v.dtype)) {
          case DType::kS8:
            a = reinterpret_cast<const int8_t*>(want)[e];
            b = reinterpret_cast<const int8_t*>(got)[e];
            break;
          case DType::kS16:
            a = reinterpret_cast<const int16_t*>(want)[e];
            b = reinterpret_cast<const int16_t*>(got)[e];
            break;
          default:
            a = reinterpret_cast<const int32_t*>(want)[e];
            b = reinterpret_cast<const int32_t*>(got)[e];
            break;
        }
        return Fail(err, Status::kSelftestMismatch)
            .s("graph '")
            .s(g.name)
            .s("' vector ")
            .u(vec)
            .s(" output ")
            .u(o)
            .s(" element ")
            .u(e)
            .s(": expected ")
            .i(a)
            .s(", got ")
            .i(b)
            .s(" (kernels: ")
            .s(kernel_set(s.kernels)->name)
            .s(")");
      }
    }
  }
  return Status::kOk;
}

}  // namespace dodont
