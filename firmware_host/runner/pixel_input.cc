// Pixel input: per-channel byte -> code tables at configure time, lookups at step time.
#include "runner/pixel_input.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "dodont/metadata.h"
#include "runner/graph_io.h"

namespace dodont::runner {

using format::DType;

bool PixelInput::configure(const Model& model, uint32_t graph, std::string* error) {
  error->clear();
  graph_ = graph;
  const GraphView g = model_graph(model, graph);
  int64_t h = 0, w = 0;
  if (!metadata::read_int(model, "instruction.frame_height", &h, error) ||
      !metadata::read_int(model, "instruction.frame_width", &w, error)) {
    if (error->empty()) *error = "the instruction graph needs instruction.frame_height and _width";
    return false;
  }
  if (h < 8 || h > 512 || w < 8 || w > 512) {
    *error = "instruction.frame_height / _width " + std::to_string(h) + " x " + std::to_string(w) +
             " outside 8..512";
    return false;
  }
  height_ = static_cast<int>(h);
  width_ = static_cast<int>(w);
  const uint64_t n = static_cast<uint64_t>(h * w) * 6;
  if (g.input_count != 1 || model_value(model, g.inputs[0]).elements != n) {
    *error = "the instruction graph must take one input of H x W x 6 = " + std::to_string(n) +
             " elements (two " + std::to_string(w) + "x" + std::to_string(h) + " RGB frames)";
    return false;
  }
  const uint32_t dt = model_value(model, g.inputs[0]).dtype;
  if (dt != static_cast<uint32_t>(DType::kS8) && dt != static_cast<uint32_t>(DType::kS16)) {
    *error = "the instruction graph's input is neither s8 nor s16";
    return false;
  }
  s8_ = dt == static_cast<uint32_t>(DType::kS8);
  double byte_scale = 1.0 / 255.0;
  metadata::read_real(model, "instruction.input_scale", &byte_scale, error);
  if (!error->empty()) return false;
  if (!(byte_scale > 0) || !std::isfinite(byte_scale)) {
    *error = "instruction.input_scale must be a positive number";
    return false;
  }
  Quant q;
  if (!get_quant(model, "instruction", "input", 0, n, &q, error)) return false;
  const int64_t lo = s8_ ? INT8_MIN : INT16_MIN, hi = s8_ ? INT8_MAX : INT16_MAX;
  for (int c = 0; c < 6; ++c) {
    for (size_t e = static_cast<size_t>(c); e < static_cast<size_t>(n); e += 6) {
      if (q.scale[e] != q.scale[static_cast<size_t>(c)] ||
          q.zero_point[e] != q.zero_point[static_cast<size_t>(c)]) {
        *error =
            "instruction.input0 is quantised per pixel; the runner takes one scale per channel";
        return false;
      }
    }
    for (int b = 0; b < 256; ++b) {
      const double code = std::round(b * byte_scale / q.scale[static_cast<size_t>(c)]) +
                          q.zero_point[static_cast<size_t>(c)];
      code_[static_cast<size_t>(c)][static_cast<size_t>(b)] = static_cast<int16_t>(
          std::clamp<double>(code, static_cast<double>(lo), static_cast<double>(hi)));
    }
  }
  prev_.assign(frame_bytes(), 0);
  return true;
}

template <typename T>
void PixelInput::write_pair_as(T* in, const uint8_t* rgb) {
  const size_t pixels = static_cast<size_t>(width_) * static_cast<size_t>(height_);
  for (size_t p = 0; p < pixels; ++p) {
    const uint8_t* a = &prev_[3 * p];
    const uint8_t* b = rgb + 3 * p;
    T* o = in + 6 * p;
    o[0] = static_cast<T>(code_[0][a[0]]);
    o[1] = static_cast<T>(code_[1][a[1]]);
    o[2] = static_cast<T>(code_[2][a[2]]);
    o[3] = static_cast<T>(code_[3][b[0]]);
    o[4] = static_cast<T>(code_[4][b[1]]);
    o[5] = static_cast<T>(code_[5][b[2]]);
  }
}

void PixelInput::write_pair(const Model& m, State& s, const uint8_t* rgb) {
  void* in = graph_input(m, s, graph_, 0);
  if (s8_) {
    write_pair_as(static_cast<int8_t*>(in), rgb);
  } else {
    write_pair_as(static_cast<int16_t*>(in), rgb);
  }
  keep(rgb);
}

void PixelInput::keep(const uint8_t* rgb) {
  std::memcpy(prev_.data(), rgb, prev_.size());
}

}  // namespace dodont::runner
