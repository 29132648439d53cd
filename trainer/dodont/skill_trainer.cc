// The skills job: epochs of collection and METRA / DoDont updates, metrics, checkpoints, resume.
#include "dodont/skill_trainer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "checkpoint/checkpoint_io.h"
#include "checkpoint/config_values.h"
#include "dodont/calibration_rollouts.h"
#include "dodont/metadata.h"
#include "dodont/obs_normalizer.h"
#include "envs/env.h"
#include "evaluation/evaluate.h"
#include "nn/checkpoint.h"
#include "nn/matmul.h"

namespace dodont::dodont {
namespace {

namespace fs = std::filesystem;
using nn::Index;

[[noreturn]] void fail(const std::string& msg) {
  throw std::runtime_error(msg);
}

// Per-(seed, epoch, episode) streams, so a resumed run draws what an uninterrupted one would.
uint64_t stream(uint64_t seed, uint64_t a, uint64_t b) {
  nn::Rng r(seed * 0x9E3779B97F4A7C15ull ^ (a * 0xD1B54A32D192ED03ull) ^
            (b + 0x632BE59BD9B4E019ull));
  return r.next_u64();
}

std::string rounded(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

void apply_config_value(const std::string& key, const std::string& value, SkillsConfig* c) {
  metra::MetraConfig& m = c->metra;
  if (key == "skill_dim")
    m.skill_dim = checkpoint::positive_int(key, value);
  else if (key == "width")
    m.phi_width = m.sac.hidden_width = checkpoint::positive_int(key, value);
  else if (key == "phi_width")
    m.phi_width = checkpoint::positive_int(key, value);
  else if (key == "sac_width")
    m.sac.hidden_width = checkpoint::positive_int(key, value);
  else if (key == "lr")
    m.phi_lr = m.dual_lr = m.sac.lr = m.sac.alpha_lr = checkpoint::parse_double(key, value);
  else if (key == "dual_lambda0")
    m.dual_lambda0 = static_cast<float>(checkpoint::parse_double(key, value));
  else if (key == "dual_slack")
    m.dual_slack = static_cast<float>(checkpoint::parse_double(key, value));
  else if (key == "episodes_per_epoch")
    m.episodes_per_epoch = checkpoint::positive_int(key, value);
  else if (key == "grad_steps_per_epoch")
    m.grad_steps_per_epoch = checkpoint::positive_int(key, value);
  else if (key == "batch_size")
    m.batch_size = checkpoint::positive_int(key, value);
  else if (key == "buffer_capacity")
    m.buffer_capacity = checkpoint::positive_int(key, value);
  else if (key == "min_buffer_size")
    m.min_buffer_size = checkpoint::positive_int(key, value);
  else if (key == "normalizer_rollouts")
    m.normalizer_rollouts = value == "0" ? 0 : checkpoint::positive_int(key, value);
  else if (key == "gamma")
    m.sac.gamma = static_cast<float>(checkpoint::parse_double(key, value));
  else if (key == "tau")
    m.sac.tau = static_cast<float>(checkpoint::parse_double(key, value));
  else if (key == "alpha0")
    m.sac.alpha0 = static_cast<float>(checkpoint::parse_double(key, value));
  else if (key == "instruction_alpha")
    c->dodont.alpha = static_cast<float>(checkpoint::parse_double(key, value));
  else if (key == "variant") {
    const auto v = variant_from_name(value);
    if (!v) fail("variant: '" + value + "' is not metra, dodont, only-dos, additive or constraint");
    c->dodont.variant = *v;
  } else if (key == "checkpoint_every")
    c->checkpoint_every = checkpoint::positive_int(key, value);
  else if (key == "eval_every")
    c->eval_every = checkpoint::positive_int(key, value);
  else if (key == "calibration_rows")
    c->calibration_rows = checkpoint::positive_int(key, value);
  else if (key == "calibration_rollouts") {
    const double v = checkpoint::parse_double(key, value);
    if (v < 0 || v != std::floor(v) || v > 100000)
      fail("calibration_rollouts: '" + value + "' is not a whole number in [0, 100000]");
    c->calibration_rollouts = static_cast<int>(v);
  } else if (key == "threads") {
    c->threads = checkpoint::positive_int(key, value);
    if (c->threads > 2) fail("threads: " + value + " (the NN library runs 1 or 2)");
  } else
    fail("unknown setting '" + key + "'");
}

void apply_config_file(const std::string& path, SkillsConfig* config) {
  std::ifstream in(path);
  if (!in) fail(path + ": cannot open");
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    const size_t eq = line.find('=');
    auto trim = [](std::string s) {
      const size_t a = s.find_first_not_of(" \t\r"), b = s.find_last_not_of(" \t\r");
      return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
    };
    if (trim(line).empty()) continue;
    if (eq == std::string::npos) fail(path + ":" + std::to_string(n) + ": expected 'key = value'");
    try {
      apply_config_value(trim(line.substr(0, eq)), trim(line.substr(eq + 1)), config);
    } catch (const std::runtime_error& e) {
      fail(path + ":" + std::to_string(n) + ": " + e.what());
    }
  }
}

std::string describe(const SkillsConfig& c) {
  const metra::MetraConfig& m = c.metra;
  std::ostringstream s;
  s << "env = " << envs::robot_spec(c.robot).name << "\nseed = " << c.seed
    << "\nepochs = " << c.epochs << "\nvariant = " << variant_name(c.dodont.variant)
    << "\ninstruction = " << (c.instruction.empty() ? "(none)" : c.instruction)
    << "\ninstruction_alpha = " << c.dodont.alpha << "\nskill_dim = " << m.skill_dim
    << "\nphi_width = " << m.phi_width << "\nsac_width = " << m.sac.hidden_width
    << "\nlr = " << m.phi_lr << "\ndual_lambda0 = " << m.dual_lambda0
    << "\ndual_slack = " << m.dual_slack << "\nepisodes_per_epoch = " << m.episodes_per_epoch
    << "\ngrad_steps_per_epoch = " << m.grad_steps_per_epoch << "\nbatch_size = " << m.batch_size
    << "\nbuffer_capacity = " << m.buffer_capacity << "\nmin_buffer_size = " << m.min_buffer_size
    << "\nnormalizer_rollouts = " << m.normalizer_rollouts << "\ngamma = " << m.sac.gamma
    << "\ntau = " << m.sac.tau << "\nalpha0 = " << m.sac.alpha0
    << "\ntarget_entropy_per_action_dim = " << m.sac.target_entropy_per_action_dim
    << "\nthreads = " << c.threads << "\ncheckpoint_every = " << c.checkpoint_every
    << "\neval_every = " << c.eval_every << "\ncalibration_rows = " << c.calibration_rows
    << "\ncalibration_rollouts = " << c.calibration_rollouts << "\n";
  return s.str();
}

namespace {

// Everything one run owns.
class Job {
 public:
  Job(const SkillsConfig& c, const RunOptions& o)
      : c_(c),
        o_(o),
        env_(envs::load_robot(c.robot)),
        obs_dim_(env_.obs_dim()),
        act_dim_(env_.action_dim()),
        d_(c.metra.skill_dim),
        metra_(obs_dim_, act_dim_, c.metra, c.seed),
        buffer_(obs_dim_, act_dim_, d_, c.metra.buffer_capacity) {
    if (!c.instruction.empty()) {
      if (o.scorer_factory) scorer_ = o.scorer_factory(c.instruction, env_);
      if (!scorer_) scorer_ = std::make_unique<Scorer>(Scorer::load(c.instruction, obs_dim_));
    }
    if (c.dodont.variant != Variant::kMetra && !scorer_) {
      fail(std::string("variant ") + variant_name(c.dodont.variant) +
           " needs a scorer: pass --instruction CKPT");
    }
    batch_.resize(obs_dim_, act_dim_, d_, c.metra.batch_size);
    const int steps = env_.spec().episode_steps;
    ep_obs_.resize(obs_dim_, steps);
    ep_next_.resize(obs_dim_, steps);
    ep_act_.resize(act_dim_, steps);
    pairs_.resize(2 * obs_dim_, steps);
    scores_.resize(1, steps);
    policy_in_.resize(obs_dim_ + d_, 1);
    action_.resize(act_dim_, 1);
  }

