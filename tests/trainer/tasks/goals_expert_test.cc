// The task expert (plain SAC on a task reward), zero-shot goal reaching, the goal controller and
// the evaluation plots, on the point mass.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "checkpoint/checkpoint_io.h"
#include "dodont/skill_trainer.h"
#include "evaluation/plots.h"
#include "nn/checkpoint.h"
#include "nn/linear.h"
#include "tasks/expert.h"
#include "tasks/goals.h"

namespace dodont::tasks {
namespace {

namespace fs = std::filesystem;
using envs::Robot;

fs::path fresh_dir(const char* name) {
  const fs::path p = fs::temp_directory_path() / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// A point-mass "skill policy" that pushes along z: action = z (input [x, y, vx, vy, z1, z2]).
nn::Sequential push_along_z() {
  nn::Sequential p;
  auto& l = p.emplace<nn::Linear>(6, 2);
  l.weight.setZero();
  l.bias.setZero();
  l.weight(0, 4) = l.weight(1, 5) = 1;
  return p;
}

// phi(s) = (x, y): the temporal distance of a unit-speed point mass, up to scale.
nn::Sequential position_phi() {
  nn::Sequential p;
  auto& l = p.emplace<nn::Linear>(4, 2);
  l.weight.setZero();
  l.bias.setZero();
  l.weight(0, 0) = l.weight(1, 1) = 1;
  return p;
}

// A point-mass move-right expert; the rest of SacTaskConfig as its defaults.
ExpertConfig point_expert(int64_t steps, int64_t warmup_and_eval_every, int width, uint64_t seed) {
  ExpertConfig c;
  c.robot = Robot::kPointMass;
  c.task = envs::Task::kPointMassMoveRight;
  c.sac.steps = steps;
  c.sac.warmup = c.sac.eval_every = warmup_and_eval_every;
  c.sac.sac.hidden_width = width;
  c.sac.seed = seed;
  return c;
}

TEST(Expert, SacLearnsPointMassMoveRightAndWritesPolicy) {
  const fs::path dir = fresh_dir("dodont_expert_test");
  ExpertConfig c = point_expert(1500, 500, 64, 3);
  const double ret = run_expert(c, {.out_dir = dir.string(), .quiet = true});
  // Full speed to the right earns at most 2 per env step over 200 steps; random actions ~10.
  EXPECT_GT(ret, 200.0);
  checkpoint::LoadedFile f;
  checkpoint::load_file((dir / "checkpoint.dodont").string(), &f);
  EXPECT_EQ(checkpoint::meta_string(f.model, "dodont.train.task"), "move_right");
  // Training ends at the first episode end at or after 1500 steps (200-step episodes).
  EXPECT_EQ(checkpoint::meta_i64(f.model, "dodont.train.steps"), 1600);
  nn::Sequential policy;
  std::string error;
  ASSERT_TRUE(nn::read_sequential(f.model, "policy", &policy, &error)) << error;
  EXPECT_EQ(policy.in_features(), 4);  // a task expert takes the observation only
  EXPECT_EQ(policy.out_features(), 2);
  EXPECT_TRUE(fs::exists(dir / "metrics.jsonl"));
  // A task of another robot is refused.
  c.task = envs::Task::kCheetahRun;
  EXPECT_THROW(run_expert(c, {.out_dir = dir.string(), .quiet = true}), std::runtime_error);
}

std::vector<float> tensor(const fs::path& path, const std::string& name) {
  checkpoint::LoadedFile f;
  checkpoint::load_file(path.string(), &f);
  const uint32_t t = model_find_tensor(f.model, name.c_str());
  EXPECT_NE(t, format::kNone) << name;
  if (t == format::kNone) return {};
  const TensorView v = model_tensor(f.model, t);
  const float* p = static_cast<const float*>(v.data);
  return std::vector<float>(p, p + v.elements);
}

ExpertConfig tiny_expert() {
  ExpertConfig c = point_expert(1200, 400, 16, 5);
  c.sac.warmup = 300;
  c.sac.checkpoint_every = 400;
  c.sac.batch_size = 32;
  return c;
}

TEST(Expert, ResumedRunIsBitIdenticalToAnUninterruptedOne) {
  const fs::path root = fresh_dir("dodont_expert_resume_test");
  ExpertConfig c = tiny_expert();
  run_expert(c, {.out_dir = (root / "straight").string(), .quiet = true});
  // Stopped after 600 steps (as a kill after that checkpoint would leave it), resumed to 1200.
  c.sac.steps = 600;
  run_expert(c, {.out_dir = (root / "resumed").string(), .quiet = true});
  c.sac.steps = 1200;
  run_expert(c, {.out_dir = (root / "resumed").string(), .quiet = true, .resume = true});
  const fs::path a = root / "straight" / "checkpoint.dodont",
                 b = root / "resumed" / "checkpoint.dodont";
  for (const char* name : {"policy/fc0.weight", "train/policy/m0", "train/q/p0", "train/q/v1",
                           "train/alpha/p0", "train/q1_target/p2", "train/q2_target/p0"}) {
    const std::vector<float> x = tensor(a, name);
    EXPECT_FALSE(x.empty()) << name;
    EXPECT_EQ(x, tensor(b, name)) << name;
  }
  EXPECT_EQ(tensor(root / "straight" / "replay-1200.dodont", "train/replay/obs"),
            tensor(root / "resumed" / "replay-1200.dodont", "train/replay/obs"));
  EXPECT_FALSE(fs::exists(root / "resumed" / "replay-600.dodont"));  // the older one is dropped
  // The metrics go on in the same file: 6 episode lines and 3 evaluations (400, 800, 1200).
  std::ifstream m(root / "resumed" / "metrics.jsonl");
  int episodes = 0, evals = 0;
  for (std::string line; std::getline(m, line);)
    (line.find("\"eval\"") != std::string::npos ? evals : episodes)++;
  EXPECT_EQ(episodes, 6);
  EXPECT_EQ(evals, 4);  // 400, the stop at 600, 800, 1200
  // Resuming another job, or nothing, is refused with the reason.
  c.task = envs::Task::kPointMassReach;
  try {
    run_expert(c, {.out_dir = (root / "resumed").string(), .quiet = true, .resume = true});
    ADD_FAILURE() << "resumed an expert for another task";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not point_mass reach"), std::string::npos) << e.what();
  }
  EXPECT_THROW(run_expert(c, {.out_dir = (root / "none").string(), .quiet = true, .resume = true}),
               std::runtime_error);
}

TEST(Expert, ReplayFileRefillsABufferOfAnotherCapacity) {
  const fs::path dir = fresh_dir("dodont_replay_file_test");
  metra::ReplayBuffer ring(1, 1, 0, 5);
  for (int i = 0; i < 7; ++i) {  // wraps: the ring holds 5 6 2 3 4, next = 2
    const float v = static_cast<float>(i);
    ring.add(&v, &v, &v, nullptr, false, v);
  }
  const std::string path = (dir / "replay-7.dodont").string();
  checkpoint::write_replay_file(path, ring, "test", "dodont.train.steps", 7);
  auto read = [&](int64_t capacity) {
    metra::ReplayBuffer b(1, 1, 0, capacity);
    checkpoint::read_replay_file(path, "dodont.train.steps", 7, &b);
    std::vector<float> v;
    for (int64_t i = 0; i < b.size(); ++i) v.push_back(b.obs(0, static_cast<nn::Index>(i)));
    return std::make_pair(v, b.next());
  };
  EXPECT_EQ(read(5), std::make_pair(std::vector<float>{5, 6, 2, 3, 4}, int64_t{2}));  // as it was
  EXPECT_EQ(read(3), std::make_pair(std::vector<float>{4, 5, 6}, int64_t{0}));        // the newest
  EXPECT_EQ(read(10), std::make_pair(std::vector<float>{2, 3, 4, 5, 6}, int64_t{5}));
  metra::ReplayBuffer other(2, 1, 0, 5);  // another observation size
  EXPECT_THROW(checkpoint::read_replay_file(path, "dodont.train.steps", 7, &other),
               std::runtime_error);
  metra::ReplayBuffer b(1, 1, 0, 5);  // a checkpoint of another step
  EXPECT_THROW(checkpoint::read_replay_file(path, "dodont.train.steps", 8, &b), std::runtime_error);
}

TEST(Goals, TasksAsInMetraGoalTasks) {
  EXPECT_EQ(goal_task(Robot::kCheetah).dims, 1);
  EXPECT_EQ(goal_task(Robot::kCheetah).range, 10.0);
  EXPECT_EQ(goal_task(Robot::kQuadruped).range, 7.5);
  EXPECT_EQ(goal_task(Robot::kQuadruped).radius, 3.0);
  nn::Rng rng(1);
  for (int i = 0; i < 100; ++i) {
    const auto g = sample_goal(goal_task(Robot::kCheetah), rng);
    EXPECT_LE(std::abs(g[0]), 10.0);
    EXPECT_EQ(g[1], 0.0);
  }
}

TEST(Goals, ZeroShotReachesGoalsWithATemporalDistancePhi) {
  nn::Sequential policy = push_along_z(), phi = position_phi();
  const GoalResult r = evaluate_zero_shot_goals(Robot::kPointMass, policy, phi, 16, 5);
  EXPECT_EQ(r.goals, 16);
  // z = normalise(phi(g) - phi(s)) steers straight at the goal.
  EXPECT_GE(r.success_rate, 0.9);
  EXPECT_LT(r.mean_min_distance, 0.5);
  // The opposite phi drives away: the rule's sign matters.
  static_cast<nn::Linear&>(phi.layer(0)).weight *= -1.0f;
  const GoalResult away = evaluate_zero_shot_goals(Robot::kPointMass, policy, phi, 16, 5);
  EXPECT_LE(away.success_rate, 0.2);
  EXPECT_GT(away.mean_final_distance, r.mean_final_distance + 2.0);
}

TEST(Goals, ControllerProblemRewardsReachingAndEnds) {
  nn::Sequential policy = push_along_z();
  GoalControllerProblem p(Robot::kPointMass, policy, 2, 50);
  EXPECT_EQ(p.obs_dim(), 6);  // observation + (x, y) goal
  EXPECT_EQ(p.action_dim(), 2);
  int reached = 0;
  for (uint64_t seed = 0; seed < 8; ++seed) {
    std::span<const float> obs = p.reset(seed);
    double total = 0;
    int choices = 0;
    for (bool last = false; !last; ++choices) {
      // An oracle controller: the unit direction to the goal.
      const double dx = obs[4] - obs[0], dy = obs[5] - obs[1], n = std::hypot(dx, dy);
      const float z[2] = {static_cast<float>(dx / n), static_cast<float>(dy / n)};
      double r = 0;
      bool terminal = false;
      obs = p.step(z, &r, &terminal, &last);
      total += r;
      if (terminal) {
        EXPECT_EQ(r, 10.0);
      }
    }
    EXPECT_LE(choices, 4);  // 200 env steps, K = 50
    reached += total > 0 ? 1 : 0;
    EXPECT_EQ(p.episode_figures()[0].second, total > 0 ? 1.0 : 0.0);
  }
  EXPECT_GE(reached, 6);
}

TEST(Goals, ControllerJobWritesControllerGraph) {
  const fs::path dir = fresh_dir("dodont_controller_test");
  dodont::SkillsConfig s;
  s.robot = Robot::kPointMass;
  s.dodont.variant = dodont::Variant::kMetra;
  s.epochs = 2;
  s.metra.skill_dim = 2;
  s.metra.phi_width = s.metra.sac.hidden_width = 16;
  s.metra.episodes_per_epoch = 1;
  s.metra.grad_steps_per_epoch = 2;
  s.metra.batch_size = 32;
  s.metra.min_buffer_size = 200;
  s.metra.buffer_capacity = 1000;
  dodont::run_skills(s, {.out_dir = (dir / "skills").string(), .quiet = true});
  ControllerConfig c;
  c.skills = (dir / "skills" / "checkpoint.dodont").string();
  c.sac.steps = 120;
  c.sac.warmup = 64;
  c.sac.batch_size = 32;
  c.sac.eval_every = 60;
  c.sac.sac.hidden_width = 16;
  SacTaskRun run;
  run.out_dir = (dir / "controller").string();
  run.quiet = true;
  run_controller(c, run);
  checkpoint::LoadedFile f;
  checkpoint::load_file((dir / "controller" / "checkpoint.dodont").string(), &f);
  nn::Sequential policy, phi, controller;
  std::string error;
  ASSERT_TRUE(nn::read_sequential(f.model, "policy", &policy, &error)) << error;
  ASSERT_TRUE(nn::read_sequential(f.model, "phi", &phi, &error)) << error;
  ASSERT_TRUE(nn::read_sequential(f.model, "controller", &controller, &error)) << error;
  EXPECT_EQ(controller.in_features(), 4 + 2);  // observation, goal (x, y)
  EXPECT_EQ(controller.out_features(), 2);     // z
  uint32_t k = 0;
  ASSERT_TRUE(model_meta_u32(f.model, "runner.controller_interval", &k));
  EXPECT_EQ(k, 50u);
  // Calibration rows for the exporter: concat(obs, goal).
  checkpoint::LoadedFile cal;
  checkpoint::load_file((dir / "controller" / "calibration.dodont").string(), &cal);
  const uint32_t t = model_find_tensor(cal.model, "calib/controller/in0");
  ASSERT_NE(t, format::kNone);
  EXPECT_EQ(model_tensor(cal.model, t).dims[1], 6u);
  const GoalResult r = evaluate_controller(Robot::kPointMass, policy, controller, 50, 4, 0);
  EXPECT_EQ(r.goals, 4);
  EXPECT_GE(r.mean_min_distance, 0.0);
  // Resumed from 60 to 120 skill choices: the same controller as straight to 120.
  c.sac.steps = 60;
  run.out_dir = (dir / "resumed").string();
  run_controller(c, run);
  c.sac.steps = 120;
  run.resume = true;
  run_controller(c, run);
  const int64_t straight_steps = checkpoint::meta_i64(f.model, "dodont.train.steps");
  checkpoint::LoadedFile g;
  checkpoint::load_file((dir / "resumed" / "checkpoint.dodont").string(), &g);
  EXPECT_EQ(checkpoint::meta_i64(g.model, "dodont.train.steps"), straight_steps);
  for (const char* name : {"controller/fc0.weight", "train/q/p0", "train/alpha/p0"}) {
    const std::vector<float> x = tensor(dir / "controller" / "checkpoint.dodont", name);
    EXPECT_FALSE(x.empty()) << name;
    EXPECT_EQ(x, tensor(dir / "resumed" / "checkpoint.dodont", name)) << name;
  }
  // ... but not on other skills, nor with another interval.
  s.seed = 9;
  dodont::run_skills(s, {.out_dir = (dir / "skills2").string(), .quiet = true});
  ControllerConfig other = c;
  other.skills = (dir / "skills2" / "checkpoint.dodont").string();
  EXPECT_THROW(run_controller(other, run), std::runtime_error);
  other = c;
  other.interval = 25;
  EXPECT_THROW(run_controller(other, run), std::runtime_error);
  run.resume = false;
  // A checkpoint without phi is not a skills checkpoint.
  c.skills = (dir / "controller" / "missing.dodont").string();
  EXPECT_THROW(run_controller(c, run), std::runtime_error);
}

TEST(Plots, PathsAndCurveAreReadablePngs) {
  const fs::path dir = fresh_dir("dodont_plots_test");
  nn::Sequential policy = push_along_z();
  const evaluation::EvalResult r = evaluation::evaluate_policy(Robot::kPointMass, policy, 2,
                                                               evaluation::HazardSide::kLeft, 8, 0);
  ASSERT_EQ(r.skills.size(), 8u);
  // Each task keeps every trajectory's return, and its best one names the skill to deploy.
  for (const evaluation::TaskResult& t : r.tasks) {
    ASSERT_EQ(t.returns.size(), 8u) << t.name;
    EXPECT_EQ(t.returns[static_cast<size_t>(t.best_trajectory)], t.best_return) << t.name;
    EXPECT_EQ(*std::max_element(t.returns.begin(), t.returns.end()), t.best_return) << t.name;
  }
  evaluation::write_best_skills_json((dir / "skills.json").string(), r);
  const nlohmann::json best = nlohmann::json::parse(std::ifstream(dir / "skills.json"));
  ASSERT_EQ(best.size(), r.tasks.size());
  for (const evaluation::TaskResult& t : r.tasks)
    EXPECT_EQ(best.at(t.name).get<std::vector<float>>(),
              r.skills[static_cast<size_t>(t.best_trajectory)])
        << t.name;
  evaluation::write_paths_png((dir / "paths.png").string(), r, evaluation::HazardSide::kLeft);
  const cv::Mat img = cv::imread((dir / "paths.png").string());
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 640);
  // Not a blank page: many pixels are neither white nor the shading.
  int coloured = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      coloured += (p[0] < 200 || p[1] < 200) ? 1 : 0;
    }
  EXPECT_GT(coloured, 1000);
  {
    std::ofstream m(dir / "metrics.jsonl");
    m << "{\"epoch\":1,\"env_steps\":1600,\"reward\":0}\n"
      << "{\"epoch\":2,\"env_steps\":3200,\"eval_coverage\":12,\"seconds\":1}\n"
      << "{\"epoch\":3,\"env_steps\":4800,\"eval_coverage\":30,\"seconds\":1}\n";
  }
  const auto curve = evaluation::read_coverage_curve((dir / "metrics.jsonl").string());
  ASSERT_EQ(curve.size(), 2u);
  EXPECT_EQ(curve[1].first, 4800.0);
  EXPECT_EQ(curve[1].second, 30.0);
  evaluation::write_curve_png((dir / "coverage.png").string(), curve, "t", "x", "y");
  EXPECT_FALSE(cv::imread((dir / "coverage.png").string()).empty());
  EXPECT_THROW(evaluation::write_curve_png((dir / "none.png").string(), {}, "t", "x", "y"),
               std::runtime_error);
  EXPECT_THROW(evaluation::write_paths_png((dir / "no_such_dir" / "p.png").string(), r,
                                           evaluation::HazardSide::kNone),
               std::runtime_error);
}

}  // namespace
}  // namespace dodont::tasks
