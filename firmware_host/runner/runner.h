// Onboard skill runner: one control step from raw MIT feedback to raw MIT command fields, all in
// integers, as a pipeline of stages each configured once and run without allocation:
//   observation map (observation_map.h)  feedback, body state, servo act -> s16 graph inputs
//   safety stage    (safety_stage.h)     score of the last transition (s, s'), monitor, decisions
//   skill source    (skill_source.h)     fixed z, goal via phi, or the controller every K steps
//   policy          (here)               observation and z -> action codes
//   action map      (action_map.h)       actions -> limited position / torque / servo commands
//
// Configure time (doubles allowed): reads the model's metadata (DESIGN.md, "Runner metadata")
// and input/output quantisation, the profile's ranges and limits, and configures the stages.
// Step time: integers only, no allocation.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dodont/file_io.h"
#include "dodont/runtime.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"
#include "runner/action_map.h"
#include "runner/affine.h"
#include "runner/observation_map.h"
#include "runner/safety_monitor.h"
#include "runner/safety_stage.h"
#include "runner/servo_model.h"
#include "runner/skill_source.h"

namespace dodont::runner {

// kMaxObs (observation_map.h), kMaxSkill and kMaxGoal (skill_source.h), kDecisionCapacity
// (safety_stage.h) come with the stages.
inline constexpr int kMaxOut = 256;  // elements of any graph output the runner reads
// The largest arena a model may ask of this host (the trained policies need kilobytes): a file
// asking for gigabytes is refused at configure time instead of allocated.
inline constexpr uint64_t kMaxArenaBytes = uint64_t{64} << 20;

// What dodont-run asks of the runner: the skill (SkillOptions, skill_source.h: mode, skill,
// skill_name, goal) and the runtime's kernel set.
struct RunnerOptions : SkillOptions {
  KernelChoice kernels = KernelChoice::kAuto;
  // A camera feeds step(): the safety score comes from the 'instruction' graph on its frames
  // (pixel_input.h). A model with an 'instruction' graph and no 'safety' graph needs one.
  bool camera = false;
};

struct StepCounters {
  uint64_t steps = 0;
  uint64_t fallback_steps = 0;  // steps run with the fallback skill or damping
  uint64_t clamped = 0;         // command fields the limits changed
  uint64_t goal_reached = 0;    // goal steps with phi(g) == phi(s): previous z kept
  uint64_t body_missing = 0;    // steps without a body-state sample although the policy needs one
};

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
  // With a camera (RunnerOptions::camera), frame is what the camera path delivered at this step
  // (null counts as a stale frame: the safety monitor's fallback).
  void step(const mit::ReplyRaw* feedback, const int16_t* body, const FrameInput* frame,
            mit::CommandRaw* out);
  void step(const mit::ReplyRaw* feedback, const int16_t* body, mit::CommandRaw* out) {
    step(feedback, body, nullptr, out);
  }
  void step(const mit::ReplyRaw* feedback, mit::CommandRaw* out) { step(feedback, nullptr, out); }
  // Servo action mode: one bridge period between two steps. The servo torques from the latest
  // feedback and the last decision; damping while the monitor's fallback is damping. A step()
  // computes its own period's commands, so the loop calls this on the other ticks only.
  void servo_tick(const mit::ReplyRaw* feedback, mit::CommandRaw* out);
  bool has_servo() const { return actions_.mode() == ActionMode::kServo; }
  // True when some observation element comes from the body-state node.
  bool needs_body() const { return obs_map_.body_count() > 0; }

  // Damping command for motor i from its feedback (kp 0, kd damping_kd, v 0, t 0).
  mit::CommandRaw damping(int i, const mit::ReplyRaw& feedback) const {
    return actions_.damping(i, feedback);
  }

  int64_t period_ns() const { return period_ns_; }
  int obs_size() const { return obs_map_.size(); }
  int skill_dim() const { return skills_.size(); }
  ActionMode action_mode() const { return actions_.mode(); }
  bool has_safety() const { return safety_.enabled(); }
  // The safety score comes from camera frames (the 'instruction' graph).
  bool needs_frames() const { return safety_.pixels(); }
  // Frame size the instruction graph takes (RGB24), valid when needs_frames().
  int frame_width() const { return safety_.pixel_input().width(); }
  int frame_height() const { return safety_.pixel_input().height(); }
  uint64_t stale_frame_steps() const { return safety_.stale_steps(); }
  int64_t frame_max_age_ns() const { return safety_.frame_max_age_ns(); }
  MonitorMode mode() const { return safety_.monitor().mode(); }
  const SafetyMonitor& monitor() const { return safety_.monitor(); }
  const StepCounters& counters() const { return counters_; }
  // Last step's values (tests and logs).
  const int16_t* observation() const { return obs_.data(); }
  const int16_t* skill() const { return skills_.z(); }
  const int16_t* action() const { return action_.data(); }
  int32_t last_score() const { return safety_.score(); }
  // Score threshold in real units, and a description of the configuration for the start log.
  std::string describe() const;
  // Oldest unread decision; false when none.
  bool pop_decision(DecisionRecord* out) { return safety_.pop_decision(out); }

 private:
  // The graphs (deployable, s16 inputs, s16/s8 outputs of at most kMaxOut) and the arena.
  bool configure_graphs(KernelChoice kernels, bool camera, std::string* error);
  // The policy's inputs: the observation (bound to the map) and the skill input's quantisation.
  bool configure_policy(SkillInput* z, std::string* error);
  void run_policy(const int16_t* z);

  const Model* model_ = nullptr;
  const profile::RobotProfile* profile_ = nullptr;
  std::vector<uint64_t> arena_storage_;  // 64-byte aligned arena inside, allocated at configure
  State state_{};
  int64_t period_ns_ = 0;
  uint32_t policy_g_ = format::kNone, safety_g_ = format::kNone;
  uint32_t phi_g_ = format::kNone, controller_g_ = format::kNone;
  uint32_t instruction_g_ = format::kNone;

  // the stages, in step order
  ObservationMap obs_map_;
  SafetyStage safety_;
  SkillSource skills_;
  ActionMap actions_;

  // the policy: observation, then z (one input obs ++ z, or two)
  bool policy_concat_ = false;
  ObsInput policy_obs_;
  std::array<int16_t, kMaxObs> obs_{};
  std::array<int16_t, kMaxOut> action_{};
  StepCounters counters_;
};

// Reads a whole model file into 64-byte aligned storage (read_file_aligned, dodont/file_io.h) and
// loads it (checksum verified); a path that is not a regular file or is empty is refused.
bool load_model_file(const std::string& path, FileStorage* storage, Model* model,
                     std::string* error);

}  // namespace dodont::runner