  void run() {
    fs::create_directories(o_.out_dir);
    int64_t epoch = 0;
    if (o_.resume) {
      epoch = restore();
    } else if (c_.metra.normalizer_rollouts > 0) {
      norm_ = measure_random_rollouts(c_.robot, c_.metra.normalizer_rollouts,
                                      c_.metra.normalizer_rollout_steps, c_.seed);
    }
    if (!o_.quiet) std::fprintf(stderr, "%s", describe(c_).c_str());
    if (o_.resume) keep_metrics_up_to(epoch);
    std::ofstream metrics(o_.out_dir + "/metrics.jsonl",
                          o_.resume ? std::ios::app : std::ios::trunc);
    if (!metrics) fail(o_.out_dir + "/metrics.jsonl: cannot open for writing");
    int64_t last_saved = epoch;
    while (epoch < c_.epochs) {
      const auto t0 = std::chrono::steady_clock::now();
      nn::Rng rng(stream(c_.seed, static_cast<uint64_t>(epoch), 0));
      double score_sum = 0, x_abs = 0;
      for (int e = 0; e < c_.metra.episodes_per_epoch; ++e)
        collect(epoch, e, rng, &score_sum, &x_abs);
      metra::MetraStats s{};
      int steps = 0;
      if (buffer_.size() >= c_.metra.min_buffer_size) {
        for (; steps < c_.metra.grad_steps_per_epoch; ++steps) {
          buffer_.sample(rng, &batch_);
          norm_.apply(batch_.obs);
          norm_.apply(batch_.next_obs);
          s = dodont_update(metra_, c_.dodont, batch_, &reward_, rng);
        }
      }
      ++epoch;
      const double secs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double episodes = c_.metra.episodes_per_epoch;
      const int64_t env_steps = epoch * c_.metra.episodes_per_epoch * env_.spec().episode_steps;
      metrics << "{\"epoch\":" << epoch << ",\"env_steps\":" << env_steps
              << ",\"updated\":" << (steps > 0 ? "true" : "false")
              << ",\"phi_loss\":" << rounded(s.phi.phi_loss)
              << ",\"lambda\":" << rounded(metra_.lambda())
              << ",\"reward\":" << rounded(s.mean_reward) << ",\"q_loss\":" << rounded(s.sac.q_loss)
              << ",\"policy_loss\":" << rounded(s.sac.policy_loss)
              << ",\"alpha\":" << rounded(metra_.sac.alpha())
              << ",\"entropy\":" << rounded(s.sac.entropy)
              << ",\"mean_p_hat\":" << rounded(score_sum / (episodes * env_.spec().episode_steps))
              << ",\"mean_abs_final_x\":" << rounded(x_abs / episodes);
      if (epoch % c_.eval_every == 0 || epoch == c_.epochs) write_eval(metrics);
      metrics << ",\"seconds\":" << rounded(secs) << "}\n";
      metrics.flush();
      if (!o_.quiet) {
        std::fprintf(stderr,
                     "epoch %lld/%lld  env steps %lld  r %.4f  lambda %.3g  alpha %.4f  "
                     "|x_T| %.2f  %.2f s\n",
                     static_cast<long long>(epoch), static_cast<long long>(c_.epochs),
                     static_cast<long long>(env_steps), s.mean_reward, metra_.lambda(),
                     metra_.sac.alpha(), x_abs / episodes, secs);
      }
      const bool stop = o_.stop_flag && *o_.stop_flag;
      if (epoch % c_.checkpoint_every == 0 || epoch == c_.epochs || stop) {
        save(epoch);
        last_saved = epoch;
      }
      if (stop) break;
    }
    if (last_saved != epoch) save(epoch);
  }

