// Pixel input of the safety stage: the instruction network p̂ψ(s, s') on two camera frames, the
// way the trainer fed it (trainer/instruction/instruction_net.h): H x W x 6, the RGB of s then
// the RGB of s' per pixel, rows top first, real value = byte * instruction.input_scale (1/255).
//
// Configure time: the frame size from instruction.frame_height / frame_width, and one 256-entry
// table per channel from the byte to the graph input's code (the exporter quantises the input
// with one scale and zero point per channel at most; a file with more is refused). Step time:
// table lookups into the graph input, integers only, no allocation.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dodont/runtime.h"

namespace dodont::runner {

// What the camera path hands the runner at one step.
struct FrameInput {
  // A frame newer than the last step's, RGB24 at the network's size; null: none arrived since.
  const uint8_t* rgb = nullptr;
  // Age of the newest frame received so far (step time minus its capture stamp); INT64_MAX when
  // none has arrived.
  int64_t age_ns = INT64_MAX;
};

class PixelInput {
 public:
  // graph: the model's 'instruction' graph (an integer graph with one input of H * W * 6
  // elements, s8 or s16). On failure *error is one line naming the key.
  bool configure(const Model& model, uint32_t graph, std::string* error);

  int width() const { return width_; }
  int height() const { return height_; }
  size_t frame_bytes() const { return static_cast<size_t>(width_) * height_ * 3; }

  // Writes the pair (the frame kept by the last keep(), rgb) into the graph's input and keeps rgb
  // as the next pair's first frame. Integers only; allocates nothing.
  void write_pair(const Model& m, State& s, const uint8_t* rgb);
  // Keeps rgb as the next pair's first frame without writing anything.
  void keep(const uint8_t* rgb);

 private:
  template <typename T>
  void write_pair_as(T* in, const uint8_t* rgb);

  uint32_t graph_ = format::kNone;
  int width_ = 0, height_ = 0;
  bool s8_ = true;
  std::array<std::array<int16_t, 256>, 6> code_{};  // code_[channel][byte]
  std::vector<uint8_t> prev_;                       // s: the last kept frame, RGB24
};

}  // namespace dodont::runner
