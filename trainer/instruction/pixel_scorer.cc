// Render-and-score of transitions for DoDont's reward.
#include "instruction/pixel_scorer.h"

#include <stdexcept>

#include "instruction/instruction_net.h"
#include "video/pair_dataset.h"

namespace dodont::instruction {

namespace {

nn::Sequential load_or_throw(const std::string& checkpoint, int* h, int* w,
                             std::optional<CameraRecord>* camera) {
  nn::Sequential net;
  std::string error;
  if (!load_instruction_net(checkpoint, &net, h, w, camera, &error)) {
    throw std::runtime_error(error);
  }
  return net;
}

}  // namespace

PixelScorer::PixelScorer(const mjModel* m, const std::string& robot_name,
                         const std::string& checkpoint) {
  int h = 0, w = 0;
  std::optional<CameraRecord> trained;
  net_ = load_or_throw(checkpoint, &h, &w, &trained);
  render::RenderConfig config;
  config.height = h;
  config.width = w;
  config.camera = render::default_camera(robot_name);
  // The floor is the videos' (a camera choice, not the robot's): render what they showed.
  if (trained) render::floor_from_name(trained->floor, &config.floor);
  const CameraRecord used = camera_record(m, robot_name, config);
  if (!trained) {
    throw std::runtime_error(checkpoint +
                             ": records no camera (its videos had no .camera.json); retrain "
                             "with --env " +
                             robot_name + " if they are dodont-render's " + describe(used));
  }
  const std::string diff = camera_mismatch(*trained, used);
  if (!diff.empty()) {
    throw std::runtime_error(checkpoint + ": trained on videos of " + describe(*trained) +
                             ", but scoring " + robot_name + " renders " + describe(used) + " (" +
                             diff + ")");
  }
  renderer_ = std::make_unique<render::Renderer>(m, config);
}

PixelScorer::PixelScorer(const mjModel* m, nn::Sequential deploy_net,
                         const render::RenderConfig& config)
    : net_(std::move(deploy_net)), renderer_(std::make_unique<render::Renderer>(m, config)) {}

void PixelScorer::reset(const mjData* d) {
  const size_t fb = renderer_->frame_bytes();
  frames_.resize(2 * fb);
  renderer_->render(d, std::span<uint8_t>(frames_.data(), fb));
  have_s_ = true;
}

float PixelScorer::step(const mjData* d) {
  if (!have_s_) throw std::logic_error("PixelScorer::step before reset");
  const size_t fb = renderer_->frame_bytes();
  renderer_->render(d, std::span<uint8_t>(frames_.data() + fb, fb));
  float p = 0;
  score_frames(frames_.data(), 2, &p);
  std::copy(frames_.begin() + static_cast<std::ptrdiff_t>(fb), frames_.end(), frames_.begin());
  return p;
}

void PixelScorer::push(const mjData* d) {
  if (have_s_) {
    frames_.clear();
    have_s_ = false;
  }
  const size_t fb = renderer_->frame_bytes();
  const size_t at = frames_.size();
  frames_.resize(at + fb);
  renderer_->render(d, std::span<uint8_t>(frames_.data() + at, fb));
}

std::vector<float> PixelScorer::score_pushed() {
  const size_t n = frames_.size() / renderer_->frame_bytes();
  std::vector<float> out(n > 0 ? n - 1 : 0);
  if (n >= 2) score_frames(frames_.data(), n, out.data());
  frames_.clear();
  return out;
}

void PixelScorer::score_frames(const uint8_t* frames, size_t n_frames, float* out) {
  const int h = renderer_->height(), w = renderer_->width();
  const size_t fb = renderer_->frame_bytes();
  constexpr nn::Index kChunk = 128;
  x_.resize(static_cast<nn::Index>(h) * w * 6, kChunk);
  for (size_t b0 = 0; b0 + 1 < n_frames; b0 += kChunk) {
    const nn::Index n = static_cast<nn::Index>(std::min<size_t>(n_frames - 1 - b0, kChunk));
    for (nn::Index j = 0; j < n; ++j) {
      const size_t f = b0 + static_cast<size_t>(j);
      video::stack_pair(frames + f * fb, frames + (f + 1) * fb, h, w, 0, 0, x_.col(j).data());
    }
    const nn::ConstView y = net_.forward(x_.leftCols(n));
    for (nn::Index j = 0; j < n; ++j) out[b0 + static_cast<size_t>(j)] = y(0, j);
  }
}

void PixelTransitionScorer::observe(const mjData* d, bool first) {
  if (first) scorer_.clear();  // drops the frames of an episode never scored
  scorer_.push(d);
}

void PixelTransitionScorer::score(const nn::ConstRef& pairs, nn::MutRef out) {
  (void)pairs;
  const std::vector<float> p = scorer_.score_pushed();
  if (static_cast<nn::Index>(p.size()) != out.cols()) {
    throw std::logic_error("PixelTransitionScorer: " + std::to_string(p.size()) +
                           " observed transitions for " + std::to_string(out.cols()) + " scores");
  }
  for (nn::Index t = 0; t < out.cols(); ++t) out(0, t) = p[static_cast<size_t>(t)];
}

std::unique_ptr<dodont::TransitionScorer> make_pixel_transition_scorer(const std::string& path,
                                                                       const envs::Env& env) {
  nn::Sequential net;
  std::string error;
  if (!load_float_graph(path, "instruction", &net, &error)) return nullptr;
  if (net.size() == 0 || std::string(net.layer(0).kind()) != "conv2d") return nullptr;
  return std::make_unique<PixelTransitionScorer>(env.mj_model(), env.spec().name, path);
}

}  // namespace dodont::instruction
