// The SAC loop on an extrinsic reward: random warm-up, then act / store / update each step.
#include "tasks/sac_task.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "checkpoint/checkpoint_io.h"
#include "checkpoint/config_values.h"
#include "dodont/metadata.h"
#include "metra/replay_buffer.h"
#include "nn/matmul.h"

namespace dodont::tasks {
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
    c->steps = checkpoint::positive_int(key, value);
  else if (key == "warmup")
    c->warmup = checkpoint::positive_int(key, value);
  else if (key == "updates_per_step")
    c->updates_per_step = checkpoint::positive_int(key, value);
  else if (key == "batch_size")
    c->batch_size = checkpoint::positive_int(key, value);
  else if (key == "buffer_capacity")
    c->buffer_capacity = checkpoint::positive_int(key, value);
  else if (key == "eval_every")
    c->eval_every = checkpoint::positive_int(key, value);
  else if (key == "eval_episodes")
    c->eval_episodes = checkpoint::positive_int(key, value);
  else if (key == "checkpoint_every")
    c->checkpoint_every = checkpoint::positive_int(key, value);
  else if (key == "width")
    s.hidden_width = checkpoint::positive_int(key, value);
  else if (key == "lr")
    s.lr = s.alpha_lr = checkpoint::parse_double(key, value);
  else if (key == "gamma")
    s.gamma = static_cast<float>(checkpoint::parse_double(key, value));
  else if (key == "tau")
    s.tau = static_cast<float>(checkpoint::parse_double(key, value));
  else if (key == "alpha0")
    s.alpha0 = static_cast<float>(checkpoint::parse_double(key, value));
  else if (key == "target_entropy_per_action_dim")
    s.target_entropy_per_action_dim = static_cast<float>(checkpoint::parse_double(key, value));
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

namespace {

// Where a run stands between two episodes: what a checkpoint holds beyond the networks.
struct SacTaskProgress {
  int64_t step = 0, episode = 0;
  uint64_t rng_state = 0;
  double last_eval = 0;
};

// 1. the replay buffer, 2. the checkpoint that names it (atomic), 3. the older replay file.
void save_checkpoint(const SacTaskRun& run, sac::Sac& sac, const metra::ReplayBuffer& buffer,
                     const SacTaskProgress& p, std::string* previous_replay) {
  const std::string replay = checkpoint::replay_file_name(p.step);
  checkpoint::write_replay_file(run.out_dir + "/" + replay, buffer, run.producer,
                                "dodont.train.steps", p.step);
  ModelWriter w;
  w.set_string("dodont.kind", "checkpoint");
  w.set_string("dodont.producer", run.producer);
  run.fill_checkpoint(w, sac, buffer, p.step);
  w.set_i64("dodont.train.steps", p.step);
  w.set_i64("dodont.train.episode", p.episode);
  // The stream's state as a bit pattern (the container has no u64).
  w.set_i64("dodont.train.rng_state", static_cast<int64_t>(p.rng_state));
  w.set_f64("dodont.train.last_eval", p.last_eval);
  w.set_string("dodont.train.replay_file", replay);
  checkpoint::add_sac_state(w, sac);
  checkpoint::write_file(run.out_dir + "/checkpoint.dodont", w);
  checkpoint::drop_older_replay(run.out_dir, replay, previous_replay);
}

SacTaskProgress restore_checkpoint(const SacTaskRun& run, sac::Sac& sac,
                                   metra::ReplayBuffer* buffer, std::string* previous_replay) {
  const std::string path = run.out_dir + "/checkpoint.dodont";
  if (!std::filesystem::exists(path))
    throw std::runtime_error(path + ": no checkpoint to resume from");
  checkpoint::LoadedFile f;
  checkpoint::load_file(path, &f);
  const Model& m = f.model;
  SacTaskProgress p;
  try {
    const std::string producer = checkpoint::meta_string(m, "dodont.producer");
    if (producer != run.producer)
      throw std::runtime_error("written by " + producer + ", not " + run.producer);
    if (run.check_resume) run.check_resume(m);
    p.step = checkpoint::meta_i64(m, "dodont.train.steps");
    p.episode = checkpoint::meta_i64(m, "dodont.train.episode");
    p.rng_state = static_cast<uint64_t>(checkpoint::meta_i64(m, "dodont.train.rng_state"));
    std::string error;
    if (!metadata::read_real(m, "dodont.train.last_eval", &p.last_eval, &error))
      throw std::runtime_error(error.empty() ? "no metadata 'dodont.train.last_eval'" : error);
    checkpoint::read_sac_state(m, sac);
    *previous_replay = checkpoint::meta_string(m, "dodont.train.replay_file");
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  checkpoint::read_replay_file(run.out_dir + "/" + *previous_replay, "dodont.train.steps", p.step,
                               buffer);
  return p;
}

}  // namespace

double run_sac_task(SacProblem& train, SacProblem& eval, const SacTaskConfig& c,
                    const SacTaskRun& run) {
  if (c.batch_size > c.warmup) throw std::runtime_error("warmup must be at least batch_size");
  if (!run.fill_checkpoint) throw std::logic_error("run_sac_task: no fill_checkpoint");
  nn::set_num_threads(c.threads);
  const int obs_dim = train.obs_dim(), act_dim = train.action_dim();
  sac::Sac sac(obs_dim, act_dim, c.sac, c.seed);
  // The capacity does not depend on c.steps, so a run stopped early and resumed keeps what an
  // uninterrupted one would (pages are only touched as the ring fills).
  metra::ReplayBuffer buffer(obs_dim, act_dim, /*skill_dim=*/0, c.buffer_capacity);
  metra::Minibatch batch;
  batch.resize(obs_dim, act_dim, 0, c.batch_size);
  std::filesystem::create_directories(run.out_dir);
  SacTaskProgress p;
  p.rng_state = c.seed ^ 0xA5A5A5A5ull;
  std::string previous_replay;
  if (run.resume) p = restore_checkpoint(run, sac, &buffer, &previous_replay);
  std::ofstream metrics(run.out_dir + "/metrics.jsonl",
                        run.resume ? std::ios::app : std::ios::trunc);
  if (!metrics) throw std::runtime_error(run.out_dir + "/metrics.jsonl: cannot open for writing");
  if (!run.quiet) {
    std::fprintf(stderr, "%s", describe(c).c_str());
    if (run.resume)
      std::fprintf(stderr, "resuming after step %lld (%lld transitions)\n",
                   static_cast<long long>(p.step), static_cast<long long>(buffer.size()));
  }

  nn::Rng rng(p.rng_state);
  nn::Matrix in(obs_dim, 1), a(act_dim, 1);
  std::vector<float> prev(static_cast<size_t>(obs_dim));
  sac::SacStats stats{};
  int64_t& step = p.step;
  int64_t last_saved = step, last_eval_step = run.resume ? step : -1;
  auto t0 = std::chrono::steady_clock::now();
  auto evaluate_now = [&] {
    const SacEvaluation e = evaluate_sac(sac, eval, c.eval_episodes, 0x5EEDull + c.seed);
    p.last_eval = e.mean_return;
    last_eval_step = step;
    metrics << "{\"eval\":true,\"steps\":" << step << ",\"eval_return\":" << rounded(e.mean_return);
    for (const auto& f : e.figures) metrics << ",\"eval_" << f.first << "\":" << rounded(f.second);
    metrics << "}\n";
    if (!run.quiet) {
      const double secs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "%s step %lld/%lld  eval return %.2f", run.label.c_str(),
                   static_cast<long long>(step), static_cast<long long>(c.steps), e.mean_return);
      for (const auto& f : e.figures) std::fprintf(stderr, "  %s %.3f", f.first.c_str(), f.second);
      std::fprintf(stderr, "  alpha %.4f  %.1f s\n", sac.alpha(), secs);
    }
  };
  while (step < c.steps) {
    std::span<const float> obs =
        train.reset(c.seed * 1000003ull + static_cast<uint64_t>(p.episode));
    double ret = 0;
    for (bool last = false; !last;) {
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
      if (step % c.eval_every == 0) evaluate_now();
    }
    ++p.episode;
    metrics << "{\"episode\":" << p.episode << ",\"steps\":" << step
            << ",\"return\":" << rounded(ret) << ",\"q_loss\":" << rounded(stats.q_loss)
            << ",\"policy_loss\":" << rounded(stats.policy_loss)
            << ",\"alpha\":" << rounded(sac.alpha()) << ",\"entropy\":" << rounded(stats.entropy);
    for (const auto& f : train.episode_figures())
      metrics << ",\"" << f.first << "\":" << rounded(f.second);
    metrics << "}\n";
    const bool stopping = (run.stop_flag && *run.stop_flag) || step >= c.steps;
    if (stopping && last_eval_step != step) evaluate_now();
    metrics.flush();
    if (stopping || step / c.checkpoint_every > last_saved / c.checkpoint_every) {
      p.rng_state = rng.state();
      save_checkpoint(run, sac, buffer, p, &previous_replay);
      last_saved = step;
    }
    if (stopping) break;
  }
  return p.last_eval;
}

}  // namespace dodont::tasks
