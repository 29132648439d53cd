// Onboard skill runner: one control step from raw MIT feedback to raw MIT command fields, all in
// integers: observation mapping, skill selection (fixed, goal via phi, controller), policy, safety
// score of the last transition, safety monitor (fallback skill or damping) and command limits.
//
// Configure time (doubles allowed): reads the model's metadata (DESIGN.md, "Runner metadata")
// and input/output quantisation, the profile's ranges and limits, and builds one integer affine
// map per observation element and per command field. Step time: integers only, no allocation.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dodont/runtime.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"
#include "runner/affine.h"
#include "runner/safety_monitor.h"
#include "runner/servo_model.h"

namespace dodont::runner {

inline constexpr int kMaxObs = 256;   // observation elements
inline constexpr int kMaxSkill = 64;  // skill dimension
inline constexpr int kMaxOut = 256;   // elements of any graph output the runner reads
inline constexpr int kDecisionCapacity = 64;
// The largest arena a model may ask of this host (the trained policies need kilobytes): a file
// asking for gigabytes is refused at configure time instead of allocated.
inline constexpr uint64_t kMaxArenaBytes = uint64_t{64} << 20;
inline constexpr int kMaxGoal =
    16;  // goal values a controller graph may take after the observation

enum class SkillMode : uint8_t { kFixed, kGoal, kController };

struct RunnerOptions {
  SkillMode mode = SkillMode::kFixed;
  std::vector<double>
      skill;                 // kFixed: the skill z (real units); empty with skill_name empty: zeros
  std::string skill_name;    // kFixed: a named skill from runner.skill_names
  std::vector<double> goal;  // kGoal: goal values for runner.goal_indices; kController: the goal
                             // a goal-conditioned controller (input obs ++ goal) steers to
  KernelChoice kernels = KernelChoice::kAuto;
};

enum class Decision : uint8_t { kTrip, kRecover };

// One safety-monitor decision (the app logs them).
struct DecisionRecord {
  uint64_t step = 0;
  Decision what = Decision::kTrip;
  int32_t mean_q = 0;  // windowed mean score, score units
};

struct StepCounters {
  uint64_t steps = 0;
  uint64_t fallback_steps = 0;  // steps run with the fallback skill or damping
  uint64_t clamped = 0;         // command fields the limits changed
  uint64_t goal_reached = 0;    // goal steps with phi(g) == phi(s): previous z kept
  uint64_t body_missing = 0;    // steps without a body-state sample although the policy needs one
};

// Observation source of one element: a motor's reply field, a field of the body-state node, or
// the activation of a host-side servo (servo action mode).
enum class Field : uint8_t { kQ, kQd, kTau, kBody, kAct };

// What a policy action commands (runner.action_mode): a position target with the profile's
// gains, a feed-forward torque with kp = kd = 0, or the ctrl of a host-side position servo
// (servo_model.h) whose torques are recomputed every bridge period.
enum class ActionMode : uint8_t { kPosition, kTorque, kServo };

class Runner {
 public:
  // Loads nothing itself: `model` must stay valid (and its file bytes) while the runner is used.
  // On failure *error is one line ("observation: policy.input0 has 24 elements, the layout
  // gives 12 (...)").
  bool configure(const Model& model, const profile::RobotProfile& profile,
                 const RunnerOptions& options, std::string* error);

  // One control step. feedback[i]: the latest accepted reply of motor i (profile order); body:
  // the raw fields of the latest accepted body-state sample (profile body_state field order), or
  // null when there is none. Writes one command per motor to out[i]; without a body sample that
  // the observation needs, damping (counted in body_missing). Integer only; allocates nothing.
  void step(const mit::ReplyRaw* feedback, const int16_t* body, mit::CommandRaw* out);
  void step(const mit::ReplyRaw* feedback, mit::CommandRaw* out) { step(feedback, nullptr, out); }
  // Servo action mode: one bridge period between two steps. The servo torques from the latest
  // feedback and the last decision; damping while the monitor's fallback is damping. A step()
  // computes its own period's commands, so the loop calls this on the other ticks only.
  void servo_tick(const mit::ReplyRaw* feedback, mit::CommandRaw* out);
  bool has_servo() const { return action_mode_ == ActionMode::kServo; }
  // True when some observation element comes from the body-state node.
  bool needs_body() const { return body_n_ > 0; }

  // Damping command for motor i from its feedback (kp 0, kd damping_kd, v 0, t 0).
  mit::CommandRaw damping(int i, const mit::ReplyRaw& feedback) const;

  int64_t period_ns() const { return period_ns_; }
  int obs_size() const { return obs_n_; }
  int skill_dim() const { return skill_n_; }
  ActionMode action_mode() const { return action_mode_; }
  bool has_safety() const { return safety_g_ != format::kNone; }
  MonitorMode mode() const { return monitor_.mode(); }
  const SafetyMonitor& monitor() const { return monitor_; }
  const StepCounters& counters() const { return counters_; }
  // Last step's values (tests and logs).
  const int16_t* observation() const { return obs_.data(); }
  const int16_t* skill() const { return z_.data(); }
  const int16_t* action() const { return action_.data(); }
  int32_t last_score() const { return score_; }
  // Score threshold in real units, and a description of the configuration for the start log.
  std::string describe() const;
  // Oldest unread decision; false when none.
  bool pop_decision(DecisionRecord* out);

