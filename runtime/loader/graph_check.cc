// The loader's graph checks: values, ops, graphs, quantisation domains, accumulator bounds, the
// arena plan and the self-test records (models/FORMAT.md §5.3–7). After these pass, running any
// graph on any input stays in bounds and overflows nothing.
#include "loader/graph_check.h"

#include "loader/message.h"

namespace dodont {

using namespace format;
using detail::Fail;

namespace {

constexpr uint32_t kMaxGraphs = 16;

bool is_int_dtype(uint32_t d) {
  return d == static_cast<uint32_t>(DType::kS8) || d == static_cast<uint32_t>(DType::kS16) ||
         d == static_cast<uint32_t>(DType::kS32);
}

void dtype_range(uint32_t d, int64_t* lo, int64_t* hi) {
  switch (static_cast<DType>(d)) {
    case DType::kS8:
      *lo = -128;
      *hi = 127;
      return;
    case DType::kS16:
      *lo = -32768;
      *hi = 32767;
      return;
    default:
      *lo = INT32_MIN;
      *hi = INT32_MAX;
      return;
  }
}

// Context for messages: "graph 'policy' op 3 (fully_connected): ..."
Fail op_fail(Error* err, Status code, const GraphView& g, uint32_t op_index, uint32_t op) {
  return Fail(err, code)
      .s("graph '")
      .s(g.name)
      .s("' op ")
      .u(op_index)
      .s(" (")
      .s(op_name(op))
      .s("): ");
}

// A tensor of the expected dtype and shape (dims outermost first; rank = number of dims given).
bool tensor_is(const Model& m, uint32_t t, uint32_t dtype, uint32_t rank, const uint32_t* dims) {
  if (t == kNone || t >= m.tensor_count) return false;
  const TensorView v = model_tensor(m, t);
  if (v.dtype != dtype || v.rank != rank) return false;
  for (uint32_t d = 0; d < rank; ++d) {
    if (v.dims[d] != dims[d]) return false;
  }
  return true;
}

// Per-channel multiplier and shift in the requantisation domain.
Status check_requant(const Model& m, const GraphView& g, uint32_t oi, const OpView& o, uint32_t n,
                     Error* err) {
  const uint32_t dims[1] = {n};
  if (!tensor_is(m, o.tensors[kSlotMultiplier], static_cast<uint32_t>(DType::kS32), 1, dims) ||
      !tensor_is(m, o.tensors[kSlotShift], static_cast<uint32_t>(DType::kS32), 1, dims)) {
    return op_fail(err, Status::kBadQuantization, g, oi, o.op)
        .s("multiplier and shift must be s32 tensors of ")
        .u(n)
        .s(" elements");
  }
  const int32_t* mult =
      static_cast<const int32_t*>(model_tensor(m, o.tensors[kSlotMultiplier]).data);
  const int32_t* shift = static_cast<const int32_t*>(model_tensor(m, o.tensors[kSlotShift]).data);
  for (uint32_t c = 0; c < n; ++c) {
    if (mult[c] < kMultiplierMin || shift[c] < kShiftMin || shift[c] > kShiftMax) {
      return op_fail(err, Status::kBadQuantization, g, oi, o.op)
          .s("channel ")
          .u(c)
          .s(": multiplier ")
          .i(mult[c])
          .s(" must be in [2^30, 2^31) and shift ")
          .i(shift[c])
          .s(" in [30, 62]");
    }
  }
  return Status::kOk;
}

// |weight| of one weight: s8 rows in [-127, 127], s16 rows (16x16) in
// [-32767, 32767]; -1 for the excluded most negative value (-128 or -32768).
template <typename W>
int64_t weight_magnitude(W weight) {
  constexpr int64_t limit = sizeof(W) == 1 ? 127 : kWeightMax16x16;
  const int64_t w = weight;
  return w < -limit ? -1 : (w < 0 ? -w : w);
}

// Element [c, k] of a weight tensor: row-major (s8, s16) or s8_blocked.
template <typename W>
struct WeightMatrix {
  const W* data;
  uint64_t taps;
  bool blocked;
  W at(uint64_t c, uint64_t k) const {
    return data[blocked ? blocked_index(c, k, taps) : c * taps + k];
  }
};

// An s8_blocked tensor's padding (channels n.. of the last block, inputs taps.. of each group)
// must be zero, so that kernels may multiply it with anything.
bool blocked_padding_zero(const int8_t* w, uint32_t n, uint64_t taps) {
  const uint64_t rows = round_up(n, kBlockChannels), cols = round_up(taps, kBlockTaps);
  for (uint64_t c = 0; c < rows; ++c) {
    for (uint64_t k = c < n ? taps : 0; k < cols; ++k) {
      if (w[blocked_index(c, k, taps)] != 0) return false;
    }
  }
  return true;
}

// Weighted layers (fully_connected, conv2d): weights in [-127, 127] (s8) or [-32767, 32767] (s16,
// 16x16 only), bias dtype, accumulator bound.
template <typename W>
Status check_weighted(const Model& m, const GraphView& g, uint32_t oi, const OpView& o, uint32_t n,
                      uint64_t taps, bool is16, Error* err) {
  const TensorView wt = model_tensor(m, o.tensors[kSlotWeights]);
  const WeightMatrix<W> w{static_cast<const W*>(wt.data), taps,
                          wt.dtype == static_cast<uint32_t>(DType::kS8Blocked)};
  if constexpr (sizeof(W) == 1) {
    if (w.blocked && !blocked_padding_zero(w.data, n, taps)) {
      return op_fail(err, Status::kBadQuantization, g, oi, o.op)
          .s("s8_blocked weights must be zero in their padding");
    }
  }
  const uint32_t bdims[1] = {n};
  const uint32_t bias_dtype = static_cast<uint32_t>(is16 ? DType::kS64 : DType::kS32);
  if (!tensor_is(m, o.tensors[kSlotBias], bias_dtype, 1, bdims)) {
    return op_fail(err, Status::kBadOp, g, oi, o.op)
        .s("bias must be a ")
        .s(dtype_name(bias_dtype))
        .s(" tensor of ")
        .u(n)
        .s(" elements");
  }
  const void* bias = model_tensor(m, o.tensors[kSlotBias]).data;
  const int64_t max_abs_x = is16 ? 32768 : 128;
  const int64_t bound = is16 ? kAccBound16x8 : kAccBound8x8;
  for (uint32_t c = 0; c < n; ++c) {
    const int64_t b =
        is16 ? static_cast<const int64_t*>(bias)[c] : int64_t{static_cast<const int32_t*>(bias)[c]};
    // |b| + max|x| * sum|w|, stopping as soon as it reaches the bound (no overflow possible:
    // each step adds at most 2^30 to a value below 2^47)
    if (b <= -bound || b >= bound) {
      return op_fail(err, Status::kAccumulatorOverflow, g, oi, o.op)
          .s("channel ")
          .u(c)
          .s(": bias ")
          .i(b)
          .s(" is outside the accumulator");
    }
    int64_t worst = b < 0 ? -b : b;
    for (uint64_t k = 0; k < taps; ++k) {
      const int64_t magnitude = weight_magnitude(w.at(c, k));
      if (magnitude < 0) {
        return op_fail(err, Status::kBadQuantization, g, oi, o.op)
            .s("weight [")
            .u(c)
            .s(", ")
            .u(k)
            .s("] is ")
            .i(w.at(c, k))
            .s("; weights must be in ")
            .s(sizeof(W) == 1 ? "[-127, 127]" : "[-32767, 32767]");
      }
      worst += max_abs_x * magnitude;
      if (worst >= bound) {
        return op_fail(err, Status::kAccumulatorOverflow, g, oi, o.op)
            .s("channel ")
            .u(c)
            .s(": worst-case |accumulator| reaches 2^")
            .u(is16 ? 47 : 31);
      }
    }
  }
  return check_requant(m, g, oi, o, n, err);
}

bool slots_empty(const OpView& o, uint32_t from_slot) {
  for (uint32_t s = from_slot; s < kOpTensorSlots; ++s) {
    if (o.tensors[s] != kNone) return false;
  }
  return true;
}

// Op-specific shape, dtype and tensor rules, for integer and float graphs.
Status check_op(const Model& m, const GraphView& g, uint32_t oi, const OpView& o, bool is_float,
                Error* err) {
  const ValueView out = model_value(m, o.output);
  const ValueView in = model_value(m, o.inputs[0]);
  const uint32_t f32 = static_cast<uint32_t>(DType::kF32);
  if (o.op != static_cast<uint32_t>(OpType::kConv2d) &&
      (o.stride_h | o.stride_w | o.pad_h | o.pad_w)) {
    return op_fail(err, Status::kBadOp, g, oi, o.op).s("stride and padding must be 0");
  }
  int64_t lo, hi;
  dtype_range(out.dtype, &lo, &hi);
  if (!is_float && (o.act_min > o.act_max || o.act_min < lo || o.act_max > hi)) {
    return op_fail(err, Status::kBadOp, g, oi, o.op)
        .s("clamp [")
        .i(o.act_min)
        .s(", ")
        .i(o.act_max)
        .s("] is not inside the output dtype ")
        .s(dtype_name(out.dtype));
  }
  switch (static_cast<OpType>(o.op)) {
    case OpType::kFullyConnected: {
      if (o.input_count != 1 || out.dims[0] != 1 || out.dims[1] != 1) {
        return op_fail(err, Status::kBadOp, g, oi, o.op).s("takes one input, output is 1 x 1 x N");
      }
      const uint32_t n = out.dims[2];
      const uint32_t wdims[2] = {n, static_cast<uint32_t>(in.elements)};
      if (is_float) {
        if (!tensor_is(m, o.tensors[kSlotWeights], f32, 2, wdims) ||
            !tensor_is(m, o.tensors[kSlotBias], f32, 1, wdims) || !slots_empty(o, 2)) {
          return op_fail(err, Status::kBadOp, g, oi, o.op)
              .s("needs f32 weights [")
              .u(n)
              .s(", ")
              .u(in.elements)
              .s("] and f32 bias [")
              .u(n)
              .s("], nothing else");
        }
        return Status::kOk;
      }
      const bool is16 = in.dtype == static_cast<uint32_t>(DType::kS16);
      if (in.dtype != out.dtype || (!is16 && in.dtype != static_cast<uint32_t>(DType::kS8))) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s("input and output must both be s16 (16x8, 16x16) or both s8 (8x8)");
      }
      const uint32_t s16 = static_cast<uint32_t>(DType::kS16);
      const bool w16 = is16 && tensor_is(m, o.tensors[kSlotWeights], s16, 2, wdims);
      const bool blocked = is16 && tensor_is(m, o.tensors[kSlotWeights],
                                             static_cast<uint32_t>(DType::kS8Blocked), 2, wdims);
      if ((!w16 && !blocked &&
           !tensor_is(m, o.tensors[kSlotWeights], static_cast<uint32_t>(DType::kS8), 2, wdims)) ||
          !slots_empty(o, kSlotTable)) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s(is16 ? "weights must be s8 or s8_blocked (16x8) or s16 (16x16) ["
                    : "weights must be s8 [")
            .u(n)
            .s(", ")
            .u(in.elements)
            .s("]; no table or input offset");
      }
      // a 1.0 reader refuses s16 weights (above), so a file holding them must say 1.1
      if (w16 && m.version_minor < kVersionMinor16x16) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s("s16 weights (16x16) need format version 1.1, the file says 1.")
            .u(m.version_minor);
      }
      return w16 ? check_weighted<int16_t>(m, g, oi, o, n, in.elements, true, err)
                 : check_weighted<int8_t>(m, g, oi, o, n, in.elements, is16, err);
    }
    case OpType::kConv2d: {
      if (o.input_count != 1 || o.stride_h == 0 || o.stride_w == 0) {
        return op_fail(err, Status::kBadOp, g, oi, o.op).s("takes one input and strides >= 1");
      }
      const uint32_t w = o.tensors[kSlotWeights];
      if (w == kNone || w >= m.tensor_count) {
        return op_fail(err, Status::kBadOp, g, oi, o.op).s("has no weights");
      }
      const TensorView wt = model_tensor(m, w);
      const uint32_t wdims[4] = {out.dims[2], wt.dims[1], wt.dims[2], in.dims[2]};
      const uint32_t wdtype = is_float ? f32 : static_cast<uint32_t>(DType::kS8);
      if (!tensor_is(m, w, wdtype, 4, wdims)) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s("weights must be ")
            .s(dtype_name(wdtype))
            .s(" [Cout=")
            .u(out.dims[2])
            .s(", KH, KW, Cin=")
            .u(in.dims[2])
            .s("]");
      }
      const uint64_t span_h = uint64_t{in.dims[0]} + 2u * o.pad_h;
      const uint64_t span_w = uint64_t{in.dims[1]} + 2u * o.pad_w;
      if (span_h < wt.dims[1] || span_w < wt.dims[2] ||
          out.dims[0] != (span_h - wt.dims[1]) / o.stride_h + 1 ||
          out.dims[1] != (span_w - wt.dims[2]) / o.stride_w + 1) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s("output ")
            .u(out.dims[0])
            .s(" x ")
            .u(out.dims[1])
            .s(" does not follow from input ")
            .u(in.dims[0])
            .s(" x ")
            .u(in.dims[1])
            .s(", kernel, stride and padding");
      }
      if (is_float) {
        const uint32_t bdims[1] = {out.dims[2]};
        if (!tensor_is(m, o.tensors[kSlotBias], f32, 1, bdims) || !slots_empty(o, 2)) {
          return op_fail(err, Status::kBadOp, g, oi, o.op).s("needs an f32 bias [Cout]");
        }
        return Status::kOk;
      }
      if (in.dtype != static_cast<uint32_t>(DType::kS8) || out.dtype != in.dtype ||
          !slots_empty(o, kSlotTable)) {
        return op_fail(err, Status::kBadOp, g, oi, o.op).s("is 8x8: s8 input and output");
      }
      return check_weighted<int8_t>(m, g, oi, o, out.dims[2],
                                    uint64_t{wt.dims[1]} * wt.dims[2] * wt.dims[3], false, err);
    }
    case OpType::kRelu:
    case OpType::kTanh:
    case OpType::kSigmoid:
    case OpType::kElu: {
      if (o.input_count != 1 || in.elements != out.elements || in.dtype != out.dtype) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s("takes one input of the output's dtype and size");
      }
      const bool relu = o.op == static_cast<uint32_t>(OpType::kRelu);
      if (is_float || relu) {
        if (!slots_empty(o, 0)) {
          return op_fail(err, Status::kBadOp, g, oi, o.op).s("takes no tensors");
        }
        if (relu && in.zero_point != out.zero_point) {
          return op_fail(err, Status::kBadOp, g, oi, o.op).s("input and output zero points differ");
        }
        return Status::kOk;
      }
      const bool is16 = in.dtype == static_cast<uint32_t>(DType::kS16);
      if (!is16 && in.dtype != static_cast<uint32_t>(DType::kS8)) {
        return op_fail(err, Status::kBadOp, g, oi, o.op).s("is for s8 or s16 values");
      }
      const uint32_t tdims[1] = {is16 ? kTableEntriesS16 : kTableEntriesS8};
      if (!tensor_is(m, o.tensors[kSlotTable], in.dtype, 1, tdims) ||
          o.tensors[kSlotWeights] != kNone || o.tensors[kSlotBias] != kNone ||
          o.tensors[kSlotMultiplier] != kNone || o.tensors[kSlotShift] != kNone ||
          o.tensors[kSlotInputOffset] != kNone) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s("needs a ")
            .s(dtype_name(in.dtype))
            .s(" table of ")
            .u(tdims[0])
            .s(" entries and nothing else");
      }
      return Status::kOk;
    }
    case OpType::kConcat: {
      if (o.input_count < 2) {
        return op_fail(err, Status::kBadOp, g, oi, o.op).s("takes 2 to 4 inputs");
      }
      uint64_t total = 0;
      for (uint32_t i = 0; i < o.input_count; ++i) {
        const ValueView v = model_value(m, o.inputs[i]);
        if (v.dtype != out.dtype || v.zero_point != out.zero_point) {
          return op_fail(err, Status::kBadOp, g, oi, o.op)
              .s("input ")
              .u(i)
              .s(" differs from the output in dtype or zero point");
        }
        total += v.elements;
      }
      // §7 table: the output is 1 x 1 x (sum of the inputs' elements)
      if (total != out.elements || out.dims[0] != 1 || out.dims[1] != 1 || !slots_empty(o, 0)) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s("inputs hold ")
            .u(total)
            .s(" elements, the output is ")
            .u(out.dims[0])
            .s(" x ")
            .u(out.dims[1])
            .s(" x ")
            .u(out.dims[2])
            .s(" (must be 1 x 1 x ")
            .u(total)
            .s(")");
      }
      return Status::kOk;
    }
    case OpType::kRequantize: {
      if (is_float || o.input_count != 1 || !is_int_dtype(in.dtype) ||
          out.dtype == static_cast<uint32_t>(DType::kS32) || in.elements != out.elements) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s("maps one integer value to s8 or s16 of the same size (integer graphs only)");
      }
      const uint32_t n = static_cast<uint32_t>(out.elements);
      const uint32_t dims[1] = {n};
      const uint32_t off = o.tensors[kSlotInputOffset];
      if ((off != kNone && !tensor_is(m, off, static_cast<uint32_t>(DType::kS32), 1, dims)) ||
          o.tensors[kSlotWeights] != kNone || o.tensors[kSlotBias] != kNone ||
          o.tensors[kSlotTable] != kNone) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s("takes multiplier, shift and an optional s32 input offset of ")
            .u(n)
            .s(" elements");
      }
      // |x - offset| < 2^32 < 2^47: no accumulator bound to prove
      return check_requant(m, g, oi, o, n, err);
    }
  }
  return op_fail(err, Status::kBadOp, g, oi, o.op).s("unknown op ").u(o.op);
}

