// Names of the format's enum values, for messages and the inspector.
#include "dodont/model_file.h"

namespace dodont::format {

const char* dtype_name(uint32_t dtype) {
  switch (static_cast<DType>(dtype)) {
    case DType::kF32:
      return "f32";
    case DType::kS8:
      return "s8";
    case DType::kS16:
      return "s16";
    case DType::kS32:
      return "s32";
    case DType::kS64:
      return "s64";
    case DType::kS8Blocked:
      return "s8_blocked";
  }
  return "?";
}

const char* op_name(uint32_t op) {
  switch (static_cast<OpType>(op)) {
    case OpType::kFullyConnected:
      return "fully_connected";
    case OpType::kConv2d:
      return "conv2d";
    case OpType::kRelu:
      return "relu";
    case OpType::kTanh:
      return "tanh";
    case OpType::kSigmoid:
      return "sigmoid";
    case OpType::kElu:
      return "elu";
    case OpType::kConcat:
      return "concat";
    case OpType::kRequantize:
      return "requantize";
  }
  return "?";
}

const char* section_name(uint32_t kind) {
  switch (static_cast<SectionKind>(kind)) {
    case SectionKind::kMetadata:
      return "metadata";
    case SectionKind::kTensors:
      return "tensors";
    case SectionKind::kData:
      return "data";
    case SectionKind::kValues:
      return "values";
    case SectionKind::kOps:
      return "ops";
    case SectionKind::kGraphs:
      return "graphs";
    case SectionKind::kSelftest:
      return "selftest";
  }
  return "?";
}

}  // namespace dodont::format