 private:
  struct Input {  // one s16 graph input the observation feeds
    uint32_t graph = format::kNone;
    uint32_t index = 0;
    std::array<AffineMap, kMaxObs> map{};
  };
  bool bind_obs(uint32_t graph, uint32_t input, Input* in, std::string* error);
  bool configure_actions(const std::vector<std::string>& action_joints,
                         const std::vector<double>& scale, const std::vector<double>& zps,
                         std::string* error);
  void map_obs(const mit::ReplyRaw* fb, const int16_t* body, const int32_t* act, const Input& in,
               int16_t* out) const;
  void run_policy(const int16_t* z);
  void select_goal_skill();
  void select_controller_skill();
  void push_decision(Decision d);
  // Torque-mode command of motor i: hold_ with t and the measured p inside the limits.
  mit::CommandRaw torque_command(int i, const mit::ReplyRaw& feedback, uint16_t t) const;
  // Servo mode: one bridge period's torque commands from the servos, clamps counted.
  void servo_commands(const mit::ReplyRaw* feedback, mit::CommandRaw* out);

  const Model* model_ = nullptr;
  const profile::RobotProfile* profile_ = nullptr;
  std::vector<uint64_t> arena_storage_;  // 64-byte aligned arena inside, allocated at configure
  State state_{};
  int64_t period_ns_ = 0;

  // observation layout
  int obs_n_ = 0;
  std::array<int8_t, kMaxObs> obs_motor_{};
  std::array<Field, kMaxObs> obs_field_{};
  std::array<int8_t, kMaxObs> obs_body_{};   // kBody: index into the profile's body fields
  std::array<int8_t, kMaxObs> obs_servo_{};  // kAct: index of the servo
  int body_n_ = 0;                           // elements sourced from the body state
  // kBody: the range a graph input with one scale per element needs of the field (0: none yet);
  // a graph input with one scale for all its elements checks against this instead (bind_obs)
  std::array<double, kMaxObs> body_need_{};

  uint32_t policy_g_ = format::kNone, safety_g_ = format::kNone;
  uint32_t phi_g_ = format::kNone, controller_g_ = format::kNone;
  bool policy_concat_ = false;  // policy has one input: obs then z
  Input policy_obs_, safety_s_, safety_s2_, phi_s_, controller_s_;
  bool safety_concat_ = false;  // safety has one input: s then s'

  // skills
  SkillMode mode_ = SkillMode::kFixed;
  int skill_n_ = 0;
  std::array<int16_t, kMaxSkill> z_{}, z_fixed_{}, z_fallback_{};
  bool fallback_damp_ = true;
  // goal: phi on the goal observation, normalise in integers
  std::array<int, kMaxObs> goal_index_{};
  std::array<int16_t, kMaxObs> goal_q_{};  // goal values in phi.input0 units
  int goal_n_ = 0;
  int phi_n_ = 0;
  std::array<int32_t, kMaxSkill> phi_weight_{};  // phi output scale / max scale * 2^10
  std::array<int64_t, kMaxSkill> z_recip_{};     // 2^8 / policy z scale
  std::array<int32_t, kMaxSkill> z_zp_{};
  // controller output -> policy z
  std::array<AffineMap, kMaxSkill> controller_map_{};
  int controller_interval_ = 50;
  int controller_goal_n_ = 0;                          // goal values after the observation
  std::array<int16_t, kMaxGoal> controller_goal_q_{};  // in controller.input0 units

  // commands
  ActionMode action_mode_ = ActionMode::kPosition;
  int action_n_ = 0;
  std::array<int8_t, profile::kMaxMotors> action_motor_{};  // action element -> motor
  // action -> the commanded field (position: p, torque: t), clamped to the limiter's codes
  std::array<AffineMap, profile::kMaxMotors> action_map_{};
  // the other fields (position: v, kp, kd, t; torque: v, kp = kd = 0), limited
  std::array<mit::CommandRaw, profile::kMaxMotors> hold_{};
  std::array<mit::CommandRaw, profile::kMaxMotors> damp_{};
  std::array<uint16_t, profile::kMaxMotors> p_lo_{}, p_hi_{};  // limiter bounds, raw
  int32_t action_zp_ = 0;

  // safety
  SafetyMonitor monitor_;
  int32_t score_ = 0;
  bool have_prev_ = false;
  std::array<mit::ReplyRaw, profile::kMaxMotors> prev_{};
  std::array<int16_t, body_state::kMaxFields> prev_body_{};
  std::array<int32_t, kMaxServos> prev_act_{};
  ServoModel servo_;
  std::array<uint16_t, profile::kMaxMotors> servo_t_{};  // the servos' torque codes, this tick
  bool servo_damp_ = false;  // the last step damped (fallback damp, no body state)
  double score_scale_ = 0, score_zp_ = 0, trip_real_ = 0, recover_real_ = 0;

  std::array<int16_t, kMaxObs> obs_{};
  std::array<int16_t, kMaxOut> action_{};
  StepCounters counters_;
  std::array<DecisionRecord, kDecisionCapacity> decisions_{};
  int decision_head_ = 0, decision_count_ = 0;
};

// Reads a whole model file into 8-byte aligned storage and loads it (checksum verified).
bool load_model_file(const std::string& path, std::vector<uint64_t>* storage, Model* model,
                     std::string* error);

}  // namespace dodont::runner
