// Calibration rows from deterministic rollouts of a policy (see calibration_rollouts.h).
#include "dodont/calibration_rollouts.h"

#include <algorithm>
#include <stdexcept>

#include "checkpoint/checkpoint_io.h"
#include "envs/env.h"
#include "evaluation/evaluate.h"
#include "metra/metra.h"

namespace dodont::dodont {

void CalibrationRows::append(const CalibrationRows& other) {
  if (other.rows == 0) return;
  if (rows == 0) {
    *this = other;
    return;
  }
  if (other.obs_dim != obs_dim || other.skill_dim != skill_dim) {
    throw std::runtime_error("calibration rows of " + std::to_string(other.obs_dim) + "+" +
                             std::to_string(other.skill_dim) + " elements cannot follow rows of " +
                             std::to_string(obs_dim) + "+" + std::to_string(skill_dim));
  }
  policy.insert(policy.end(), other.policy.begin(), other.policy.end());
  phi.insert(phi.end(), other.phi.begin(), other.phi.end());
  safety.insert(safety.end(), other.safety.begin(), other.safety.end());
  rows += other.rows;
}

CalibrationRows rollout_calibration(envs::Robot robot, nn::Sequential& policy, int skill_dim,
                                    int trajectories, uint64_t seed, int64_t max_rows) {
  envs::Env env(envs::load_robot(robot));
  const int obs_dim = env.obs_dim();
  if (policy.in_features() != obs_dim + skill_dim) {
    throw std::runtime_error("policy takes " + std::to_string(policy.in_features()) +
                             " inputs, the " + envs::robot_spec(robot).name + " needs " +
                             std::to_string(obs_dim + skill_dim));
  }
  CalibrationRows out;
  out.obs_dim = obs_dim;
  out.skill_dim = skill_dim;
  const int64_t steps = int64_t{trajectories} * env.spec().episode_steps;
  if (steps <= 0 || max_rows <= 0) return out;
  const int64_t kept = std::min(max_rows, steps);
  // step s of all of them is kept when it starts a new 1 / kept-th of the whole
  const auto keep = [&](int64_t s) { return s * kept / steps != (s + 1) * kept / steps; };
  nn::Rng rng(seed);  // the evaluation's skill stream (evaluation::evaluate_policy)
  nn::Matrix in(obs_dim + skill_dim, 1);
  std::vector<float> z(static_cast<size_t>(skill_dim)), a(static_cast<size_t>(env.action_dim()));
  std::vector<float> obs(static_cast<size_t>(obs_dim));
  int64_t s = 0;
  for (int i = 0; i < trajectories; ++i) {
    std::span<const float> o = env.reset(evaluation::eval_reset_seed(seed, i));
    metra::sample_skill(rng, z.data(), skill_dim);
    while (!env.done()) {
      std::copy(o.begin(), o.end(), obs.begin());
      for (int k = 0; k < obs_dim; ++k) in(k, 0) = obs[static_cast<size_t>(k)];
      for (int k = 0; k < skill_dim; ++k) in(obs_dim + k, 0) = z[static_cast<size_t>(k)];
      const nn::ConstView y = policy.forward(in);
      for (size_t k = 0; k < a.size(); ++k) a[k] = y(static_cast<nn::Index>(k), 0);
      o = env.step(a);
      if (keep(s++)) {
        out.policy.insert(out.policy.end(), obs.begin(), obs.end());
        out.policy.insert(out.policy.end(), z.begin(), z.end());
        out.phi.insert(out.phi.end(), obs.begin(), obs.end());
        out.safety.insert(out.safety.end(), obs.begin(), obs.end());
        out.safety.insert(out.safety.end(), o.begin(), o.end());
        ++out.rows;
      }
    }
  }
  return out;
}

void write_calibration_file(const std::string& path, const CalibrationRows& c,
                            const std::string& producer) {
  if (c.rows == 0) throw std::runtime_error(path + ": no calibration rows to write");
  ModelWriter w;
  w.set_string("dodont.kind", "calibration");
  w.set_string("dodont.producer", producer);
  const auto rows = static_cast<uint32_t>(c.rows);
  const auto obs = static_cast<uint32_t>(c.obs_dim);
  w.add_tensor("calib/policy/in0", format::DType::kF32,
               {rows, obs + static_cast<uint32_t>(c.skill_dim)}, c.policy.data());
  w.add_tensor("calib/phi/in0", format::DType::kF32, {rows, obs}, c.phi.data());
  w.add_tensor("calib/safety/in0", format::DType::kF32, {rows, 2 * obs}, c.safety.data());
  checkpoint::write_file(path, w);
}

CalibrationRows read_calibration_file(const std::string& path) {
  checkpoint::LoadedFile f;
  checkpoint::load_file(path, &f);
  const Model& m = f.model;
  const char* kind = nullptr;
  uint32_t kind_bytes = 0;
  if (!model_meta_string(m, "dodont.kind", &kind, &kind_bytes) ||
      std::string(kind, kind_bytes) != "calibration") {
    throw std::runtime_error(path + ": not a calibration file (dodont.kind)");
  }
  const auto shape = [&](const char* name, uint32_t* rows, uint32_t* cols) {
    const uint32_t t = model_find_tensor(m, name);
    const TensorView v = t == format::kNone ? TensorView{} : model_tensor(m, t);
    if (t == format::kNone || v.rank != 2 ||
        v.dtype != static_cast<uint32_t>(format::DType::kF32)) {
      throw std::runtime_error(path + ": no f32 [rows, elements] tensor " + name);
    }
    *rows = v.dims[0];
    *cols = v.dims[1];
  };
  uint32_t rp, cp, rf, cf, rs, cs;
  shape("calib/policy/in0", &rp, &cp);
  shape("calib/phi/in0", &rf, &cf);
  shape("calib/safety/in0", &rs, &cs);
  if (rf != rp || rs != rp || cs != 2 * cf || cp < cf) {
    throw std::runtime_error(path + ": its policy, phi and safety rows do not belong together");
  }
  CalibrationRows c;
  c.obs_dim = static_cast<int>(cf);
  c.skill_dim = static_cast<int>(cp - cf);
  c.rows = rp;
  c.policy.resize(uint64_t{rp} * cp);
  c.phi.resize(uint64_t{rf} * cf);
  c.safety.resize(uint64_t{rs} * cs);
  checkpoint::read_tensor(m, "calib/policy/in0", c.policy.data(), c.policy.size());
  checkpoint::read_tensor(m, "calib/phi/in0", c.phi.data(), c.phi.size());
  checkpoint::read_tensor(m, "calib/safety/in0", c.safety.data(), c.safety.size());
  return c;
}

}  // namespace dodont::dodont