 private:
  // The coverage curve: 48 deterministic trajectories with a fixed seed (no training stream is
  // drawn from, so resumed runs stay bit-identical).
  // A run killed after its last checkpoint logged epochs it will now run again: the log keeps its
  // lines up to the checkpoint's epoch (and drops a line torn by the kill), so a resumed run's
  // metrics.jsonl reads as one uninterrupted run's.
  void keep_metrics_up_to(int64_t epoch) {
    const std::string path = o_.out_dir + "/metrics.jsonl";
    std::ifstream in(path);
    if (!in) return;
    std::string kept, line;
    while (std::getline(in, line) && !in.eof()) {
      const std::string key = "{\"epoch\":";
      if (line.rfind(key, 0) != 0 || line.back() != '}') break;
      if (std::strtoll(line.c_str() + key.size(), nullptr, 10) > epoch) break;
      kept += line + "\n";
    }
    std::ofstream out(path + ".tmp", std::ios::trunc);
    out << kept;
    out.close();
    if (!out) fail(path + ".tmp: cannot write");
    fs::rename(path + ".tmp", path);
  }

  void write_eval(std::ofstream& metrics) {
    nn::Sequential policy = deploy_policy();
    const evaluation::EvalResult r = evaluation::evaluate_policy(
        c_.robot, policy, d_, evaluation::HazardSide::kNone, 48, c_.seed);
    metrics << ",\"eval_coverage\":" << r.coverage;
    for (const evaluation::TaskResult& t : r.tasks)
      metrics << ",\"eval_best_" << t.name << "\":" << rounded(t.best_return);
  }

