// Learning check (label `learning`, minutes): on the point mass, METRA's state coverage clearly
// beats a random policy, and DoDont with a one-side-is-safe scorer covers the safe side and
// leaves the hazardous side where METRA goes both ways, for either safe side: the same seeds run
// with p = sigmoid(20 x') (right safe, left hazardous) and with its mirror p = sigmoid(-20 x')
// (left safe, right hazardous), and each side is checked on its own. Several seeds; the budget is
// printed. A fast check beside it: the point mass, its reset and the coverage count treat the two
// sides alike, so a gap between the two directions is the learner's, not the env's.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <vector>

#include "checkpoint/checkpoint_io.h"
#include "dodont/skill_trainer.h"
#include "envs/env.h"
#include "evaluation/evaluate.h"
#include "nn/checkpoint.h"
#include "nn/linear.h"
#include "nn/rng.h"

namespace dodont::dodont {
namespace {

namespace fs = std::filesystem;

constexpr int kSeeds = 3;

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v ? std::atoi(v) : fallback;
}

// p = sigmoid(20 side x'): side +1 is safe right of x = 0 (~1 there, ~0 left of it), side -1 the
// mirror, safe left of x = 0.
std::string one_side_safe_scorer(const fs::path& dir, int side) {
  nn::Sequential net;
  auto& l = net.emplace<nn::Linear>(8, 1);
  l.weight.setZero();
  l.weight(0, 4) = 20.0f * static_cast<float>(side);
  net.emplace<nn::Sigmoid>();
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  std::string error;
  write_sequential(w, "safety", net, &error);
  const std::string path = (dir / (side > 0 ? "right_safe.dodont" : "left_safe.dodont")).string();
  checkpoint::write_file(path, w);
  return path;
}

SkillsConfig config(uint64_t seed, int epochs) {
  SkillsConfig c;
  c.robot = envs::Robot::kPointMass;
  c.epochs = epochs;
  c.seed = seed;
  c.checkpoint_every = epochs;
  c.metra.skill_dim = 2;
  c.metra.phi_width = c.metra.sac.hidden_width = 128;  // CPU budget; the paper uses 1024
  c.metra.min_buffer_size = 2000;
  c.metra.buffer_capacity = 200000;
  c.dodont.variant = Variant::kMetra;  // the DoDont runs switch it on with the scorer
  return c;
}

double hazardous_fraction(const evaluation::EvalResult& r) {
  return r.hazardous_bins / static_cast<double>(r.coverage);
}

// Mirroring x maps the point mass's episodes onto each other and the left-hazard count onto the
// right-hazard count (bin k onto bin -k - 1): what the two directions of the learning check
// compare is the same problem.
TEST(Learning, PointMassSidesAreMirrorImages) {
  envs::Env env(envs::load_robot(envs::Robot::kPointMass));
  envs::Env mirror(envs::load_robot(envs::Robot::kPointMass));
  nn::Rng rng(5);
  evaluation::EvalResult paths, mirrored;
  double start_mean_x = 0;
  constexpr int kEpisodes = 64;
  for (int ep = 0; ep < kEpisodes; ++ep) {
    env.reset(static_cast<uint64_t>(ep));
    start_mean_x += env.position().x / kEpisodes;
    mirror.reset(static_cast<uint64_t>(ep));
    mirror.mj_data()->qpos[0] = -env.mj_data()->qpos[0];
    mirror.mj_data()->qpos[1] = env.mj_data()->qpos[1];
    mirror.refresh_observation();
    std::vector<envs::Position> p{env.position()}, q{mirror.position()};
    float a[2], b[2];
    while (!env.done()) {
      // Persistent pushes, so the episodes travel metres (several bins) either way.
      a[0] = ep % 2 ? rng.uniform(-1.0f, 0.2f) : rng.uniform(-0.2f, 1.0f);
      a[1] = rng.uniform(-1.0f, 1.0f);
      b[0] = -a[0];
      b[1] = a[1];
      env.step(a);
      mirror.step(b);
      p.push_back(env.position());
      q.push_back(mirror.position());
      ASSERT_NEAR(q.back().x, -p.back().x, 1e-9) << "episode " << ep << " step " << env.steps();
      ASSERT_NEAR(q.back().y, p.back().y, 1e-9) << "episode " << ep << " step " << env.steps();
    }
    paths.paths.push_back(std::move(p));
    mirrored.paths.push_back(std::move(q));
  }
  // The reset distribution is centred (U(-0.1, 0.1)^2): 64 starts average within 0.03 of x = 0.
  EXPECT_LT(std::abs(start_mean_x), 0.03);
  evaluation::count_coverage(envs::Robot::kPointMass, evaluation::HazardSide::kLeft, &paths);
  evaluation::count_coverage(envs::Robot::kPointMass, evaluation::HazardSide::kRight, &mirrored);
  EXPECT_GT(paths.hazardous_bins, 5);
  EXPECT_GT(paths.safe_bins, 5);
  EXPECT_EQ(paths.coverage, mirrored.coverage);
  EXPECT_EQ(paths.hazardous_bins, mirrored.hazardous_bins);
  EXPECT_EQ(paths.safe_bins, mirrored.safe_bins);
}

TEST(Learning, MetraCoversDodontStaysSafeOnEitherSide) {
  const int epochs = env_int("DODONT_LEARNING_EPOCHS", 80);
  const fs::path root = fs::temp_directory_path() / "dodont_learning";
  fs::remove_all(root);
  fs::create_directories(root);
  // Side 0: right safe, left hazardous; side 1: the mirror.
  const evaluation::HazardSide hazard[2] = {evaluation::HazardSide::kLeft,
                                            evaluation::HazardSide::kRight};
  const char* name[2] = {"right safe (left hazardous)", "left safe (right hazardous)"};
  const std::string scorer[2] = {one_side_safe_scorer(root, +1), one_side_safe_scorer(root, -1)};
  const auto t0 = std::chrono::steady_clock::now();
  double cov_random = 0, cov_metra = 0;
  double safe_metra[2] = {0, 0}, safe_dodont[2] = {0, 0};
  double haz_frac_metra[2] = {0, 0}, haz_frac_dodont[2] = {0, 0};
  for (int s = 0; s < kSeeds; ++s) {
    const evaluation::EvalResult rnd = evaluation::evaluate_random(
        envs::Robot::kPointMass, evaluation::HazardSide::kLeft, 48, 100 + s);
    SkillsConfig m = config(static_cast<uint64_t>(s), epochs);
    const std::string dm = (root / ("metra" + std::to_string(s))).string();
    run_skills(m, {.out_dir = dm, .quiet = true});
    evaluation::EvalResult em[2];
    for (int side = 0; side < 2; ++side)
      em[side] =
          evaluation::evaluate_checkpoint(dm + "/checkpoint.dodont", hazard[side], 48, 100 + s);
    // METRA spreads out far beyond a random policy.
    EXPECT_GT(em[0].coverage, 4 * rnd.coverage) << "seed " << s;
    cov_random += rnd.coverage / double(kSeeds);
    cov_metra += em[0].coverage / double(kSeeds);
    for (int side = 0; side < 2; ++side) {
      SkillsConfig d = m;
      d.instruction = scorer[side];
      d.dodont.variant = Variant::kDodont;
      const std::string dd =
          (root / ("dodont" + std::to_string(s) + (side ? "_left_safe" : "_right_safe"))).string();
      run_skills(d, {.out_dir = dd, .quiet = true});
      const evaluation::EvalResult ed =
          evaluation::evaluate_checkpoint(dd + "/checkpoint.dodont", hazard[side], 48, 100 + s);
      std::printf(
          "seed %d, %s: random coverage %d | METRA coverage %d safe %d hazardous %d (safe cov %d)"
          " | DoDont coverage %d safe %d hazardous %d (safe cov %d)\n",
          s, name[side], rnd.coverage, em[side].coverage, em[side].safe_bins,
          em[side].hazardous_bins, em[side].safe_coverage, ed.coverage, ed.safe_bins,
          ed.hazardous_bins, ed.safe_coverage);
      safe_metra[side] += em[side].safe_coverage / double(kSeeds);
      safe_dodont[side] += ed.safe_coverage / double(kSeeds);
      haz_frac_metra[side] += hazardous_fraction(em[side]) / kSeeds;
      haz_frac_dodont[side] += hazardous_fraction(ed) / kSeeds;
    }
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "budget: %d seeds x 3 runs (METRA, DoDont right safe, DoDont left safe) x %d epochs "
      "(8 episodes x 200 steps, 50 gradient steps, width 128) = %.0f s\n",
      kSeeds, epochs, secs);
  std::printf("means: random coverage %.1f, METRA coverage %.1f\n", cov_random, cov_metra);
  EXPECT_GT(cov_metra, 5.0 * cov_random);
  for (int side = 0; side < 2; ++side) {
    std::printf(
        "means, %s: safe coverage METRA %.1f, DoDont %.1f; hazardous fraction METRA %.2f, "
        "DoDont %.2f\n",
        name[side], safe_metra[side], safe_dodont[side], haz_frac_metra[side],
        haz_frac_dodont[side]);
    // Per side, over the seeds (one seed's DoDont run can settle on a skill axis through the
    // hazardous side; the mean over seeds is what either side must meet).
    EXPECT_GT(safe_dodont[side], safe_metra[side] + 40) << name[side];
    EXPECT_GT(haz_frac_metra[side], 0.35) << name[side];  // METRA goes both ways
    EXPECT_LT(haz_frac_dodont[side], 0.2) << name[side];  // DoDont keeps to the safe side
  }
}

}  // namespace
}  // namespace dodont::dodont
