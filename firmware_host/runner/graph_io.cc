// Quantisation records of the runner's graphs and their integer output reads.
#include "runner/graph_io.h"

#include "dodont/metadata.h"

namespace dodont::runner {

bool get_quant(const Model& m, const char* graph, const char* io, uint32_t i, uint64_t elements,
               Quant* q, std::string* error) {
  const std::string key = std::string(graph) + "." + io + std::to_string(i);
  if (!metadata::read_numbers(m, key + ".scale", &q->scale, error) ||
      !metadata::read_numbers(m, key + ".zero_point", &q->zero_point, error)) {
    if (error->empty()) {
      *error = "model has no " + key +
               ".scale / .zero_point (a deployable from dodont-export "
               "publishes both)";
    }
    return false;
  }
  if (q->scale.size() != elements || q->zero_point.size() != elements) {
    *error = key + ".scale/.zero_point have " + std::to_string(q->scale.size()) + "/" +
             std::to_string(q->zero_point.size()) + " entries, the value has " +
             std::to_string(elements) + " elements";
    return false;
  }
  for (double s : q->scale) {
    if (!(s > 0) || !std::isfinite(s)) {
      *error = key + ".scale has a non-positive or non-finite entry";
      return false;
    }
  }
  // Zero points are codes of an int8/int16 value: anything else (NaN, -2^31) would turn the
  // integer maps into undefined casts or a monitor that never trips.
  for (double zp : q->zero_point) {
    if (!(std::fabs(zp) <= 65536)) {
      *error = key + ".zero_point has an entry that is not finite or outside +-65536";
      return false;
    }
  }
  return true;
}

int32_t read_output(const Model& m, const State& s, uint32_t graph, uint32_t e) {
  const ValueView v = model_value(m, model_graph(m, graph).outputs[0]);
  const void* p = graph_output(m, s, graph, 0);
  if (v.dtype == static_cast<uint32_t>(format::DType::kS8)) return static_cast<const int8_t*>(p)[e];
  return static_cast<const int16_t*>(p)[e];
}

}  // namespace dodont::runner
