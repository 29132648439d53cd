// The pixel instruction network inside `dodont-train skills`: p_hat stored per collected transition
// is the score of that transition re-rendered from the stored states; the checkpoint's recorded
// camera is checked against the view the scorer renders.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "checkpoint/checkpoint_io.h"
#include "dodont/skill_trainer.h"
#include "envs/env.h"
#include "instruction/camera_record.h"
#include "instruction/instruction_net.h"
#include "instruction/pixel_scorer.h"
#include "nn/checkpoint.h"
#include "nn/linear.h"

namespace dodont::instruction {
namespace {

namespace fs = std::filesystem;

render::RenderConfig point_mass_view() {
  render::RenderConfig rc;
  rc.camera = render::default_camera("point_mass");
  return rc;
}

// A small random-init pixel network in deploy form (output p_hat in [0, 1]).
nn::Sequential small_net(uint64_t seed) {
  InstructionConfig c;
  c.channels = {4, 4, 8, 8};
  c.hidden = {16, 16};
  nn::Rng rng(seed);
  return to_deploy_form(make_instruction_net(c, rng));
}

// small_net(seed) with its last layer's logit centred on rendered point-mass states and scaled
// up, so p_hat spreads over transitions (random init alone varies by ~1e-5) and a wrong frame
// shows.
nn::Sequential spread_net(uint64_t seed, const mjModel* m) {
  envs::Env env(envs::load_robot(envs::Robot::kPointMass));
  PixelScorer probe(m, small_net(seed), point_mass_view());
  env.reset(11);
  probe.push(env.mj_data());
  const float push_right[2] = {1.0f, 0.3f};
  for (int t = 0; t < 20; ++t) {
    env.step(push_right);
    probe.push(env.mj_data());
  }
  double mean_logit = 0;
  const std::vector<float> p = probe.score_pushed();
  for (const float v : p) mean_logit += std::log(double(v) / (1.0 - v)) / double(p.size());
  nn::Sequential net = small_net(seed);
  auto& last = static_cast<nn::Linear&>(net.layer(net.size() - 2));
  constexpr float kScale = 3000.0f;
  last.weight *= kScale;
  last.bias.array() = kScale * (last.bias.array() - static_cast<float>(mean_logit));
  return net;
}

void write_checkpoint(const std::string& path, const nn::Sequential& net,
                      const CameraRecord* camera) {
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  std::string error;
  ASSERT_TRUE(add_instruction_graph(w, net, 64, 64, camera, &error)) << error;
  std::vector<uint8_t> bytes;
  ASSERT_TRUE(w.finish(&bytes, &error)) << error;
  ASSERT_TRUE(write_file_atomic(path, bytes, &error)) << error;
}

class PixelSkills : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("dodont_pixel_skills_" +
            std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(PixelSkills, StoredScoreIsTheRenderedTransitionsScore) {
  auto model = envs::load_robot(envs::Robot::kPointMass);
  const CameraRecord camera = camera_record(model->mj(), "point_mass", point_mass_view());
  const std::string ckpt = (dir_ / "pixel.ddnt").string();
  write_checkpoint(ckpt, spread_net(3, model->mj()), &camera);

  dodont::SkillsConfig c;
  c.robot = envs::Robot::kPointMass;
  c.epochs = 1;
  c.seed = 5;
  c.instruction = ckpt;
  c.metra.episodes_per_epoch = 2;
  c.metra.phi_width = c.metra.sac.hidden_width = 32;
  c.metra.batch_size = 16;
  c.metra.min_buffer_size = 1 << 20;  // collection only: no gradient steps
  c.metra.buffer_capacity = 1000;
  c.calibration_rows = 10;
  dodont::RunOptions o;
  o.out_dir = (dir_ / "run").string();
  o.quiet = true;
  o.scorer_factory = make_pixel_transition_scorer;
  dodont::run_skills(c, o);

  checkpoint::LoadedFile replay;
  checkpoint::load_file(o.out_dir + "/replay-1.dodont", &replay);
  const int64_t n = checkpoint::meta_i64(replay.model, "dodont.train.replay.size");
  ASSERT_EQ(n, 2 * envs::robot_spec(envs::Robot::kPointMass).episode_steps);
  const int obs_dim = 4;  // point mass: qpos (2), qvel (2)
  std::vector<float> obs(static_cast<size_t>(n) * obs_dim), next(obs.size()),
      score(static_cast<size_t>(n));
  checkpoint::read_tensor(replay.model, "train/replay/obs", obs.data(), obs.size());
  checkpoint::read_tensor(replay.model, "train/replay/next_obs", next.data(), next.size());
  checkpoint::read_tensor(replay.model, "train/replay/score", score.data(), score.size());

  // Re-render every stored (s, s') from its positions and velocities and score it.
  envs::Env env(model);
  mjData* d = env.mj_data();
  PixelScorer scorer(model->mj(), spread_net(3, model->mj()), point_mass_view());
  auto push = [&](const float* state) {
    for (int i = 0; i < 2; ++i) {
      d->qpos[i] = state[i];
      d->qvel[i] = state[2 + i];
    }
    mj_forward(model->mj(), d);
    scorer.push(d);
  };
  float lo = 1, hi = 0, max_diff = 0;
  for (int64_t t = 0; t < n; ++t) {
    push(&obs[static_cast<size_t>(t * obs_dim)]);
    push(&next[static_cast<size_t>(t * obs_dim)]);
    const float p = scorer.score_pushed().at(0);
    // Stored states are float32 copies of the simulator's doubles: allow a sub-pixel difference.
    EXPECT_NEAR(score[static_cast<size_t>(t)], p, 1e-3) << "transition " << t;
    max_diff = std::max(max_diff, std::abs(score[static_cast<size_t>(t)] - p));
    lo = std::min(lo, score[static_cast<size_t>(t)]);
    hi = std::max(hi, score[static_cast<size_t>(t)]);
  }
  // The scores vary with the transition (not a constant or the no-scorer 1).
  EXPECT_GT(hi - lo, 0.05f) << lo << " .. " << hi;
  EXPECT_LT(hi, 1.0f);
  std::printf("p_hat %.4f .. %.4f over %lld transitions, max |stored - re-rendered| %.2g\n", lo, hi,
              static_cast<long long>(n), max_diff);
}

TEST_F(PixelSkills, CameraMismatchOrNoCameraIsOneClearError) {
  auto model = envs::load_robot(envs::Robot::kPointMass);
  CameraRecord camera = camera_record(model->mj(), "point_mass", point_mass_view());
  const std::string lagless = (dir_ / "lagless.ddnt").string();
  camera.lag = 0;
  write_checkpoint(lagless, small_net(4), &camera);
  const std::string none = (dir_ / "none.ddnt").string();
  write_checkpoint(none, small_net(4), nullptr);
  auto message = [&](const std::string& path) {
    try {
      PixelScorer s(model->mj(), "point_mass", path);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  const std::string m1 = message(lagless);
  EXPECT_NE(m1.find("lag 0 vs 0.25 s"), std::string::npos) << m1;
  EXPECT_NE(m1.find(lagless), std::string::npos) << m1;
  EXPECT_EQ(m1.find('\n'), std::string::npos) << m1;
  const std::string m2 = message(none);
  EXPECT_NE(m2.find("records no camera"), std::string::npos) << m2;
  EXPECT_EQ(camera_mismatch(camera, camera), "");
  // The sidecar JSON round-trips the record.
  EXPECT_EQ(camera_record_from_json(to_json(camera), "x"), camera);
  EXPECT_THROW(camera_record_from_json("{\"env\": 1}", "x"), std::runtime_error);
  // The floor is part of the view: a gradient-floor network does not score plain-floor frames.
  CameraRecord coloured = camera;
  coloured.floor = "gradient";
  EXPECT_EQ(camera_record_from_json(to_json(coloured), "x"), coloured);
  EXPECT_EQ(camera_mismatch(coloured, camera), "floor gradient vs model");
  // Records from before floors could differ have none: the model's own floor.
  EXPECT_EQ(camera_record_from_json(
                "{\"env\":\"point_mass\",\"camera\":\"follow:torso\",\"mode\":\"follow\","
                "\"distance\":2,\"lag\":0.25,\"width\":64,\"height\":64}",
                "x")
                .floor,
            "model");
  EXPECT_THROW(
      camera_record_from_json("{\"env\":\"x\",\"camera\":\"c\",\"mode\":\"m\",\"distance\":0,"
                              "\"lag\":0,\"width\":64,\"height\":64,\"floor\":\"wood\"}",
                              "x"),
      std::runtime_error);
}

TEST_F(PixelSkills, FactoryLeavesStateScorersToTheStateLoader) {
  envs::Env env(envs::load_robot(envs::Robot::kPointMass));
  nn::Sequential mlp;
  mlp.emplace<nn::Linear>(8, 1);
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  std::string error;
  ASSERT_TRUE(nn::write_sequential(w, "safety", mlp, &error)) << error;
  std::vector<uint8_t> bytes;
  ASSERT_TRUE(w.finish(&bytes, &error)) << error;
  const std::string path = (dir_ / "safety.ddnt").string();
  ASSERT_TRUE(write_file_atomic(path, bytes, &error)) << error;
  EXPECT_EQ(make_pixel_transition_scorer(path, env), nullptr);
  EXPECT_EQ(make_pixel_transition_scorer((dir_ / "missing.ddnt").string(), env), nullptr);
}

}  // namespace
}  // namespace dodont::instruction
