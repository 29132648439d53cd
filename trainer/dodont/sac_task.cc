// The SAC loop on an extrinsic reward: random warm-up, then act / store / update each step.
#include "dodont/sac_task.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "dodont/config_values.h"
#include "metra/replay_buffer.h"
#include "nn/matmul.h"

namespace dodont::dodont {
namespace {

std::string rounded(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

void apply_sac_task_value(const std::string& key, const std::string& value, SacTaskConfig* c) {
  sac::SacConfig& s = c->sac;
  if (key == "steps")
    c->steps = positive_int(key, value);
  else if (key == "warmup")
    c->warmup = positive_int(key, value);
  else if (key == "updates_per_step")
    c->updates_per_step = positive_int(key, value);
  else if (key == "batch_size")
    c->batch_size = positive_int(key, value);
  else if (key == "buffer_capacity")
    c->buffer_capacity = positive_int(key, value);
  else if (key == "eval_every")
    c->eval_every = positive_int(key, value);
  else if (key == "eval_episodes")
    c->eval_episodes = positive_int(key, value);
  else if (key == "checkpoint_every")
    c->checkpoint_every = positive_int(key, value);
  else if (key == "width")
    s.hidden_width = positive_int(key, value);
  else if (key == "lr")
    s.lr = s.alpha_lr = parse_double(key, value);
  else if (key == "gamma")
    s.gamma = static_cast<float>(parse_double(key, value));
  else if (key == "tau")
    s.tau = static_cast<float>(parse_double(key, value));
  else if (key == "alpha0")
    s.alpha0 = static_cast<float>(parse_double(key, value));
  else if (key == "target_entropy_per_action_dim")
    s.target_entropy_per_action_dim = static_cast<float>(parse_double(key, value));
  else
    throw std::runtime_error("unknown setting '" + key + "'");
}

void apply_sac_task_args(const std::vector<std::string>& sets, int64_t steps, int width,
                         int threads, uint64_t seed, SacTaskConfig* c) {
  for (const std::string& s : sets) {
    const size_t eq = s.find('=');
    if (eq == std::string::npos) throw std::runtime_error("--set: '" + s + "' is not key=value");
    apply_sac_task_value(s.substr(0, eq), s.substr(eq + 1), c);
  }
  if (steps < 0) throw std::runtime_error("--steps: must be >= 1");
  if (steps > 0) apply_sac_task_value("steps", std::to_string(steps), c);
  if (width) apply_sac_task_value("width", std::to_string(width), c);
  if (threads < 0 || threads > 2) {
    throw std::runtime_error("--threads: 1 or 2 (the NN library runs 1 or 2)");
  }
  if (threads) c->threads = threads;
  c->seed = seed;
  if (c->warmup > c->steps) c->warmup = std::max<int64_t>(c->batch_size, c->steps / 10);
}

std::string describe(const SacTaskConfig& c) {
  std::ostringstream o;
  o << "steps = " << c.steps << "\nwarmup = " << c.warmup
    << "\nupdates_per_step = " << c.updates_per_step << "\nbatch_size = " << c.batch_size
    << "\nbuffer_capacity = " << c.buffer_capacity << "\neval_every = " << c.eval_every
    << "\neval_episodes = " << c.eval_episodes << "\ncheckpoint_every = " << c.checkpoint_every
    << "\nthreads = " << c.threads << "\nseed = " << c.seed << "\nwidth = " << c.sac.hidden_width
    << "\nlr = " << c.sac.lr << "\ngamma = " << c.sac.gamma << "\ntau = " << c.sac.tau
    << "\nalpha0 = " << c.sac.alpha0
    << "\ntarget_entropy_per_action_dim = " << c.sac.target_entropy_per_action_dim << "\n";
  return o.str();
}

SacEvaluation evaluate_sac(sac::Sac& sac, SacProblem& problem, int episodes, uint64_t seed) {
  SacEvaluation out;
  nn::Matrix in(problem.obs_dim(), 1), a(problem.action_dim(), 1);
  nn::Rng unused(seed);
  for (int e = 0; e < episodes; ++e) {
    std::span<const float> obs = problem.reset(seed + static_cast<uint64_t>(e));
    double ret = 0;
    for (bool last = false; !last;) {
      for (int i = 0; i < problem.obs_dim(); ++i) in(i, 0) = obs[static_cast<size_t>(i)];
      sac.act(in, /*deterministic=*/true, unused, a);
      double r = 0;
      bool terminal = false;
      obs = problem.step(std::span<const float>(a.data(), static_cast<size_t>(a.size())), &r,
                         &terminal, &last);
      ret += r;
    }
    out.mean_return += ret / episodes;
    const auto figures = problem.episode_figures();
    if (out.figures.empty())
      for (const auto& f : figures) out.figures.emplace_back(f.first, 0.0);
    for (size_t i = 0; i < figures.size() && i < out.figures.size(); ++i)
      out.figures[i].second += figures[i].second / episodes;
  }
  return out;
}

double run_sac_task(SacProblem& train, SacProblem& eval, const SacTaskConfig& c,
                    const SacTaskRun& run) {
  if (c.batch_size > c.warmup) throw std::runtime_error("warmup must be at least batch_size");
  nn::set_num_threads(c.threads);
  const int obs_dim = train.obs_dim(), act_dim = train.action_dim();
  sac::Sac sac(obs_dim, act_dim, c.sac, c.seed);
  metra::ReplayBuffer buffer(obs_dim, act_dim, /*skill_dim=*/0,
                             std::min<int64_t>(c.buffer_capacity, c.steps));
  metra::Minibatch batch;
  batch.resize(obs_dim, act_dim, 0, c.batch_size);
  std::filesystem::create_directories(run.out_dir);
  std::ofstream metrics(run.out_dir + "/metrics.jsonl", std::ios::trunc);
  if (!metrics) throw std::runtime_error(run.out_dir + "/metrics.jsonl: cannot open for writing");
  if (!run.quiet) std::fprintf(stderr, "%s", describe(c).c_str());

  nn::Rng rng(c.seed ^ 0xA5A5A5A5ull);
  nn::Matrix in(obs_dim, 1), a(act_dim, 1);
  std::vector<float> prev(static_cast<size_t>(obs_dim));
  sac::SacStats stats{};
  double last_eval = 0;
  int64_t step = 0, episode = 0, last_saved = -1;
  auto t0 = std::chrono::steady_clock::now();
  while (step < c.steps) {
    std::span<const float> obs = train.reset(c.seed * 1000003ull + static_cast<uint64_t>(episode));
    double ret = 0;
    bool last = false;
    while (!last && step < c.steps) {
      for (int i = 0; i < obs_dim; ++i)
        prev[static_cast<size_t>(i)] = in(i, 0) = obs[static_cast<size_t>(i)];
      if (step < c.warmup) {
        for (int j = 0; j < act_dim; ++j) a(j, 0) = rng.uniform(-1.0f, 1.0f);
      } else {
        sac.act(in, /*deterministic=*/false, rng, a);
      }
      double r = 0;
      bool terminal = false;
      obs = train.step(std::span<const float>(a.data(), static_cast<size_t>(act_dim)), &r,
                       &terminal, &last);
      ret += r;
      const float zero = 0;
      buffer.add(prev.data(), a.data(), obs.data(), &zero, terminal, static_cast<float>(r));
      ++step;
      if (step >= c.warmup) {
        for (int u = 0; u < c.updates_per_step; ++u) {
          buffer.sample(rng, &batch);
          // The buffer's score column holds the reward here (no instruction network).
          stats = sac.update(batch.obs, batch.action, batch.score, batch.next_obs, batch.done, rng);
        }
      }
      if (step % c.eval_every == 0 || step == c.steps) {
        const SacEvaluation e = evaluate_sac(sac, eval, c.eval_episodes, 0x5EEDull + c.seed);
        last_eval = e.mean_return;
        metrics << "{\"eval\":true,\"steps\":" << step
                << ",\"eval_return\":" << rounded(e.mean_return);
        for (const auto& f : e.figures)
          metrics << ",\"eval_" << f.first << "\":" << rounded(f.second);
        metrics << "}\n";
        if (!run.quiet) {
          const double secs =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          std::fprintf(stderr, "%s step %lld/%lld  eval return %.2f", run.label.c_str(),
                       static_cast<long long>(step), static_cast<long long>(c.steps),
                       e.mean_return);
          for (const auto& f : e.figures)
            std::fprintf(stderr, "  %s %.3f", f.first.c_str(), f.second);
          std::fprintf(stderr, "  alpha %.4f  %.1f s\n", sac.alpha(), secs);
        }
      }
      if (step % c.checkpoint_every == 0 && run.save) {
        run.save(sac, buffer, step);
        last_saved = step;
      }
    }
    ++episode;
    metrics << "{\"episode\":" << episode << ",\"steps\":" << step << ",\"return\":" << rounded(ret)
            << ",\"q_loss\":" << rounded(stats.q_loss)
            << ",\"policy_loss\":" << rounded(stats.policy_loss)
            << ",\"alpha\":" << rounded(sac.alpha()) << ",\"entropy\":" << rounded(stats.entropy);
    for (const auto& f : train.episode_figures())
      metrics << ",\"" << f.first << "\":" << rounded(f.second);
    metrics << "}\n";
    metrics.flush();
    if (run.stop_flag && *run.stop_flag) break;
  }
  if (run.save && last_saved != step) run.save(sac, buffer, step);
  return last_eval;
}

}  // namespace dodont::dodont
