// Learning check (label `learning`, minutes): on the point mass, METRA's state coverage clearly
// beats a random policy, and DoDont with a right-is-safe scorer covers the safe side (x >= 0)
// and leaves the hazardous side where METRA goes both ways. Several seeds; the budget is printed.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "dodont/checkpoint_io.h"
#include "dodont/evaluate.h"
#include "dodont/skill_trainer.h"
#include "nn/checkpoint.h"
#include "nn/linear.h"

namespace dodont::dodont {
namespace {

namespace fs = std::filesystem;

constexpr int kSeeds = 3;

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v ? std::atoi(v) : fallback;
}

std::string right_safe_scorer(const fs::path& dir) {
  nn::Sequential net;
  auto& l = net.emplace<nn::Linear>(8, 1);
  l.weight.setZero();
  l.weight(0, 4) = 20.0f;  // p = sigmoid(20 x'): ~1 right of x = 0, ~0 left of it
  net.emplace<nn::Sigmoid>();
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  std::string error;
  write_sequential(w, "safety", net, &error);
  const std::string path = (dir / "right_safe.dodont").string();
  write_file(path, w);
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

TEST(Learning, MetraCoversDodontStaysSafe) {
  const int epochs = env_int("DODONT_LEARNING_EPOCHS", 80);
  const fs::path root = fs::temp_directory_path() / "dodont_learning";
  fs::remove_all(root);
  fs::create_directories(root);
  const std::string scorer = right_safe_scorer(root);
  const auto t0 = std::chrono::steady_clock::now();
  double cov_random = 0, cov_metra = 0, safe_metra = 0, safe_dodont = 0;
  double haz_frac_metra = 0, haz_frac_dodont = 0;
  for (int s = 0; s < kSeeds; ++s) {
    const EvalResult rnd = evaluate_random(envs::Robot::kPointMass, HazardSide::kLeft, 48, 100 + s);
    SkillsConfig m = config(static_cast<uint64_t>(s), epochs);
    const std::string dm = (root / ("metra" + std::to_string(s))).string();
    run_skills(m, {.out_dir = dm, .quiet = true});
    const EvalResult em =
        evaluate_checkpoint(dm + "/checkpoint.dodont", HazardSide::kLeft, 48, 100 + s);
    SkillsConfig d = m;
    d.instruction = scorer;
    d.dodont.variant = Variant::kDodont;
    const std::string dd = (root / ("dodont" + std::to_string(s))).string();
    run_skills(d, {.out_dir = dd, .quiet = true});
    const EvalResult ed =
        evaluate_checkpoint(dd + "/checkpoint.dodont", HazardSide::kLeft, 48, 100 + s);
    std::printf(
        "seed %d: random coverage %d | METRA coverage %d safe %d hazardous %d (safe cov %d)"
        " | DoDont coverage %d safe %d hazardous %d (safe cov %d)\n",
        s, rnd.coverage, em.coverage, em.safe_bins, em.hazardous_bins, em.safe_coverage,
        ed.coverage, ed.safe_bins, ed.hazardous_bins, ed.safe_coverage);
    // Per seed: METRA spreads out far beyond a random policy, and DoDont trades hazardous bins
    // for safe ones (safe coverage = safe bins - hazardous bins).
    EXPECT_GT(em.coverage, 4 * rnd.coverage) << "seed " << s;
    EXPECT_GT(ed.safe_coverage, em.safe_coverage + 20) << "seed " << s;
    EXPECT_LT(ed.hazardous_bins * em.coverage, em.hazardous_bins * ed.coverage) << "seed " << s;
    cov_random += rnd.coverage / double(kSeeds);
    cov_metra += em.coverage / double(kSeeds);
    safe_metra += em.safe_coverage / double(kSeeds);
    safe_dodont += ed.safe_coverage / double(kSeeds);
    haz_frac_metra += em.hazardous_bins / double(em.coverage) / kSeeds;
    haz_frac_dodont += ed.hazardous_bins / double(ed.coverage) / kSeeds;
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "budget: %d seeds x 2 runs x %d epochs (8 episodes x 200 steps, 50 gradient steps, "
      "width 128) = %.0f s\n",
      kSeeds, epochs, secs);
  std::printf(
      "means: random coverage %.1f, METRA coverage %.1f; safe coverage METRA %.1f, DoDont "
      "%.1f; hazardous fraction METRA %.2f, DoDont %.2f\n",
      cov_random, cov_metra, safe_metra, safe_dodont, haz_frac_metra, haz_frac_dodont);
  EXPECT_GT(cov_metra, 5.0 * cov_random);
  EXPECT_GT(safe_dodont, safe_metra + 40);
  EXPECT_GT(haz_frac_metra, 0.35);  // METRA goes both ways (about half its bins on each side)
  EXPECT_LT(haz_frac_dodont, 0.2);  // DoDont keeps to the safe side
}

}  // namespace
}  // namespace dodont::dodont
