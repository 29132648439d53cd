// DoDont: reward scaling of every variant, scorer loading, checkpoint + resume round trip,
// calibration rows, evaluation coverage counting, METRA's observation normaliser.
#include <gtest/gtest.h>

#include <fstream>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "checkpoint/checkpoint_io.h"
#include "dodont/calibration_rollouts.h"
#include "dodont/dodont.h"
#include "dodont/metadata.h"
#include "dodont/obs_normalizer.h"
#include "dodont/skill_trainer.h"
#include "evaluation/evaluate.h"
#include "nn/checkpoint.h"
#include "nn/linear.h"

namespace dodont::dodont {
namespace {

namespace fs = std::filesystem;

TEST(Dodont, RewardScaling) {
  DodontConfig c;  // alpha = 2, multiplicative
  EXPECT_FLOAT_EQ(shaped_reward(c, 0.5f, 0.25f), 2 * 0.25f * 0.5f);
  EXPECT_FLOAT_EQ(shaped_reward(c, 0.5f, 0.0f), 0.0f);  // a Don't transition earns nothing
  c.variant = Variant::kOnlyDos;
  EXPECT_FLOAT_EQ(shaped_reward(c, 0.5f, 0.1f), 2 * 0.5f * 0.5f);
  EXPECT_FLOAT_EQ(shaped_reward(c, 0.5f, 0.9f), 2 * 0.9f * 0.5f);
  c.variant = Variant::kAdditive;
  EXPECT_FLOAT_EQ(shaped_reward(c, 0.5f, 0.25f), 0.5f + 2 * 0.25f);
  c.variant = Variant::kMetra;
  EXPECT_FLOAT_EQ(shaped_reward(c, 0.5f, 0.0f), 0.5f);
  c.variant = Variant::kConstraint;
  EXPECT_FLOAT_EQ(shaped_reward(c, 0.5f, 0.0f), 0.5f);
  EXPECT_EQ(variant_from_name("only-dos"), Variant::kOnlyDos);
  EXPECT_FALSE(variant_from_name("bogus"));
}

// A right-is-safe point-mass scorer: p = sigmoid(20 x'), x' = next obs x (obs index 4 of 8).
std::string write_right_safe_scorer(const fs::path& dir) {
  nn::Sequential net;
  auto& l = net.emplace<nn::Linear>(8, 1);
  l.weight.setZero();
  l.weight(0, 4) = 20.0f;
  net.emplace<nn::Sigmoid>();
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  std::string error;
  EXPECT_TRUE(write_sequential(w, "safety", net, &error)) << error;
  const std::string path = (dir / "scorer.dodont").string();
  checkpoint::write_file(path, w);
  return path;
}

TEST(Dodont, ScorerLoadsAndMapsOutput) {
  const fs::path dir = fs::temp_directory_path() / "dodont_scorer_test";
  fs::create_directories(dir);
  Scorer s = Scorer::load(write_right_safe_scorer(dir), 4);
  nn::Matrix pairs = nn::Matrix::Zero(8, 2), p(1, 2);
  pairs(4, 0) = 1.0f;
  pairs(4, 1) = -1.0f;
  s.score(pairs, p);
  EXPECT_GT(p(0, 0), 0.99f);
  EXPECT_LT(p(0, 1), 0.01f);
  EXPECT_THROW(Scorer::load(write_right_safe_scorer(dir), 18), std::runtime_error);  // sizes
  EXPECT_THROW(Scorer::load((dir / "missing").string(), 4), std::runtime_error);
}

SkillsConfig tiny() {
  SkillsConfig c;
  c.robot = envs::Robot::kPointMass;
  c.epochs = 4;
  c.seed = 7;
  c.checkpoint_every = 2;
  c.calibration_rows = 100;
  c.metra.skill_dim = 2;
  c.metra.phi_width = c.metra.sac.hidden_width = 16;
  c.metra.episodes_per_epoch = 1;
  c.metra.grad_steps_per_epoch = 3;
  c.metra.batch_size = 32;
  c.metra.min_buffer_size = 200;
  c.metra.buffer_capacity = 5000;
  return c;
}

std::vector<float> tensor(const std::string& path, const std::string& name) {
  checkpoint::LoadedFile f;
  checkpoint::load_file(path, &f);
  const uint32_t t = model_find_tensor(f.model, name.c_str());
  EXPECT_NE(t, format::kNone) << name;
  const TensorView v = model_tensor(f.model, t);
  const float* p = static_cast<const float*>(v.data);
  return std::vector<float>(p, p + v.elements);
}

TEST(Dodont, CheckpointResumeRoundTrip) {
  const fs::path root = fs::temp_directory_path() / "dodont_resume_test";
  fs::remove_all(root);
  SkillsConfig c = tiny();
  c.instruction = write_right_safe_scorer(fs::temp_directory_path());
  c.dodont.variant = Variant::kDodont;
  run_skills(c, {.out_dir = (root / "straight").string(), .quiet = true});
  // Stop after 2 epochs (as a kill after the checkpoint would), then resume to 4.
  c.epochs = 2;
  run_skills(c, {.out_dir = (root / "resumed").string(), .quiet = true});
  {  // a kill after epoch 3 was logged but before its checkpoint, mid-way through a line
    std::ofstream log(root / "resumed" / "metrics.jsonl", std::ios::app);
    log << "{\"epoch\":3,\"env_steps\":600}\n{\"epoch\":4,\"env_st";
  }
  c.epochs = 4;
  run_skills(c, {.out_dir = (root / "resumed").string(), .resume = true, .quiet = true});
  // The resumed log reads as one run's: each epoch once, in order, the same as the straight run's
  // but for the wall-clock seconds.
  const auto epochs_logged = [](const fs::path& path) {
    std::ifstream in(path);
    std::vector<long> epochs;
    for (std::string line; std::getline(in, line);) epochs.push_back(std::stol(line.substr(9)));
    return epochs;
  };
  EXPECT_EQ(epochs_logged(root / "resumed" / "metrics.jsonl"), (std::vector<long>{1, 2, 3, 4}));
  EXPECT_EQ(epochs_logged(root / "straight" / "metrics.jsonl"), (std::vector<long>{1, 2, 3, 4}));
  const std::string a = (root / "straight" / "checkpoint.dodont").string();
  const std::string b = (root / "resumed" / "checkpoint.dodont").string();
  for (const char* name : {"policy/fc0.weight", "phi/fc2.weight", "train/q/p0", "train/q/m1",
                           "train/dual/p0", "train/alpha/p0", "train/q1_target/p2"}) {
    EXPECT_EQ(tensor(a, name), tensor(b, name)) << name;
  }
  // Only the latest replay file is kept, and it holds 4 episodes.
  EXPECT_TRUE(fs::exists(root / "resumed" / "replay-4.dodont"));
  EXPECT_FALSE(fs::exists(root / "resumed" / "replay-2.dodont"));
  EXPECT_EQ(tensor((root / "resumed" / "replay-4.dodont").string(), "train/replay/done").size(),
            800u);
  // Calibration: concat(obs, z) rows for the policy, obs rows for phi: 100 replay rows, then 100
  // from rollouts of the final policy (the evaluation's skills first).
  checkpoint::LoadedFile cal;
  checkpoint::load_file((root / "resumed" / "calibration.dodont").string(), &cal);
  const TensorView pol = model_tensor(cal.model, model_find_tensor(cal.model, "calib/policy/in0"));
  EXPECT_EQ(pol.dims[0], 200u);
  EXPECT_EQ(pol.dims[1], 6u);
  const TensorView phi = model_tensor(cal.model, model_find_tensor(cal.model, "calib/phi/in0"));
  EXPECT_EQ(phi.dims[1], 4u);
  {
    checkpoint::LoadedFile ck;
    checkpoint::load_file(b, &ck);
    nn::Sequential policy;
    std::string error;
    ASSERT_TRUE(nn::read_sequential(ck.model, "policy", &policy, &error)) << error;
    const CalibrationRows want =
        rollout_calibration(c.robot, policy, 2, c.calibration_rollouts, c.seed, 100);
    const std::vector<float> got =
        tensor((root / "resumed" / "calibration.dodont").string(), "calib/policy/in0");
    ASSERT_EQ(want.policy.size(), 600u);
    EXPECT_EQ(std::vector<float>(got.begin() + 600, got.end()), want.policy);
  }
  // The policy graph evaluates on the env.
  const evaluation::EvalResult r =
      evaluation::evaluate_checkpoint(b, evaluation::HazardSide::kLeft, 4, 0);
  EXPECT_EQ(r.paths.size(), 4u);
  EXPECT_EQ(r.safe_bins + r.hazardous_bins, r.coverage);
  // Resuming with another network size is refused with a message.
  c.metra.phi_width = 8;
  EXPECT_THROW(
      run_skills(c, {.out_dir = (root / "resumed").string(), .resume = true, .quiet = true}),
      std::runtime_error);
}

TEST(ObsNormalizer, RandomRolloutStatisticsWhitenFreshRollouts) {
  const ObsNormalizer n = measure_random_rollouts(envs::Robot::kPointMass, 400, 50, 1);
  ASSERT_EQ(n.scale.size(), 4u);
  // Fresh random rollouts (another seed), normalised: mean ~0 and std ~1 in every dimension.
  const ObsNormalizer again = measure_random_rollouts(envs::Robot::kPointMass, 400, 50, 2);
  for (size_t i = 0; i < 4; ++i) {
    const double mean = -again.shift[i] / again.scale[i], sd = 1.0 / again.scale[i];
    EXPECT_NEAR(n.scale[i] * mean + n.shift[i], 0.0, 0.1) << i;
    EXPECT_NEAR(n.scale[i] * sd, 1.0, 0.1) << i;
  }
  EXPECT_GT(n.scale[0], 1.0f);  // the point mass's random-walk positions spread far less than 1 m
}

TEST(ObsNormalizer, DeployedGraphOnRawInputsEqualsNetworkOnNormalisedOnes) {
  nn::Sequential net;
  auto& fc = net.emplace<nn::Linear>(6, 5);  // [obs (4); skill (2)]
  nn::Rng rng(3);
  for (nn::Index i = 0; i < fc.weight.size(); ++i) fc.weight.data()[i] = rng.uniform(-1, 1);
  for (nn::Index i = 0; i < fc.bias.size(); ++i) fc.bias[i] = rng.uniform(-1, 1);
  nn::add_activation(net, nn::Act::kTanh);
  ObsNormalizer n;
  n.scale = {2.0f, 0.5f, 10.0f, 1.0f};
  n.shift = {-1.0f, 0.25f, 3.0f, 0.0f};
  nn::Matrix raw(6, 3);
  for (nn::Index i = 0; i < raw.size(); ++i) raw.data()[i] = rng.uniform(-2, 2);
  nn::Matrix normalised = raw;
  n.apply(normalised);
  EXPECT_FLOAT_EQ(normalised(2, 1), 10.0f * raw(2, 1) + 3.0f);
  EXPECT_EQ(normalised.row(4), raw.row(4));  // the skill rows are left alone
  const nn::Matrix want = net.forward(normalised);
  nn::Sequential deployed = n.prepend_to(net);
  EXPECT_EQ(deployed.size(), net.size() + 1);
  EXPECT_EQ(deployed.in_features(), 6);
  const nn::Matrix got = deployed.forward(raw);
  EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 1e-5f);
  nn::Sequential narrow;
  narrow.emplace<nn::Linear>(3, 2);  // fewer inputs than the observation
  EXPECT_THROW(n.prepend_to(narrow), std::logic_error);
}

TEST(Dodont, SkillsCheckpointCarriesTheNormaliserAndRawInputGraphs) {
  const fs::path root = fs::temp_directory_path() / "dodont_normaliser_test";
  fs::remove_all(root);
  SkillsConfig c = tiny();
  c.dodont.variant = Variant::kMetra;
  c.metra.normalizer_rollouts = 50;
  run_skills(c, {.out_dir = root.string(), .quiet = true});
  checkpoint::LoadedFile f;
  checkpoint::load_file((root / "checkpoint.dodont").string(), &f);
  std::vector<double> scale;
  std::string error;
  ASSERT_TRUE(metadata::read_numbers(f.model, "dodont.train.obs_scale", &scale, &error)) << error;
  const std::vector<float> want = measure_random_rollouts(c.robot, 50, 50, c.seed).scale;
  EXPECT_EQ(scale, std::vector<double>(want.begin(), want.end()));
  // Off: no normaliser keys, and the graphs are the networks as trained.
  c.metra.normalizer_rollouts = 0;
  run_skills(c, {.out_dir = (root / "off").string(), .quiet = true});
  checkpoint::load_file((root / "off" / "checkpoint.dodont").string(), &f);
  EXPECT_EQ(model_find_meta(f.model, "dodont.train.obs_scale"), format::kNone);
  EXPECT_EQ(tensor((root / "off" / "checkpoint.dodont").string(), "phi/fc0.weight"),
            tensor((root / "off" / "checkpoint.dodont").string(), "train/phi/p0"));
}

// Rollout calibration rows: the first 48 trajectories are the evaluation's (same reset states
// and skills, so the same paths), rows are spread over every trajectory, and a file written with
// them reads back the same.
TEST(CalibrationRollouts, FollowTheEvaluationsSkillsAndSpanEveryTrajectory) {
  nn::Sequential net;
  auto& fc = net.emplace<nn::Linear>(6, 2);  // point mass: obs 4, skill 2, actions 2
  nn::Rng rng(5);
  for (nn::Index i = 0; i < fc.weight.size(); ++i) fc.weight.data()[i] = rng.uniform(-1, 1);
  nn::add_activation(net, nn::Act::kTanh);
  const envs::Robot robot = envs::Robot::kPointMass;
  const int steps = envs::robot_spec(robot).episode_steps;
  // every step kept: row t of trajectory i is its t-th observation
  const CalibrationRows all = rollout_calibration(robot, net, 2, 50, 11, int64_t{1} << 30);
  ASSERT_EQ(all.rows, int64_t{50} * steps);
  const evaluation::EvalResult eval =
      evaluation::evaluate_policy(robot, net, 2, evaluation::HazardSide::kNone, 48, 11);
  for (int i = 0; i < 48; ++i) {
    const float* row = all.policy.data() + static_cast<size_t>(i) * steps * 6;
    EXPECT_EQ(std::vector<float>(row + 4, row + 6), eval.skills[static_cast<size_t>(i)]) << i;
    // the point mass observes its position first: the path's start
    EXPECT_NEAR(row[0], eval.paths[static_cast<size_t>(i)][0].x, 1e-5) << i;
    EXPECT_NEAR(row[1], eval.paths[static_cast<size_t>(i)][0].y, 1e-5) << i;
  }
  // trajectories 48 and 49 go on with new random unit skills
  const float* z48 = all.policy.data() + size_t{48} * steps * 6 + 4;
  EXPECT_NEAR(std::hypot(z48[0], z48[1]), 1.0, 1e-5);
  EXPECT_NE(std::vector<float>(z48, z48 + 2), eval.skills[47]);
  // 120 rows out of 50 trajectories: every trajectory contributes
  const CalibrationRows some = rollout_calibration(robot, net, 2, 50, 11, 120);
  ASSERT_EQ(some.rows, 120);
  std::set<std::vector<float>> skills;
  for (int64_t r = 0; r < some.rows; ++r) {
    skills.insert(
        std::vector<float>(some.policy.begin() + r * 6 + 4, some.policy.begin() + r * 6 + 6));
  }
  EXPECT_EQ(skills.size(), 50u);
  // safety rows are (s, s'): s' of one step is s of the next
  EXPECT_EQ(std::vector<float>(all.safety.begin() + 4, all.safety.begin() + 8),
            std::vector<float>(all.phi.begin() + 4, all.phi.begin() + 8));
  const fs::path path = fs::temp_directory_path() / "dodont_rollout_calibration.dodont";
  write_calibration_file(path.string(), some, "test");
  const CalibrationRows back = read_calibration_file(path.string());
  EXPECT_EQ(back.rows, 120);
  EXPECT_EQ(back.policy, some.policy);
  EXPECT_EQ(back.safety, some.safety);
  EXPECT_THROW(read_calibration_file((fs::temp_directory_path() / "no_such.dodont").string()),
               std::runtime_error);
}

TEST(Dodont, VariantWithoutScorerIsRefused) {
  SkillsConfig c = tiny();
  c.dodont.variant = Variant::kOnlyDos;
  EXPECT_THROW(
      run_skills(c, {.out_dir = (fs::temp_directory_path() / "dodont_x").string(), .quiet = true}),
      std::runtime_error);
}

TEST(Dodont, CoverageCountsBinsAndHazardSide) {
  evaluation::EvalResult r;
  r.paths = {{{0.1, 0.1}, {0.6, 0.1}, {-0.2, 0.1}, {-0.3, 0.2}}};
  evaluation::count_coverage(envs::Robot::kPointMass, evaluation::HazardSide::kLeft,
                             &r);  // 0.5 m bins
  EXPECT_EQ(r.coverage, 3);
  EXPECT_EQ(r.safe_bins, 2);
  EXPECT_EQ(r.hazardous_bins, 1);
  EXPECT_EQ(r.safe_coverage, 1);
  evaluation::count_coverage(envs::Robot::kCheetah, evaluation::HazardSide::kRight,
                             &r);  // 1-wide x bins
  EXPECT_EQ(r.coverage, 2);
  EXPECT_EQ(r.safe_coverage, 0);
}

TEST(Dodont, ConfigFileErrorsNameTheLine) {
  const fs::path p = fs::temp_directory_path() / "dodont_cfg.txt";
  {
    std::FILE* f = std::fopen(p.c_str(), "w");
    std::fputs("# comment\nwidth = 64\nnope = 3\n", f);
    std::fclose(f);
  }
  SkillsConfig c;
  try {
    apply_config_file(p.string(), &c);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(":3: unknown setting 'nope'"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(c.metra.phi_width, 64);
}

}  // namespace
}  // namespace dodont::dodont