bool in_range(uint32_t index, uint32_t first, uint32_t count) {
  return index >= first && index - first < count;
}

Status check_graph(const Model& m, uint32_t gi, Error* err) {
  const GraphView g = model_graph(m, gi);
  const bool is_float = g.flags & kGraphFlagFloat;
  if (!name_field_ok(m.sections[static_cast<uint32_t>(SectionKind::kGraphs)] +
                         uint64_t{gi} * kGraphRecordBytes,
                     kGraphNameBytes)) {
    return Fail(err, Status::kBadGraph)
        .s("graph ")
        .u(gi)
        .s(": name must be 1..31 printable bytes followed by NUL padding");
  }
  if ((g.flags & ~kGraphFlagFloat) ||
      load_u32(m.sections[static_cast<uint32_t>(SectionKind::kGraphs)] +
               uint64_t{gi} * kGraphRecordBytes + graph_record::kReserved) != 0) {
    return Fail(err, Status::kBadGraph).s("graph '").s(g.name).s("': unknown flags");
  }
  if (g.op_count == 0 || g.op_count > kMaxGraphOps || g.value_count == 0 ||
      g.value_count > kMaxGraphValues || g.first_op > m.op_count ||
      g.op_count > m.op_count - g.first_op || g.first_value > m.value_count ||
      g.value_count > m.value_count - g.first_value) {
    return Fail(err, Status::kBadGraph)
        .s("graph '")
        .s(g.name)
        .s("': ops ")
        .u(g.first_op)
        .s("+")
        .u(g.op_count)
        .s(" or values ")
        .u(g.first_value)
        .s("+")
        .u(g.value_count)
        .s(" are out of range (1..256 each)");
  }
  if (g.input_count == 0 || g.input_count > kMaxIo || g.output_count == 0 ||
      g.output_count > kMaxIo) {
    return Fail(err, Status::kBadGraph)
        .s("graph '")
        .s(g.name)
        .s("': ")
        .u(g.input_count)
        .s(" inputs and ")
        .u(g.output_count)
        .s(" outputs, each must be 1..4");
  }
  for (uint32_t i = 0; i < kMaxIo; ++i) {
    const bool used_in = i < g.input_count, used_out = i < g.output_count;
    if ((used_in && !in_range(g.inputs[i], g.first_value, g.value_count)) ||
        (!used_in && g.inputs[i] != kNone) ||
        (used_out && !in_range(g.outputs[i], g.first_value, g.value_count)) ||
        (!used_out && g.outputs[i] != kNone)) {
      return Fail(err, Status::kBadGraph)
          .s("graph '")
          .s(g.name)
          .s("': an input or output names a value outside the graph");
    }
  }
  // values: owned by this graph, dtype matches the graph's kind
  for (uint32_t v = g.first_value; v < g.first_value + g.value_count; ++v) {
    const ValueView val = model_value(m, v);
    const uint8_t* r =
        m.sections[static_cast<uint32_t>(SectionKind::kValues)] + uint64_t{v} * kValueRecordBytes;
    uint64_t elements = 1;
    bool dims_ok = true;
    for (uint32_t d = 0; d < 3; ++d) {
      dims_ok = dims_ok && val.dims[d] >= 1 && val.dims[d] <= kMaxValueElements;
      if (dims_ok) elements *= val.dims[d];
      dims_ok = dims_ok && elements <= kMaxValueElements;
    }
    const bool dtype_ok =
        is_float ? val.dtype == static_cast<uint32_t>(DType::kF32) : is_int_dtype(val.dtype);
    const bool zp_ok = val.dtype == static_cast<uint32_t>(DType::kS8)
                           ? val.zero_point >= -128 && val.zero_point <= 127
                           : val.zero_point == 0;
    if (val.graph != gi || !dims_ok || !dtype_ok || !zp_ok ||
        load_u32(r + value_record::kReserved) != 0 || (is_float && val.arena_offset != 0)) {
      return Fail(err, Status::kBadValue)
          .s("value ")
          .u(v)
          .s(" of graph '")
          .s(g.name)
          .s("': owner ")
          .u(val.graph)
          .s(", dtype ")
          .s(dtype_name(val.dtype))
          .s(", dims ")
          .u(val.dims[0])
          .s("x")
          .u(val.dims[1])
          .s("x")
          .u(val.dims[2])
          .s(", zero point ")
          .i(val.zero_point)
          .s(" break the value rules");
    }
  }
  // ops: indices in range, each value written once, read only after it is written
  bool written[kMaxGraphValues] = {};
  for (uint32_t i = 0; i < g.input_count; ++i) {
    const uint32_t local = g.inputs[i] - g.first_value;
    if (written[local])
      return Fail(err, Status::kBadGraph).s("graph '").s(g.name).s("': duplicate input");
    written[local] = true;
  }
  for (uint32_t oi = g.first_op; oi < g.first_op + g.op_count; ++oi) {
    const OpView o = model_op(m, oi);
    if (o.op == 0 || o.op >= kOpTypeCount) {
      return op_fail(err, Status::kBadOp, g, oi, o.op).s("unknown op ").u(o.op);
    }
    if (o.input_count == 0 || o.input_count > kMaxIo) {
      return op_fail(err, Status::kBadOp, g, oi, o.op)
          .s("input_count ")
          .u(o.input_count)
          .s(" must be 1..4");
    }
    for (uint32_t i = 0; i < kMaxIo; ++i) {
      if (i >= o.input_count) {
        if (o.inputs[i] != kNone) {
          return op_fail(err, Status::kBadOp, g, oi, o.op).s("unused input slots must be none");
        }
        continue;
      }
      if (!in_range(o.inputs[i], g.first_value, g.value_count) ||
          !written[o.inputs[i] - g.first_value]) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s("input ")
            .u(i)
            .s(" (value ")
            .u(o.inputs[i])
            .s(") is outside the graph or not yet computed");
      }
    }
    if (!in_range(o.output, g.first_value, g.value_count) || written[o.output - g.first_value]) {
      return op_fail(err, Status::kBadOp, g, oi, o.op)
          .s("output value ")
          .u(o.output)
          .s(" is outside the graph, a graph input or written twice");
    }
    for (uint32_t s = 0; s < kOpTensorSlots; ++s) {
      if (o.tensors[s] != kNone && o.tensors[s] >= m.tensor_count) {
        return op_fail(err, Status::kBadOp, g, oi, o.op)
            .s("tensor slot ")
            .u(s)
            .s(" names tensor ")
            .u(o.tensors[s])
            .s(" of ")
            .u(m.tensor_count);
      }
    }
    const Status s = check_op(m, g, oi, o, is_float, err);
    if (s != Status::kOk) return s;
    written[o.output - g.first_value] = true;
  }
  for (uint32_t i = 0; i < g.output_count; ++i) {
    if (!written[g.outputs[i] - g.first_value]) {
      return Fail(err, Status::kBadGraph)
          .s("graph '")
          .s(g.name)
          .s("': output ")
          .u(i)
          .s(" is never computed");
    }
    // §5.5: every graph output is written by an op (an input is written by none), once: it is
    // none of the inputs and none of the outputs listed before it
    for (uint32_t k = 0; k < g.input_count + i; ++k) {
      const bool input = k < g.input_count;
      if (g.outputs[i] != (input ? g.inputs[k] : g.outputs[k - g.input_count])) continue;
      Fail f(err, Status::kBadGraph);
      f.s("graph '").s(g.name).s("': output ").u(i);
      if (input) return f.s(" is a graph input, not computed by an op");
      return f.s(" names the same value as output ")
          .u(k - g.input_count)
          .s(" (an output is listed once)");
    }
  }
  for (uint32_t v = 0; v < g.value_count; ++v) {
    if (!written[v]) {
      return Fail(err, Status::kBadGraph)
          .s("graph '")
          .s(g.name)
          .s("': value ")
          .u(g.first_value + v)
          .s(" is neither an input nor written by an op");
    }
  }
  if (model_find_graph(m, g.name) != gi) {
    return Fail(err, Status::kBadGraph).s("graph name '").s(g.name).s("' is used twice");
  }
  for (uint32_t h = 0; h < gi; ++h) {
    const GraphView other = model_graph(m, h);
    if (g.first_op < other.first_op + other.op_count && other.first_op < g.first_op + g.op_count) {
      return Fail(err, Status::kBadGraph)
          .s("graphs '")
          .s(other.name)
          .s("' and '")
          .s(g.name)
          .s("' share ops");
    }
    if (g.first_value < other.first_value + other.value_count &&
        other.first_value < g.first_value + g.value_count) {
      return Fail(err, Status::kBadGraph)
          .s("graphs '")
          .s(other.name)
          .s("' and '")
          .s(g.name)
          .s("' share values");
    }
  }
  return Status::kOk;
}

