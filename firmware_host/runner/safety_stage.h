// Safety stage: the safety graph's score p(s, s') of the last transition, the SafetyMonitor over
// it (fallback below the threshold, back to normal at or above the recover level), what the
// fallback is (damping or a named skill), and the ring of the monitor's decisions for the log.
//
// Configure time (doubles allowed): the graph's (s, s') inputs bound to the observation, the
// runner.safety_* keys quantised to score units. Step time: update() is integers only and
// allocates nothing.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "dodont/runtime.h"
#include "profile/profile.h"
#include "protocol/body_state/codec.h"
#include "protocol/mit/codec.h"
#include "runner/observation_map.h"
#include "runner/safety_monitor.h"
#include "runner/servo_model.h"
#include "runner/skill_source.h"

namespace dodont::runner {

inline constexpr int kDecisionCapacity = 64;

enum class Decision : uint8_t { kTrip, kRecover };

// One safety-monitor decision (the app logs them).
struct DecisionRecord {
  uint64_t step = 0;
  Decision what = Decision::kTrip;
  int32_t mean_q = 0;  // windowed mean score, score units
};

class SafetyStage {
 public:
  // graph: the model's 'safety' graph, or format::kNone (no score: the monitor never trips).
  // named / z: the named skills and the policy's skill input, for a runner.safety_fallback that
  // names a skill. On failure *error is one line naming the key.
  bool configure(const Model& model, uint32_t graph, ObservationMap& obs, const NamedSkills& named,
                 const SkillInput& z, std::string* error);

  // The score of the transition from the previous update's sample to `now` (none at the first
  // update), then the monitor; a change of mode is queued as a decision of `step`. Keeps `now`
  // for the next update. Integers only; allocates nothing.
  void update(const Model& m, State& s, const ObservationMap& obs, const ObsSample& now,
              uint64_t step);

  bool enabled() const { return graph_ != format::kNone; }
  bool fallback() const { return monitor_.mode() == MonitorMode::kFallback; }
  // The fallback damps (runner.safety_fallback "damp", the default), else runs fallback_skill().
  bool fallback_damps() const { return fallback_damp_; }
  const int16_t* fallback_skill() const { return z_fallback_.data(); }
  const SafetyMonitor& monitor() const { return monitor_; }
  int32_t score() const { return score_; }  // the last update's score, score units
  // runner.safety_threshold and runner.safety_recover, real score units.
  double trip_real() const { return trip_real_; }
  double recover_real() const { return recover_real_; }
  // Oldest unread decision; false when none.
  bool pop_decision(DecisionRecord* out);

 private:
  bool configure_inputs(const Model& model, ObservationMap& obs, std::string* error);
  bool configure_monitor(const Model& model, std::string* error);
  void push_decision(Decision d, uint64_t step);

  uint32_t graph_ = format::kNone;
  bool concat_ = false;  // one input: s then s'
  ObsInput s_, s2_;      // s (the previous sample) and s' (this one)
  SafetyMonitor monitor_;
  int32_t score_ = 0;
  double score_scale_ = 0, score_zp_ = 0, trip_real_ = 0, recover_real_ = 0;
  bool fallback_damp_ = true;
  std::array<int16_t, kMaxSkill> z_fallback_{};
  // the previous sample (s of the next transition)
  bool have_prev_ = false;
  std::array<mit::ReplyRaw, profile::kMaxMotors> prev_{};
  std::array<int16_t, body_state::kMaxFields> prev_body_{};
  std::array<int32_t, kMaxServos> prev_act_{};
  std::array<DecisionRecord, kDecisionCapacity> decisions_{};
  int decision_head_ = 0, decision_count_ = 0;
};

}  // namespace dodont::runner
