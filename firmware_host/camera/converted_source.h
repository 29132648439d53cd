// A camera whose frames are converted to the instruction network's input: any FrameSource (a
// V4L2 camera at 640x480 YUYV, say) followed by a FrameConverter (pixel_convert.h) to W x H RGB24.
// read() converts the newest frame into the adapter's own buffer (integers, no allocation) and
// hands it out with the source's stamp and sequence.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "camera/frame_source.h"
#include "camera/pixel_convert.h"

namespace dodont::camera {

class ConvertedSource final : public FrameSource {
 public:
  ConvertedSource(std::unique_ptr<FrameSource> source, int width, int height)
      : source_(std::move(source)), width_(width), height_(height) {}

  bool configure(std::string* error) override {
    if (!source_->configure(error) ||
        !convert_.configure(source_->format(), width_, height_, error)) {
      return false;
    }
    rgb_.assign(convert_.out_bytes(), 0);
    return true;
  }
  bool activate(std::string* error) override { return source_->activate(error); }
  ReadResult read(Frame* out) override {
    Frame in;
    const ReadResult r = source_->read(&in);
    if (r != ReadResult::kFrame) return r;
    convert_.convert(in, rgb_.data());
    *out = in;
    out->data = rgb_.data();
    out->format = format();
    return ReadResult::kFrame;
  }
  void deactivate() override { source_->deactivate(); }
  FrameFormat format() const override { return {width_, height_, PixelFormat::kRgb24}; }
  const char* name() const override { return source_->name(); }
  const char* last_error() const override { return source_->last_error(); }

  FrameSource& source() { return *source_; }
  const FrameConverter& converter() const { return convert_; }

 private:
  std::unique_ptr<FrameSource> source_;
  int width_, height_;
  FrameConverter convert_;
  std::vector<uint8_t> rgb_;
};

}  // namespace dodont::camera