// Arena plan (FORMAT.md §6): alignment, bounds, no overlap of values live at the same time.
Status check_arena(const Model& m, uint32_t gi, uint64_t* region_begin, uint64_t* region_end,
                   Error* err) {
  const GraphView g = model_graph(m, gi);
  // live range [first, last] in op positions; inputs from -1, outputs to op_count
  int32_t first[kMaxGraphValues], last[kMaxGraphValues];
  for (uint32_t v = 0; v < g.value_count; ++v) first[v] = last[v] = INT32_MIN;
  for (uint32_t i = 0; i < g.input_count; ++i) first[g.inputs[i] - g.first_value] = -1;
  for (uint32_t k = 0; k < g.op_count; ++k) {
    const OpView o = model_op(m, g.first_op + k);
    first[o.output - g.first_value] = static_cast<int32_t>(k);
    for (uint32_t i = 0; i < o.input_count; ++i)
      last[o.inputs[i] - g.first_value] = static_cast<int32_t>(k);
  }
  for (uint32_t i = 0; i < g.output_count; ++i) {
    last[g.outputs[i] - g.first_value] = static_cast<int32_t>(g.op_count);
  }
  *region_begin = UINT64_MAX;
  *region_end = 0;
  for (uint32_t a = 0; a < g.value_count; ++a) {
    const ValueView va = model_value(m, g.first_value + a);
    if (last[a] < first[a]) last[a] = first[a];  // written but unread: live at its op
    if (va.arena_offset % kDataAlignment != 0 ||
        uint64_t{va.arena_offset} + va.bytes > m.activation_bytes) {
      return Fail(err, Status::kBadArenaPlan)
          .s("graph '")
          .s(g.name)
          .s("' value ")
          .u(g.first_value + a)
          .s(": arena offset ")
          .u(va.arena_offset)
          .s(" + ")
          .u(va.bytes)
          .s(" is misaligned or exceeds arena_bytes ")
          .u(m.activation_bytes);
    }
    if (va.arena_offset < *region_begin) *region_begin = va.arena_offset;
    if (va.arena_offset + va.bytes > *region_end) *region_end = va.arena_offset + va.bytes;
  }
  for (uint32_t a = 0; a < g.value_count; ++a) {
    const ValueView va = model_value(m, g.first_value + a);
    for (uint32_t b = a + 1; b < g.value_count; ++b) {
      const ValueView vb = model_value(m, g.first_value + b);
      const bool live_together = first[a] <= last[b] && first[b] <= last[a];
      const bool overlap = va.arena_offset < uint64_t{vb.arena_offset} + vb.bytes &&
                           vb.arena_offset < uint64_t{va.arena_offset} + va.bytes;
      if (live_together && overlap) {
        return Fail(err, Status::kBadArenaPlan)
            .s("graph '")
            .s(g.name)
            .s("': values ")
            .u(g.first_value + a)
            .s(" and ")
            .u(g.first_value + b)
            .s(" are live at the same time and overlap in the arena");
      }
    }
  }
  return Status::kOk;
}

