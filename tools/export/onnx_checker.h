// onnx::checker on a model, its complaint as one line (shared by onnx_import.cc and
// onnx_export.cc; needs the ONNX headers, so it stays out of their public headers).
#pragma once

#include <onnx/checker.h>
#include <onnx/onnx_pb.h>

#include <algorithm>
#include <string>

namespace dodont::exporter {

// Empty when the checker accepts the model, else what it says, on one line.
inline std::string onnx_checker_complaint(const onnx::ModelProto& model) {
  try {
    onnx::checker::check_model(model);
  } catch (const std::exception& e) {
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    return what.empty() ? "refused" : what;
  }
  return "";
}

}  // namespace dodont::exporter
