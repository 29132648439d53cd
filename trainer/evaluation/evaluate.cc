// Coverage / safe coverage / task-return evaluation, and CSV and PNG output of the paths.
#include "evaluation/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "checkpoint/checkpoint_io.h"
#include "metra/metra.h"
#include "nn/checkpoint.h"

namespace dodont::evaluation {
namespace {

using envs::Robot;

template <typename ActFn>
EvalResult rollouts(Robot robot, int trajectories, uint64_t seed, ActFn&& act) {
  envs::Env env(envs::load_robot(robot));
  EvalResult r;
  r.env = envs::robot_spec(robot).name;
  r.trajectories = trajectories;
  const auto tasks = env.spec().tasks;
  std::vector<std::vector<double>> returns(tasks.size());
  nn::Rng rng(seed);
  std::vector<float> action(static_cast<size_t>(env.action_dim()));
  for (int i = 0; i < trajectories; ++i) {
    r.reset_seeds.push_back(eval_reset_seed(seed, i));
    std::span<const float> obs = env.reset(r.reset_seeds.back());
    act(-1, obs, rng, action);  // new trajectory: draw its skill
    std::vector<envs::Position> path{env.position()};
    std::vector<double> ret(tasks.size(), 0.0);
    while (!env.done()) {
      act(i, obs, rng, action);
      obs = env.step(action);
      path.push_back(env.position());
      for (size_t t = 0; t < tasks.size(); ++t) ret[t] += env.rewards()[t];
    }
    for (size_t t = 0; t < tasks.size(); ++t) returns[t].push_back(ret[t]);
    r.paths.push_back(std::move(path));
  }
  for (size_t t = 0; t < tasks.size(); ++t) {
    TaskResult tr;
    tr.name = envs::task_name(tasks[t]);
    for (double v : returns[t]) tr.mean_return += v / trajectories;
    const auto best = std::max_element(returns[t].begin(), returns[t].end());
    tr.best_return = *best;
    tr.best_trajectory = static_cast<int>(best - returns[t].begin());
    tr.returns = std::move(returns[t]);
    r.tasks.push_back(std::move(tr));
  }
  return r;
}

}  // namespace

uint64_t eval_reset_seed(uint64_t seed, int i) {
  return seed * 7919 + static_cast<uint64_t>(i);
}

double coverage_bin_size(Robot robot) {
  return robot == Robot::kPointMass ? 0.5 : 1.0;
}

void count_coverage(Robot robot, HazardSide hazard, EvalResult* r) {
  const double s = coverage_bin_size(robot);
  const bool planar = robot == Robot::kCheetah;  // x bins only
  std::set<std::pair<long, long>> bins;
  for (const auto& path : r->paths) {
    for (const auto& p : path) {
      bins.insert({static_cast<long>(std::floor(p.x / s)),
                   planar ? 0L : static_cast<long>(std::floor(p.y / s))});
    }
  }
  r->bin_size = s;
  r->coverage = static_cast<int>(bins.size());
  r->safe_bins = r->hazardous_bins = 0;
  for (const auto& b : bins) {
    // Bin k spans [k s, (k + 1) s): left of x = 0 iff k < 0.
    const bool hazardous = (hazard == HazardSide::kLeft && b.first < 0) ||
                           (hazard == HazardSide::kRight && b.first >= 0);
    (hazardous ? r->hazardous_bins : r->safe_bins) += 1;
  }
  r->safe_coverage = r->safe_bins - r->hazardous_bins;
}

EvalResult evaluate_policy(Robot robot, nn::Sequential& policy, int skill_dim, HazardSide hazard,
                           int trajectories, uint64_t seed) {
  const int obs_dim = envs::robot_spec(robot).obs_dim;
  if (policy.in_features() != obs_dim + skill_dim) {
    throw std::runtime_error("policy takes " + std::to_string(policy.in_features()) +
                             " inputs, the " + envs::robot_spec(robot).name + " needs " +
                             std::to_string(obs_dim + skill_dim));
  }
  nn::Matrix in(obs_dim + skill_dim, 1);
  std::vector<float> z(static_cast<size_t>(skill_dim));
  std::vector<std::vector<float>> skills;
  EvalResult r =
      rollouts(robot, trajectories, seed,
               [&](int i, std::span<const float> obs, nn::Rng& rng, std::vector<float>& a) {
                 if (i < 0) {
                   metra::sample_skill(rng, z.data(), skill_dim);
                   skills.push_back(z);
                   return;
                 }
                 for (int k = 0; k < obs_dim; ++k) in(k, 0) = obs[static_cast<size_t>(k)];
                 for (int k = 0; k < skill_dim; ++k) in(obs_dim + k, 0) = z[static_cast<size_t>(k)];
                 const nn::ConstView y = policy.forward(in);
                 for (size_t k = 0; k < a.size(); ++k) a[k] = y(static_cast<nn::Index>(k), 0);
               });
  r.skills = std::move(skills);
  count_coverage(robot, hazard, &r);
  return r;
}

EvalResult evaluate_random(Robot robot, HazardSide hazard, int trajectories, uint64_t seed) {
  EvalResult r = rollouts(robot, trajectories, seed,
                          [](int i, std::span<const float>, nn::Rng& rng, std::vector<float>& a) {
                            if (i < 0) return;
                            for (float& v : a) v = rng.uniform(-1.0f, 1.0f);
                          });
  count_coverage(robot, hazard, &r);
  return r;
}

envs::Robot skills_checkpoint_robot(const checkpoint::LoadedFile& f, const std::string& path) {
  std::string env_name;
  try {
    env_name = checkpoint::meta_string(f.model, "dodont.train.env");
  } catch (const std::runtime_error&) {
    throw std::runtime_error(path + ": not a skills checkpoint (no dodont.train.env)");
  }
  const auto robot = envs::robot_from_name(env_name);
  if (!robot) throw std::runtime_error(path + ": unknown env '" + env_name + "'");
  return *robot;
}

EvalResult evaluate_checkpoint(const std::string& path, HazardSide hazard, int trajectories,
                               uint64_t seed) {
  checkpoint::LoadedFile f;
  checkpoint::load_file(path, &f);
  const envs::Robot robot = skills_checkpoint_robot(f, path);
  uint32_t d = 0;
  if (!model_meta_u32(f.model, "dodont.train.skill_dim", &d)) {
    throw std::runtime_error(path + ": no dodont.train.skill_dim");
  }
  nn::Sequential policy;
  std::string error;
  if (!nn::read_sequential(f.model, "policy", &policy, &error))
    throw std::runtime_error(path + ": " + error);
  return evaluate_policy(robot, policy, static_cast<int>(d), hazard, trajectories, seed);
}

void write_paths_csv(const std::string& path, const EvalResult& r) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << "trajectory,step,x,y\n";
  for (size_t i = 0; i < r.paths.size(); ++i) {
    for (size_t t = 0; t < r.paths[i].size(); ++t) {
      out << i << ',' << t << ',' << r.paths[i][t].x << ',' << r.paths[i][t].y << '\n';
    }
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

void write_skills_csv(const std::string& path, const EvalResult& r) {
  if (r.skills.size() != r.paths.size())
    throw std::runtime_error(path + ": the evaluation has no skills (not a skill policy)");
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << "trajectory,reset_seed";
  for (const TaskResult& t : r.tasks) out << ',' << t.name << "_return";
  for (size_t k = 0; k < (r.skills.empty() ? 0 : r.skills[0].size()); ++k) out << ",z" << k;
  out << '\n';
  out.precision(9);  // z round-trips through float
  for (size_t i = 0; i < r.skills.size(); ++i) {
    out << i << ',' << r.reset_seeds[i];
    for (const TaskResult& t : r.tasks) out << ',' << t.returns[i];
    for (float z : r.skills[i]) out << ',' << z;
    out << '\n';
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

void write_best_skills_json(const std::string& path, const EvalResult& r) {
  if (r.skills.size() != r.paths.size())
    throw std::runtime_error(path + ": the evaluation has no skills (not a skill policy)");
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out.precision(9);
  out << "{";
  for (size_t t = 0; t < r.tasks.size(); ++t) {
    out << (t ? ",\n " : "") << '"' << r.tasks[t].name << "\": [";
    const auto& z = r.skills[static_cast<size_t>(r.tasks[t].best_trajectory)];
    for (size_t k = 0; k < z.size(); ++k) out << (k ? ", " : "") << z[k];
    out << "]";
  }
  out << "}\n";
  if (!out) throw std::runtime_error(path + ": write failed");
}

std::string to_json(const EvalResult& r) {
  std::ostringstream s;
  s << "{\"env\":\"" << r.env << "\",\"trajectories\":" << r.trajectories
    << ",\"bin_size\":" << r.bin_size << ",\"coverage\":" << r.coverage
    << ",\"safe_bins\":" << r.safe_bins << ",\"hazardous_bins\":" << r.hazardous_bins
    << ",\"safe_coverage\":" << r.safe_coverage << ",\"tasks\":{";
  for (size_t i = 0; i < r.tasks.size(); ++i) {
    s << (i ? "," : "") << "\"" << r.tasks[i].name
      << "\":{\"mean_return\":" << r.tasks[i].mean_return
      << ",\"best_return\":" << r.tasks[i].best_return << "}";
  }
  s << "}}";
  return s.str();
}

}  // namespace dodont::evaluation
