// Float evaluation of a checkpoint's float graphs (FORMAT.md §7, float semantics), in double,
// keeping every value: the exporter's calibration pass and its accuracy report run on this.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dodont/runtime.h"

namespace dodont::exporter {

// One float graph of a loaded checkpoint, ready to evaluate many times.
class FloatGraph {
 public:
  // Fails (false, message) when the graph is not a float graph.
  bool init(const Model& m, uint32_t graph, std::string* error);

  // Evaluates the graph; inputs[i] holds the elements of graph input i. Afterwards value(v) holds
  // every value of the graph (graph-local index v).
  void run(const std::vector<std::vector<double>>& inputs);
  const std::vector<double>& value(uint32_t local) const { return values_[local]; }

  const Model& model() const { return *m_; }
  const GraphView& graph() const { return g_; }
  uint32_t graph_index() const { return index_; }
  uint32_t value_count() const { return g_.value_count; }

 private:
  const Model* m_ = nullptr;
  GraphView g_{};
  uint32_t index_ = 0;
  std::vector<std::vector<double>> values_;
};

// Reads a tensor of any dtype as doubles.
std::vector<double> tensor_as_double(const Model& m, uint32_t tensor);

}  // namespace dodont::exporter