Status check_selftest(const Model& m, uint32_t si, Error* err) {
  const SelftestView st = model_selftest(m, si);
  const uint8_t* r = m.sections[static_cast<uint32_t>(SectionKind::kSelftest)] +
                     uint64_t{si} * kSelftestRecordBytes;
  if (st.graph >= m.graph_count || (model_graph(m, st.graph).flags & kGraphFlagFloat) ||
      st.vector_count == 0 || st.vector_count > kMaxSelftestVectors ||
      load_u64(r + selftest_record::kReserved) != 0) {
    return Fail(err, Status::kBadSelftest)
        .s("self-test ")
        .u(si)
        .s(": graph ")
        .u(st.graph)
        .s(" must be an integer graph and vector_count ")
        .u(st.vector_count)
        .s(" in [1, 4096]");
  }
  const GraphView g = model_graph(m, st.graph);
  for (uint32_t i = 0; i < kMaxIo; ++i) {
    for (int side = 0; side < 2; ++side) {
      const uint32_t used = side == 0 ? g.input_count : g.output_count;
      const uint32_t t = side == 0 ? st.input_tensors[i] : st.output_tensors[i];
      if (i >= used) {
        if (t != kNone)
          return Fail(err, Status::kBadSelftest).s("self-test ").u(si).s(": extra tensor");
        continue;
      }
      const ValueView v = model_value(m, side == 0 ? g.inputs[i] : g.outputs[i]);
      const uint32_t dims[2] = {st.vector_count, static_cast<uint32_t>(v.elements)};
      if (!tensor_is(m, t, v.dtype, 2, dims)) {
        return Fail(err, Status::kBadSelftest)
            .s("self-test ")
            .u(si)
            .s(" of graph '")
            .s(g.name)
            .s("': ")
            .s(side == 0 ? "input " : "output ")
            .u(i)
            .s(" must be a ")
            .s(dtype_name(v.dtype))
            .s(" tensor [")
            .u(st.vector_count)
            .s(", ")
            .u(v.elements)
            .s("]");
      }
    }
  }
  return Status::kOk;
}

}  // namespace

