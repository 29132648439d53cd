// The graph executor: runs a validated integer graph op by op in the caller's arena, and checks
// the file's self-test vectors. No allocation, no floating point, no error path but float graphs.
#include <cstring>

#include "dodont/runtime.h"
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
void run_requantize_from(const Model& m, const OpView& o, const In* x, uint8_t* y,
                         const ValueView& out) {
  const int32_t* offset = o.tensors[kSlotInputOffset] == kNone
                              ? nullptr
                              : tensor_data<int32_t>(m, o.tensors[kSlotInputOffset]);
  const int32_t* mult = tensor_data<int32_t>(m, o.tensors[kSlotMultiplier]);
  const int32_t* shift = tensor_data<int32_t>(m, o.tensors[kSlotShift]);
  if (out.dtype == static_cast<uint32_t>(DType::kS8)) {
    ref::requantize_elements(x, reinterpret_cast<int8_t*>(y), out.elements, offset, mult, shift,
                             out.zero_point, o.act_min, o.act_max);
  } else {
    ref::requantize_elements(x, reinterpret_cast<int16_t*>(y), out.elements, offset, mult, shift,
                             out.zero_point, o.act_min, o.act_max);
  }
}

void run_op(const Model& m, State& s, const KernelSet& k, const OpView& o) {
  const ValueView in = model_value(m, o.inputs[0]);
  const ValueView out = model_value(m, o.output);
  const uint8_t* x = value_ptr(m, s, o.inputs[0]);
  uint8_t* y = value_ptr(m, s, o.output);
  const bool is16 = in.dtype == static_cast<uint32_t>(DType::kS16);
  switch (static_cast<OpType>(o.op)) {
    case OpType::kFullyConnected:
      if (is16) {
        const FullyConnectedParams p = fc_params(m, o, in, out);
        (p.weights16         ? k.fully_connected_16x16
         : p.weights_blocked ? k.fully_connected_16x8_blocked
                             : k.fully_connected_16x8)(p, reinterpret_cast<const int16_t*>(x),
                                                       reinterpret_cast<int16_t*>(y));
      } else {
        k.fully_connected_8x8(fc_params(m, o, in, out), reinterpret_cast<const int8_t*>(x),
                              reinterpret_cast<int8_t*>(y));
      }
      return;
    case OpType::kConv2d:
      k.conv2d_8x8(conv_params(m, o, in, out), reinterpret_cast<const int8_t*>(x),
                   reinterpret_cast<int8_t*>(y));
      return;
    case OpType::kRelu:
      if (is16) {
        ref::relu(reinterpret_cast<const int16_t*>(x), reinterpret_cast<int16_t*>(y), in.elements,
                  in.zero_point);
      } else if (in.dtype == static_cast<uint32_t>(DType::kS8)) {
        ref::relu(reinterpret_cast<const int8_t*>(x), reinterpret_cast<int8_t*>(y), in.elements,
                  in.zero_point);
      } else {
        ref::relu(reinterpret_cast<const int32_t*>(x), reinterpret_cast<int32_t*>(y), in.elements,
                  in.zero_point);
      }
      return;
    case OpType::kTanh:
    case OpType::kSigmoid:
    case OpType::kElu:
      if (is16) {
        k.lookup_s16(tensor_data<int16_t>(m, o.tensors[kSlotTable]),
                     reinterpret_cast<const int16_t*>(x), reinterpret_cast<int16_t*>(y),
                     in.elements);
      } else {
        k.lookup_s8(tensor_data<int8_t>(m, o.tensors[kSlotTable]),
                    reinterpret_cast<const int8_t*>(x), reinterpret_cast<int8_t*>(y), in.elements);
      }
      return;
    case OpType::kConcat: {
      uint64_t at = 0;
      for (uint32_t i = 0; i < o.input_count; ++i) {
        const ValueView v = model_value(m, o.inputs[i]);
        std::memcpy(y + at, value_ptr(m, s, o.inputs[i]), static_cast<size_t>(v.bytes));
        at += v.bytes;
      }
      return;
    }
    case OpType::kRequantize:
      switch (static_cast<DType>(in.dtype)) {
        case DType::kS8:
          run_requantize_from(m, o, reinterpret_cast<const int8_t*>(x), y, out);
          return;
        case DType::kS16:
          run_requantize_from(m, o, reinterpret_cast<const int16_t*>(x), y, out);
          return;
        default:
          run_requantize_from(m, o, reinterpret_cast<const int32_t*>(x), y, out);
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
  for (uint32_t oi = g.first_op; oi < g.first_op + g.op_count; ++oi)
    run_op(m, s, k, model_op(m, oi));
  return Status::kOk;
}

Status graph_run_op(const Model& m, State& s, uint32_t graph, uint32_t k) {
  const GraphView g = model_graph(m, graph);
  if (g.flags & kGraphFlagFloat) return Status::kFloatGraph;
  if (k >= g.op_count) return Status::kNotFound;
  run_op(m, s, *kernel_set(s.kernels), model_op(m, g.first_op + k));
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
