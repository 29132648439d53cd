// Skill source: the skill z the policy is given each step, from one of three sources: a fixed z
// (--skill, a named skill, or zeros), a goal via phi (z = normalise(phi(g) - phi(s)) every step,
// in integers), or the model's controller graph (observation, then optional goal values -> z,
// every K steps).
//
// Configure time (doubles allowed): the policy's skill input quantisation, the named skills
// (runner.skill_names / runner.skills), the goal's and controller's graphs and maps. Step time:
// select() is integers only and allocates nothing.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dodont/runtime.h"
#include "runner/affine.h"
#include "runner/graph_io.h"
#include "runner/observation_map.h"

namespace dodont::runner {

inline constexpr int kMaxSkill = 64;  // skill dimension
// Goal values a controller graph may take after the observation.
inline constexpr int kMaxGoal = 16;

enum class SkillMode : uint8_t { kFixed, kGoal, kController };

// What the operator asks of the skill source (dodont-run's --skill, --goal, --controller).
struct SkillOptions {
  SkillMode mode = SkillMode::kFixed;
  // kFixed: the skill z (real units); empty with skill_name empty: zeros.
  std::vector<double> skill;
  // kFixed: a named skill from runner.skill_names.
  std::string skill_name;
  // kGoal: goal values for runner.goal_indices; kController: the goal a goal-conditioned
  // controller (input obs ++ goal) steers to.
  std::vector<double> goal;
};

// The policy's skill input: D elements and their quantisation (configure time only).
struct SkillInput {
  int n = 0;
  Quant q;
  // z (n reals) as the input's codes.
  void quantize(const std::vector<double>& z, int16_t* out) const;
};

// The model's named skills: runner.skill_names (n strings) and runner.skills (n x D reals,
// row-major), configure time only.
struct NamedSkills {
  std::vector<std::string> names;
  std::vector<double> table;
  int dim = 0;
  // The z named `name`; false when the model names no such skill.
  bool find(const std::string& name, std::vector<double>* z) const;
};

// z = normalise(phi(g) - phi(s)): phi of the observation with the goal values written over
// runner.goal_indices, minus phi of the observation, normalised in integers.
class GoalSkill {
 public:
  // phi_graph: the model's 'phi' graph (obs -> D), bound to the observation; goal: --goal's values
  // for runner.goal_indices (default 0, 1), quantised once. z: the policy's skill input.
  bool configure(const Model& model, ObservationMap& obs, uint32_t phi_graph, const SkillInput& z,
                 const std::vector<double>& goal, std::string* error);
  // Writes z (the policy's skill codes); false, with z untouched, when phi(g) == phi(s).
  bool select(const Model& m, State& s, const ObservationMap& obs, const ObsSample& x,
              int16_t* z) const;

 private:
  uint32_t graph_ = format::kNone;
  ObsInput in_;
  int skill_n_ = 0;
  int goal_n_ = 0;
  std::array<int, kMaxObs> goal_index_{};
  std::array<int16_t, kMaxObs> goal_q_{};        // goal values in phi.input0 units
  std::array<int32_t, kMaxSkill> phi_weight_{};  // phi output scale / max scale * 2^10
  std::array<int64_t, kMaxSkill> z_recip_{};     // 2^8 / policy z scale
  std::array<int32_t, kMaxSkill> z_zp_{};
};

// z = controller(observation ++ goal), mapped onto the policy's skill input, every K steps.
class ControllerSkill {
 public:
  // controller_graph: the model's 'controller' graph (obs, then 0..kMaxGoal goal values -> D);
  // goal: --goal's values, one per goal input, quantised once. K: runner.controller_interval.
  bool configure(const Model& model, ObservationMap& obs, uint32_t controller_graph,
                 const SkillInput& z, const std::vector<double>& goal, std::string* error);
  // Whether the controller chooses at `step` (a multiple of K).
  bool due(uint64_t step) const { return step % static_cast<uint64_t>(interval_) == 0; }
  // Writes z (the policy's skill codes) from the controller's output on the sample x.
  void select(const Model& m, State& s, const ObservationMap& obs, const ObsSample& x,
              int16_t* z) const;

 private:
  uint32_t graph_ = format::kNone;
  ObsInput in_;
  int skill_n_ = 0;
  int obs_n_ = 0;
  std::array<AffineMap, kMaxSkill> map_{};  // controller output -> policy z
  int interval_ = 50;                       // K, runner.controller_interval
  int goal_n_ = 0;                          // goal values after the observation
  std::array<int16_t, kMaxGoal> goal_q_{};  // in controller.input0 units
};

class SkillSource {
 public:
  // The skill input and the fixed skill: z's quantisation, the named skills (returned in *named
  // for the safety stage's fallback), --goal's values checked, --skill or its name resolved.
  // On failure *error is one line naming the key or the option.
  bool configure(const Model& model, const SkillInput& z, const SkillOptions& options,
                 NamedSkills* named, std::string* error);
  // The goal or controller source of those modes (nothing in kFixed). Runner::configure calls
  // it after the safety stage, the order dodont-run has always refused a model's keys in.
  bool configure_mode(const Model& model, ObservationMap& obs, uint32_t phi_graph,
                      uint32_t controller_graph, const SkillInput& z, const SkillOptions& options,
                      std::string* error);

  // This step's z from the sample x: the fixed z; goal: every step; controller: on steps that
  // are multiples of K, z held in between. Returns false when the goal source keeps the previous
  // z because phi(g) == phi(s) (the goal is reached). Integers only; allocates nothing.
  bool select(const Model& m, State& s, const ObservationMap& obs, const ObsSample& x,
              uint64_t step);

  SkillMode mode() const { return mode_; }
  int size() const { return n_; }
  const int16_t* z() const { return z_.data(); }  // the last selected z

 private:
  SkillMode mode_ = SkillMode::kFixed;
  int n_ = 0;
  std::array<int16_t, kMaxSkill> z_{}, z_fixed_{};
  GoalSkill goal_;
  ControllerSkill controller_;
};

}  // namespace dodont::runner
