// Skill source: the fixed skill and the named skills, the goal via phi with its integer
// normalisation, and the controller every K steps.
#include "runner/skill_source.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "dodont/metadata.h"

namespace dodont::runner {
namespace {

uint64_t isqrt64(uint64_t x) {
  uint64_t r = 0, bit = uint64_t{1} << 62;
  while (bit > x) bit >>= 2;
  while (bit != 0) {
    if (x >= r + bit) {
      x -= r + bit;
      r = (r >> 1) + bit;
    } else {
      r >>= 1;
    }
    bit >>= 2;
  }
  return r;
}

// num / den rounded half away from zero; den > 0.
int64_t round_div(int64_t num, int64_t den) {
  return num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
}

// runner.skill_names (n strings) and runner.skills (n x D reals, row-major).
bool read_named_skills(const Model& model, int skill_n, NamedSkills* named, std::string* error) {
  named->names.clear();
  named->table.clear();
  named->dim = skill_n;
  if (!metadata::read_strings(model, runner_keys::kSkillNames.name, &named->names, error) &&
      !error->empty()) {
    return false;
  }
  if (named->names.empty()) return true;
  if (!metadata::read_numbers(model, runner_keys::kSkills.name, &named->table, error) ||
      named->table.size() != named->names.size() * static_cast<size_t>(skill_n)) {
    if (error->empty()) {
      *error = std::string(runner_keys::kSkills.name) + " must hold " +
               std::to_string(named->names.size()) + " x " + std::to_string(skill_n) +
               " values for " + runner_keys::kSkillNames.name;
    }
    return false;
  }
  for (double v : named->table) {
    if (!std::isfinite(v)) {
      *error = std::string(runner_keys::kSkills.name) + " has a non-finite value";
      return false;
    }
  }
  return true;
}

}  // namespace

void SkillInput::quantize(const std::vector<double>& z, int16_t* out) const {
  for (int k = 0; k < n; ++k) {
    const auto ks = static_cast<size_t>(k);
    out[k] = quantize_s16(z[ks], q.scale[ks], q.zero_point[ks]);
  }
}

bool NamedSkills::find(const std::string& name, std::vector<double>* z) const {
  const auto d = static_cast<size_t>(dim);
  for (size_t r = 0; r < names.size(); ++r) {
    if (names[r] == name) {
      z->assign(table.begin() + static_cast<std::ptrdiff_t>(r * d),
                table.begin() + static_cast<std::ptrdiff_t>((r + 1) * d));
      return true;
    }
  }
  return false;
}

// ---- fixed skill ----

bool SkillSource::configure(const Model& model, const SkillInput& z, const SkillOptions& options,
                            NamedSkills* named, std::string* error) {
  error->clear();
  n_ = z.n;
  for (int k = 0; k < n_; ++k) {
    const int64_t recip = std::llround(256.0 / z.q.scale[static_cast<size_t>(k)]);
    if (recip < 1 || recip > (int64_t{1} << 32)) {
      *error = "policy skill input scale out of range";
      return false;
    }
  }
  if (!read_named_skills(model, n_, named, error)) return false;
  for (double v : options.goal) {
    if (!std::isfinite(v)) {
      *error = "--goal has a non-finite value";
      return false;
    }
  }
  mode_ = options.mode;
  std::vector<double> zr(static_cast<size_t>(n_), 0.0);
  if (mode_ == SkillMode::kFixed) {
    if (!options.skill_name.empty()) {
      if (!named->find(options.skill_name, &zr)) {
        std::string list;
        for (const auto& n : named->names) list += (list.empty() ? "" : ", ") + n;
        *error = "--skill " + options.skill_name +
                 ": the model names no such skill (has: " + (list.empty() ? "none" : list) + ")";
        return false;
      }
    } else if (!options.skill.empty()) {
      if (options.skill.size() != static_cast<size_t>(n_)) {
        *error = "--skill has " + std::to_string(options.skill.size()) +
                 " values, the policy's skill dimension is " + std::to_string(n_);
        return false;
      }
      zr = options.skill;
      for (double v : zr) {
        if (!std::isfinite(v)) {
          *error = "--skill has a non-finite value";
          return false;
        }
      }
    }
  }
  z.quantize(zr, z_fixed_.data());
  z_ = z_fixed_;
  return true;
}

bool SkillSource::configure_mode(const Model& model, ObservationMap& obs, uint32_t phi_graph,
                                 uint32_t controller_graph, const SkillInput& z,
                                 const SkillOptions& options, std::string* error) {
  error->clear();
  if (mode_ == SkillMode::kGoal)
    return goal_.configure(model, obs, phi_graph, z, options.goal, error);
  if (mode_ == SkillMode::kController) {
    return controller_.configure(model, obs, controller_graph, z, options.goal, error);
  }
  return true;
}

bool SkillSource::select(const Model& m, State& s, const ObservationMap& obs, const ObsSample& x,
                         uint64_t step) {
  if (mode_ == SkillMode::kGoal) return goal_.select(m, s, obs, x, z_.data());
  if (mode_ == SkillMode::kController) {
    if (controller_.due(step)) controller_.select(m, s, obs, x, z_.data());
    return true;
  }
  z_ = z_fixed_;
  return true;
}

// ---- goal via phi ----

bool GoalSkill::configure(const Model& model, ObservationMap& obs, uint32_t phi_graph,
                          const SkillInput& z, const std::vector<double>& goal,
                          std::string* error) {
  auto fail = [&](const std::string& msg) {
    *error = msg;
    return false;
  };
  const int obs_n = obs.size();
  if (phi_graph == format::kNone) return fail("--goal needs a 'phi' graph in the model");
  const GraphView fg = model_graph(model, phi_graph);
  if (fg.input_count != 1 ||
      model_value(model, fg.inputs[0]).elements != static_cast<uint64_t>(obs_n)) {
    return fail("phi graph must take one input of " + std::to_string(obs_n) +
                " elements (the observation)");
  }
  const uint64_t pn = model_value(model, fg.outputs[0]).elements;
  if (pn != static_cast<uint64_t>(z.n)) {
    return fail("phi.output0 has " + std::to_string(pn) + " elements, the skill dimension is " +
                std::to_string(z.n));
  }
  graph_ = phi_graph;
  skill_n_ = static_cast<int>(pn);
  if (!obs.bind(model, phi_graph, 0, 0, &in_, error)) return false;
  Quant in_q, out_q;
  if (!get_quant(model, "phi", "input", 0, static_cast<uint64_t>(obs_n), &in_q, error))
    return false;
  if (!get_quant(model, "phi", "output", 0, pn, &out_q, error)) return false;
  const double smax = *std::max_element(out_q.scale.begin(), out_q.scale.end());
  for (int k = 0; k < skill_n_; ++k) {
    const auto ks = static_cast<size_t>(k);
    phi_weight_[ks] = static_cast<int32_t>(std::lround(out_q.scale[ks] / smax * 1024.0));
    z_recip_[ks] = std::llround(256.0 / z.q.scale[ks]);
    z_zp_[ks] = static_cast<int32_t>(z.q.zero_point[ks]);
  }
  std::vector<double> idx = {0, 1};
  metadata::read_numbers(model, runner_keys::kGoalIndices.name, &idx, error);
  if (!error->empty()) return false;
  if (idx.size() > goal_index_.size()) {  // the goal's arrays hold one entry per observation
    return fail(std::string(runner_keys::kGoalIndices.name) + " has " + std::to_string(idx.size()) +
                " entries, more than " + std::to_string(goal_index_.size()) +
                " (the most observation elements)");
  }
  if (goal.size() != idx.size()) {
    return fail("--goal has " + std::to_string(goal.size()) + std::string(" values, the model's ") +
                runner_keys::kGoalIndices.name + " " + std::to_string(idx.size()));
  }
  goal_n_ = static_cast<int>(idx.size());
  for (int k = 0; k < goal_n_; ++k) {
    const auto ks = static_cast<size_t>(k);
    const double ix = idx[ks];
    if (!(ix >= 0 && ix < obs_n) || ix != std::floor(ix)) {  // NaN fails both comparisons
      return fail(std::string(runner_keys::kGoalIndices.name) + "[" + std::to_string(k) +
                  "] is not an index into the observation");
    }
    goal_index_[ks] = static_cast<int>(ix);
    const size_t e = static_cast<size_t>(ix);
    goal_q_[ks] = quantize_s16(goal[ks], in_q.scale[e], in_q.zero_point[e]);
  }
  return true;
}

bool GoalSkill::select(const Model& m, State& s, const ObservationMap& obs, const ObsSample& x,
                       int16_t* z) const {
  // phi(s), then phi(g): the same observation with the goal values at runner.goal_indices
  std::array<int32_t, kMaxSkill> phi_s{};
  obs.write(m, s, x, in_);
  graph_run(m, s, graph_);
  for (int k = 0; k < skill_n_; ++k) phi_s[k] = read_output(m, s, graph_, static_cast<uint32_t>(k));
  int16_t* in = obs.write(m, s, x, in_);
  for (int k = 0; k < goal_n_; ++k) in[goal_index_[k]] = goal_q_[k];
  graph_run(m, s, graph_);
  // z = normalise(phi(g) - phi(s)) with the output scales folded in as weights
  std::array<int64_t, kMaxSkill> e{};
  uint64_t norm2 = 0;
  for (int k = 0; k < skill_n_; ++k) {
    e[k] = int64_t{read_output(m, s, graph_, static_cast<uint32_t>(k)) - phi_s[k]} * phi_weight_[k];
    norm2 += static_cast<uint64_t>(e[k] * e[k]);
  }
  const int64_t norm = static_cast<int64_t>(isqrt64(norm2));
  if (norm == 0) return false;
  for (int k = 0; k < skill_n_; ++k) {
    z[k] = sat16(round_div(e[k] * z_recip_[k], norm * 256) + z_zp_[k]);
  }
  return true;
}

// ---- controller every K steps ----

bool ControllerSkill::configure(const Model& model, ObservationMap& obs, uint32_t controller_graph,
                                const SkillInput& z, const std::vector<double>& goal,
                                std::string* error) {
  auto fail = [&](const std::string& msg) {
    *error = msg;
    return false;
  };
  obs_n_ = obs.size();
  skill_n_ = z.n;
  if (controller_graph == format::kNone)
    return fail("--controller needs a 'controller' graph in the model");
  const GraphView cg = model_graph(model, controller_graph);
  const uint64_t cin = cg.input_count == 1 ? model_value(model, cg.inputs[0]).elements : 0;
  if (cg.input_count != 1 || cin < static_cast<uint64_t>(obs_n_) ||
      cin > static_cast<uint64_t>(obs_n_ + kMaxGoal) ||
      model_value(model, cg.outputs[0]).elements != static_cast<uint64_t>(skill_n_)) {
    return fail("controller graph must map the observation (" + std::to_string(obs_n_) +
                "), then up to " + std::to_string(kMaxGoal) + " goal values, to a skill (" +
                std::to_string(skill_n_) + ")");
  }
  graph_ = controller_graph;
  // A goal-conditioned controller (the trainer's: input obs ++ goal) steers to --goal.
  goal_n_ = static_cast<int>(cin) - obs_n_;
  if (goal.size() != static_cast<size_t>(goal_n_)) {
    return fail(goal_n_ == 0 ? "this controller takes no goal: --goal does not apply"
                             : "the controller takes a goal of " + std::to_string(goal_n_) +
                                   " values after the observation: pass --goal with " +
                                   std::to_string(goal_n_) + " values");
  }
  if (!obs.bind(model, controller_graph, 0, 0, &in_, error)) return false;
  if (goal_n_ > 0) {
    Quant gq;
    if (!get_quant(model, "controller", "input", 0, cin, &gq, error)) return false;
    for (int k = 0; k < goal_n_; ++k) {
      const size_t e = static_cast<size_t>(obs_n_ + k);
      goal_q_[static_cast<size_t>(k)] =
          quantize_s16(goal[static_cast<size_t>(k)], gq.scale[e], gq.zero_point[e]);
    }
  }
  Quant cq;
  if (!get_quant(model, "controller", "output", 0, static_cast<uint64_t>(skill_n_), &cq, error))
    return false;
  for (int k = 0; k < skill_n_; ++k) {
    const auto ks = static_cast<size_t>(k);
    const double a = cq.scale[ks] / z.q.scale[ks];
    const double b = z.q.zero_point[ks] - cq.zero_point[ks] * a;
    if (!make_affine(a, b, INT16_MIN, INT16_MAX, &map_[ks]))
      return fail("controller output scale gives no integer map");
  }
  int64_t k_int = 50;
  metadata::read_int(model, runner_keys::kControllerInterval.name, &k_int, error);
  if (!error->empty()) return false;
  if (!runner_keys::kControllerInterval.in_range(k_int))
    return fail(std::string(runner_keys::kControllerInterval.name) + " must be 1..100000");
  interval_ = static_cast<int>(k_int);
  return true;
}

void ControllerSkill::select(const Model& m, State& s, const ObservationMap& obs,
                             const ObsSample& x, int16_t* z) const {
  int16_t* in = obs.write(m, s, x, in_);
  for (int k = 0; k < goal_n_; ++k) in[obs_n_ + k] = goal_q_[k];
  graph_run(m, s, graph_);
  for (int k = 0; k < skill_n_; ++k) {
    z[k] = static_cast<int16_t>(map_[k].apply(read_output(m, s, graph_, static_cast<uint32_t>(k))));
  }
}

}  // namespace dodont::runner
