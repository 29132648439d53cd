// Calibration files in the model container (see calibration.h).
#include "export/calibration.h"

#include <cstring>

#include "dodont/file_io.h"
#include "dodont/model_writer.h"
#include "dodont/runtime.h"

namespace dodont::exporter {

using namespace format;

bool write_calibration(const std::string& path, const CalibrationSet& set, std::string* error) {
  ModelWriter w;
  w.set_string("dodont.kind", "calibration");
  w.set_string("dodont.producer", "dodont-export");
  for (const auto& [graph, rows] : set.graphs) {
    if (rows.empty()) continue;
    for (size_t i = 0; i < rows[0].size(); ++i) {
      const size_t n = rows[0][i].size();
      std::vector<float> data;
      data.reserve(rows.size() * n);
      for (const auto& row : rows) {
        if (row.size() != rows[0].size() || row[i].size() != n) {
          *error = "calibration rows of graph '" + graph + "' differ in shape";
          return false;
        }
        for (double x : row[i]) data.push_back(static_cast<float>(x));
      }
      w.add_tensor("calib/" + graph + "/in" + std::to_string(i), DType::kF32,
                   {static_cast<uint32_t>(rows.size()), static_cast<uint32_t>(n)}, data.data());
    }
    if (const auto it = set.labels.find(graph); it != set.labels.end()) {
      if (it->second.size() != rows.size()) {
        *error = "calibration labels of graph '" + graph + "' do not match its rows";
        return false;
      }
      const std::vector<float> labels(it->second.begin(), it->second.end());
      w.add_tensor("calib/" + graph + "/label", DType::kF32,
                   {static_cast<uint32_t>(rows.size()), 1}, labels.data());
    }
  }
  std::vector<uint8_t> bytes;
  if (!w.finish(&bytes, error)) return false;
  return write_file_atomic(path, bytes, error);
}

bool read_calibration(const std::string& path, CalibrationSet* set, std::string* error) {
  FileStorage storage;
  size_t size = 0;
  if (!read_file_aligned(path, &storage, &size, error)) return false;
  Model m;
  Error err;
  if (model_load(reinterpret_cast<const uint8_t*>(storage.data()), size, &m, &err) != Status::kOk) {
    *error = path + ": " + err.message;
    return false;
  }
  const char* kind = nullptr;
  uint32_t kind_bytes = 0;
  if (!model_meta_string(m, "dodont.kind", &kind, &kind_bytes) ||
      std::string(kind, kind_bytes) != "calibration") {
    *error = path + ": not a calibration file (dodont.kind is not \"calibration\")";
    return false;
  }
  set->graphs.clear();
  set->labels.clear();
  // tensors are sorted by name, so calib/<graph>/in0, in1, ... come in order per graph, and its
  // label after them
  for (uint32_t t = 0; t < m.tensor_count; ++t) {
    const TensorView v = model_tensor(m, t);
    const std::string name = v.name;
    const size_t label_at = name.rfind("/label");
    const bool is_label = label_at != std::string::npos && label_at > 6 &&
                          label_at + 6 == name.size() && name.rfind("calib/", 0) == 0;
    const size_t slash = name.rfind("/in");
    if (!is_label && (name.rfind("calib/", 0) != 0 || slash == std::string::npos || slash <= 6 ||
                      slash + 3 == name.size() || name.size() - slash - 3 > 6 ||
                      name.find_first_not_of("0123456789", slash + 3) != std::string::npos)) {
      *error = path + ": unexpected tensor '" + name +
               "' (want calib/<graph>/in<i> or calib/<graph>/label)";
      return false;
    }
    if (v.dtype != static_cast<uint32_t>(DType::kF32) || v.rank != 2) {
      *error = path + ": tensor '" + name + "' must be f32 [rows, elements]";
      return false;
    }
    if (is_label) {
      const std::string graph = name.substr(6, label_at - 6);
      const auto rows = set->graphs.find(graph);
      if (rows == set->graphs.end() || rows->second.size() != v.dims[0] || v.dims[1] != 1) {
        *error = path + ": tensor '" + name + "' must be [rows, 1] with the rows of graph '" +
                 graph + "'s inputs";
        return false;
      }
      const float* data = static_cast<const float*>(v.data);
      std::vector<double>& labels = set->labels[graph];
      for (uint32_t r = 0; r < v.dims[0]; ++r) {
        if (data[r] != 0.0f && data[r] != 1.0f) {
          *error = path + ": tensor '" + name + "' row " + std::to_string(r) +
                   ": a label is 0 (Don't) or 1 (Do)";
          return false;
        }
        labels.push_back(data[r]);
      }
      continue;
    }
    const std::string graph = name.substr(6, slash - 6);
    const size_t input = std::stoul(name.substr(slash + 3));
    InputRows& rows = set->graphs[graph];
    if (rows.empty()) rows.resize(v.dims[0]);
    if (rows.size() != v.dims[0] || input != rows[0].size()) {
      *error = path + ": tensor '" + name + "' has " + std::to_string(v.dims[0]) +
               " rows or is out of order for graph '" + graph + "'";
      return false;
    }
    const float* data = static_cast<const float*>(v.data);
    for (uint32_t r = 0; r < v.dims[0]; ++r) {
      std::vector<double> x(v.dims[1]);
      for (uint32_t e = 0; e < v.dims[1]; ++e) x[e] = data[uint64_t{r} * v.dims[1] + e];
      rows[r].push_back(std::move(x));
    }
  }
  if (set->graphs.empty()) {
    *error = path + ": the calibration file holds no rows";
    return false;
  }
  return true;
}

}  // namespace dodont::exporter