  void collect(int64_t epoch, int e, nn::Rng& rng, double* score_sum, double* x_abs) {
    float z[64];
    metra::sample_skill(rng, z, d_);
    std::span<const float> obs =
        env_.reset(stream(c_.seed, static_cast<uint64_t>(epoch), 1 + static_cast<uint64_t>(e)));
    if (scorer_) scorer_->observe(env_.mj_data(), /*first=*/true);
    const int steps = env_.spec().episode_steps;
    for (int t = 0; t < steps; ++t) {
      for (int i = 0; i < obs_dim_; ++i)
        policy_in_(i, 0) = ep_obs_(i, t) = obs[static_cast<size_t>(i)];
      for (int k = 0; k < d_; ++k) policy_in_(obs_dim_ + k, 0) = z[k];
      norm_.apply(policy_in_);
      metra_.sac.act(policy_in_, /*deterministic=*/false, rng, action_);
      ep_act_.col(t) = action_.col(0);
      obs = env_.step(std::span<const float>(action_.data(), static_cast<size_t>(act_dim_)));
      for (int i = 0; i < obs_dim_; ++i) ep_next_(i, t) = obs[static_cast<size_t>(i)];
      if (scorer_) scorer_->observe(env_.mj_data(), /*first=*/false);
    }
    *x_abs += std::abs(env_.position().x);
    // p_hat once per transition, at collection time (DoDont: the scorer is frozen).
    if (scorer_) {
      pairs_.topRows(obs_dim_) = ep_obs_;
      pairs_.bottomRows(obs_dim_) = ep_next_;
      scorer_->score(pairs_, scores_);
    } else {
      scores_.setOnes();
    }
    for (int t = 0; t < steps; ++t) {
      *score_sum += scores_(0, t);
      buffer_.add(ep_obs_.col(t).data(), ep_act_.col(t).data(), ep_next_.col(t).data(), z,
                  /*done=*/t == steps - 1, scores_(0, t));
    }
  }

