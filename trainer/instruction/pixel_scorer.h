// The skills trainer's per-transition instruction score: render s and s' with MuJoCo at the
// network's camera and resolution, run p̂ψ(s, s') (DoDont's reward multiplier).
//
// Usage during collection (one render per env step; s' is kept as the next s):
//   PixelScorer scorer(env.mj_model(), "cheetah", "instruction.ddnt");
//   env.reset(seed);          scorer.reset(env.mj_data());
//   env.step(a);              float p = scorer.step(env.mj_data());   // p̂ψ(s, s') in [0, 1]
// Batched (about 3-10x faster for the CNN): push() every state of an episode, then
// score_pushed() gives one p̂ per transition.
#pragma once

#include <mujoco/mujoco.h>

#include <string>
#include <vector>

#include "dodont/transition_scorer.h"
#include "instruction/camera_record.h"
#include "nn/sequential.h"
#include "render/renderer.h"

namespace dodont::instruction {

class PixelScorer {
 public:
  // Loads graph `instruction` of the checkpoint and opens a renderer at its input size with the
  // robot's default camera (render::default_camera). Throws std::runtime_error (RenderError or a
  // checkpoint message), also when the checkpoint's recorded camera (camera_record.h) is not that
  // view or it records none.
  PixelScorer(const mjModel* m, const std::string& robot_name, const std::string& checkpoint);
  // A deploy-form network already in memory (output p̂ in [0, 1]).
  PixelScorer(const mjModel* m, nn::Sequential deploy_net, const render::RenderConfig& config);

  // Renders d as the first state s of an episode.
  void reset(const mjData* d);
  // Renders d as s', returns p̂ψ(s, s') and keeps s' as the next s. reset() must come first.
  float step(const mjData* d);

  // Batched use: renders d and appends its frame; score_pushed() returns p̂ for each pair of
  // consecutive pushed frames (n - 1 values) and clears them.
  void push(const mjData* d);
  std::vector<float> score_pushed();
  // Forgets the pushed frames (and the s of step()).
  void clear() {
    frames_.clear();
    have_s_ = false;
  }

  // p̂ of consecutive frames already rendered: n_frames frames (H x W x 3 each, back to back)
  // give n_frames - 1 scores in out.
  void score_frames(const uint8_t* frames, size_t n_frames, float* out);

  render::Renderer& renderer() { return *renderer_; }
  const render::Renderer& renderer() const { return *renderer_; }
  nn::Sequential& network() { return net_; }

 private:
  nn::Sequential net_;
  std::unique_ptr<render::Renderer> renderer_;
  std::vector<uint8_t> frames_;  // pushed frames, or [s, s'] for step()
  bool have_s_ = false;
  nn::Matrix x_;
};

// The skills trainer's pixel scorer (dodont-train skills --instruction CKPT): renders every
// observed state and scores the episode's transitions in one batch; the (s, s') observation pairs
// are unused.
class PixelTransitionScorer final : public dodont::TransitionScorer {
 public:
  PixelTransitionScorer(const mjModel* m, const std::string& robot_name,
                        const std::string& checkpoint)
      : scorer_(m, robot_name, checkpoint) {}
  void observe(const mjData* d, bool first) override;
  // Throws std::logic_error when the observed states do not give out.cols() transitions.
  void score(const nn::ConstRef& pairs, nn::MutRef out) override;
  const std::string& graph() const override { return graph_; }

 private:
  PixelScorer scorer_;
  std::string graph_ = "instruction";
};

// A dodont::ScorerFactory: a PixelTransitionScorer when the checkpoint's graph `instruction` is a
// pixel network (starts with a conv2d), else nullptr (a state scorer, or a file the state-scorer
// loader reports on).
std::unique_ptr<dodont::TransitionScorer> make_pixel_transition_scorer(const std::string& path,
                                                                       const envs::Env& env);

}  // namespace dodont::instruction