Status check_graphs(const Model& m, Error* err) {
  const bool has_graphs = m.sections[static_cast<uint32_t>(SectionKind::kGraphs)] != nullptr;
  const bool has_values = m.sections[static_cast<uint32_t>(SectionKind::kValues)] != nullptr;
  const bool has_ops = m.sections[static_cast<uint32_t>(SectionKind::kOps)] != nullptr;
  if (has_graphs && (!has_values || !has_ops)) {
    return Fail(err, Status::kMissingSection).s("a file with graphs needs values and ops sections");
  }
  if (!has_graphs && (m.value_count || m.op_count || m.selftest_count)) {
    return Fail(err, Status::kMissingSection)
        .s("values, ops or self-tests without a graphs section");
  }
  if (m.graph_count > kMaxGraphs) {
    return Fail(err, Status::kBadGraph).s("").u(m.graph_count).s(" graphs; at most 16");
  }
  // every op and value belongs to some graph: the graphs' counts must add up
  uint64_t ops = 0, values = 0;
  for (uint32_t gi = 0; gi < m.graph_count; ++gi) {
    const Status s = check_graph(m, gi, err);
    if (s != Status::kOk) return s;
    const GraphView g = model_graph(m, gi);
    ops += g.op_count;
    values += g.value_count;
  }
  if (ops != m.op_count || values != m.value_count) {
    return Fail(err, Status::kBadGraph)
        .s("")
        .u(m.op_count - ops)
        .s(" ops and ")
        .u(m.value_count - values)
        .s(" values belong to no graph");
  }
  uint64_t begin[kMaxGraphs], end[kMaxGraphs];
  for (uint32_t gi = 0; gi < m.graph_count; ++gi) {
    begin[gi] = end[gi] = 0;
    if (model_graph(m, gi).flags & kGraphFlagFloat) continue;
    const Status s = check_arena(m, gi, &begin[gi], &end[gi], err);
    if (s != Status::kOk) return s;
    for (uint32_t h = 0; h < gi; ++h) {
      if (end[h] > begin[h] && begin[gi] < end[h] && begin[h] < end[gi]) {
        return Fail(err, Status::kBadArenaPlan)
            .s("graphs '")
            .s(model_graph(m, h).name)
            .s("' and '")
            .s(model_graph(m, gi).name)
            .s("' overlap in the arena");
      }
    }
  }
  // §6: the arena is what the plan needs, rounded up to its 64-byte alignment, and no more: a host
  // allocates arena_bytes, so a file must not make it allocate gigabytes for kilobytes of values.
  uint64_t plan_end = 0;
  for (uint32_t gi = 0; gi < m.graph_count; ++gi)
    plan_end = end[gi] > plan_end ? end[gi] : plan_end;
  const uint64_t need = (plan_end + kDataAlignment - 1) / kDataAlignment * kDataAlignment;
  if (m.activation_bytes > need) {
    return Fail(err, Status::kBadArenaPlan)
        .s("arena_bytes ")
        .u(m.activation_bytes)
        .s(" is more than the plan needs (")
        .u(need)
        .s(")");
  }
  for (uint32_t si = 0; si < m.selftest_count; ++si) {
    const Status s = check_selftest(m, si, err);
    if (s != Status::kOk) return s;
  }
  return Status::kOk;
}

}  // namespace dodont