  // The graphs as deployed: on raw observations (the normaliser as their first layer).
  nn::Sequential deploy_policy() const {
    return norm_.prepend_to(metra_.sac.deterministic_policy());
  }
  nn::Sequential deploy_phi() const { return norm_.prepend_to(metra_.phi); }

  void save(int64_t epoch) {
    const std::string replay = checkpoint::replay_file_name(epoch);
    // 1. The replay buffer (large), then 2. the checkpoint that names it, then 3. drop the old one.
    checkpoint::write_replay_file(o_.out_dir + "/" + replay, buffer_, "dodont-train skills",
                                  "dodont.train.epoch", epoch);
    ModelWriter w;
    w.set_string("dodont.kind", "checkpoint");
    w.set_string("dodont.producer", "dodont-train skills");
    w.set_string("dodont.model_name", std::string("skills-") + envs::robot_spec(c_.robot).name);
    w.set_string("dodont.train.env", envs::robot_spec(c_.robot).name);
    w.set_string("dodont.train.variant", variant_name(c_.dodont.variant));
    w.set_string("dodont.train.config", describe(c_));
    w.set_string("dodont.train.replay_file", replay);
    w.set_u32("dodont.train.skill_dim", static_cast<uint32_t>(d_));
    w.set_u32("dodont.train.obs_dim", static_cast<uint32_t>(obs_dim_));
    w.set_u32("dodont.train.action_dim", static_cast<uint32_t>(act_dim_));
    w.set_i64("dodont.train.epoch", epoch);
    w.set_i64("dodont.train.seed", static_cast<int64_t>(c_.seed));
    checkpoint::add_runner_metadata(w, envs::host_layout(env_.model()), d_);
    std::string error;
    if (!nn::write_sequential(w, "policy", deploy_policy(), &error) ||
        !nn::write_sequential(w, "phi", deploy_phi(), &error)) {
      fail(error);
    }
    if (norm_.active()) {
      w.set_array_f32("dodont.train.obs_scale", norm_.scale);
      w.set_array_f32("dodont.train.obs_shift", norm_.shift);
    }
    sac::Sac& sac = metra_.sac;
    checkpoint::add_sac_state(w, sac);
    checkpoint::add_adam(w, "train/phi/", "dodont.train.adam.phi", *metra_.phi_opt);
    checkpoint::add_adam(w, "train/dual/", "dodont.train.adam.dual", *metra_.dual_opt);
    checkpoint::write_file(o_.out_dir + "/checkpoint.dodont", w);
    checkpoint::drop_older_replay(o_.out_dir, replay, &previous_replay_);
    write_calibration();
  }

  // Rows spread evenly over the buffer: concat(obs, z) for `policy`, obs for `phi`, and
  // concat(s, s') for a state `safety` scorer distilled for this robot (it scores the same
  // transitions on the host); then as many rows from deterministic rollouts of this policy
  // (calibration_rollouts trajectories, the evaluation's skills first), so the exporter also
  // calibrates on the states the trained skills reach.
  void write_calibration() {
    const int64_t n = std::min<int64_t>(c_.calibration_rows, buffer_.size());
    if (n == 0) return;
    CalibrationRows rows;
    rows.obs_dim = obs_dim_;
    rows.skill_dim = d_;
    rows.rows = n;
    rows.policy.reserve(static_cast<size_t>(n * (obs_dim_ + d_)));
    rows.phi.reserve(static_cast<size_t>(n * obs_dim_));
    rows.safety.reserve(static_cast<size_t>(n * 2 * obs_dim_));
    for (int64_t r = 0; r < n; ++r) {
      const Index i = static_cast<Index>(r * buffer_.size() / n);
      for (int k = 0; k < obs_dim_; ++k) {
        rows.policy.push_back(buffer_.obs(k, i));
        rows.phi.push_back(buffer_.obs(k, i));
      }
      for (int k = 0; k < d_; ++k) rows.policy.push_back(buffer_.skill(k, i));
      for (int k = 0; k < obs_dim_; ++k) rows.safety.push_back(buffer_.obs(k, i));
      for (int k = 0; k < obs_dim_; ++k) rows.safety.push_back(buffer_.next_obs(k, i));
    }
    if (c_.calibration_rollouts > 0) {
      nn::Sequential policy = deploy_policy();
      rows.append(rollout_calibration(c_.robot, policy, d_, c_.calibration_rollouts, c_.seed,
                                      c_.calibration_rows));
    }
    write_calibration_file(o_.out_dir + "/calibration.dodont", rows, "dodont-train skills");
  }

  int64_t restore() {
    const std::string path = o_.out_dir + "/checkpoint.dodont";
    if (!fs::exists(path)) fail(path + ": no checkpoint to resume from");
    checkpoint::LoadedFile ck;
    checkpoint::load_file(path, &ck);
    const Model& m = ck.model;
    const std::string env = checkpoint::meta_string(m, "dodont.train.env");
    if (env != envs::robot_spec(c_.robot).name)
      fail(path + ": trained on " + env + ", not " + envs::robot_spec(c_.robot).name);
    uint32_t d = 0;
    if (!model_meta_u32(m, "dodont.train.skill_dim", &d) || static_cast<int>(d) != d_) {
      fail(path + ": skill dimension " + std::to_string(d) + " differs from " + std::to_string(d_));
    }
    try {
      sac::Sac& sac = metra_.sac;
      checkpoint::read_sac_state(m, sac);
      checkpoint::read_adam(m, "train/phi/", "dodont.train.adam.phi", *metra_.phi_opt);
      checkpoint::read_adam(m, "train/dual/", "dodont.train.adam.dual", *metra_.dual_opt);
    } catch (const std::runtime_error& e) {
      fail(path + ": " + e.what());
    }
    // The normaliser the networks were trained behind (none in checkpoints without it).
    std::vector<double> scale, shift;
    std::string error;
    if (metadata::read_numbers(m, "dodont.train.obs_scale", &scale, &error) &&
        metadata::read_numbers(m, "dodont.train.obs_shift", &shift, &error) &&
        scale.size() == static_cast<size_t>(obs_dim_) && shift.size() == scale.size()) {
      norm_.scale.assign(scale.begin(), scale.end());
      norm_.shift.assign(shift.begin(), shift.end());
    } else if (!error.empty() || !scale.empty()) {
      fail(path + ": bad observation normaliser" + (error.empty() ? "" : ": " + error));
    }
    const int64_t epoch = checkpoint::meta_i64(m, "dodont.train.epoch");
    const std::string replay = checkpoint::meta_string(m, "dodont.train.replay_file");
    checkpoint::read_replay_file(o_.out_dir + "/" + replay, "dodont.train.epoch", epoch, &buffer_);
    previous_replay_ = replay;
    if (!o_.quiet)
      std::fprintf(stderr, "resuming after epoch %lld (%lld transitions)\n",
                   static_cast<long long>(epoch), static_cast<long long>(buffer_.size()));
    return epoch;
  }

  SkillsConfig c_;
  RunOptions o_;
  envs::Env env_;
  int obs_dim_, act_dim_, d_;
  metra::Metra metra_;
  metra::ReplayBuffer buffer_;
  std::unique_ptr<TransitionScorer> scorer_;
  ObsNormalizer norm_;  // empty: off
  metra::Minibatch batch_;
  nn::Matrix reward_, ep_obs_, ep_next_, ep_act_, pairs_, scores_, policy_in_, action_;
  std::string previous_replay_;
};

}  // namespace

void run_skills(const SkillsConfig& config, const RunOptions& options) {
  if (config.metra.skill_dim > 64) fail("skill_dim: at most 64");
  if (config.metra.min_buffer_size < config.metra.batch_size) {
    fail("min_buffer_size must be at least batch_size");
  }
  nn::set_num_threads(config.threads);
  Job job(config, options);
  job.run();
}

}  // namespace dodont::dodont
