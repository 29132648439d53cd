// Safety stage: the score p(s, s') of the last transition, the SafetyMonitor over it (fallback
// below the threshold, back to normal at or above the recover level), what the fallback is
// (damping or a named skill), and the ring of the monitor's decisions for the log. The score comes
// from the 'safety' graph on two observations (the distilled state scorer), or from the
// 'instruction' graph on two camera frames (pixel_input.h): the network trained on the Do's and
// Don't videos itself. A camera frame older than runner.frame_max_age_ms at a step (none yet,
// late, or the camera gone) puts the monitor in its fallback at once, as a stale body state damps
// the robot; the window then refills from fresh frames before it can recover.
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
#include "runner/pixel_input.h"
#include "runner/safety_monitor.h"
#include "runner/servo_model.h"
#include "runner/skill_source.h"

namespace dodont::runner {

inline constexpr int kDecisionCapacity = 64;

enum class Decision : uint8_t {
  kTrip,     // the windowed mean fell below the threshold
  kRecover,  // it is back at or above the recover level
  kStale,    // pixel scoring: the newest camera frame is too old (or there is none)
};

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
  // Pixel scoring instead: graph is the model's 'instruction' graph, period_ns the runner's
  // (runner.frame_max_age_ms defaults to three periods).
  bool configure_pixels(const Model& model, uint32_t graph, const NamedSkills& named,
                        const SkillInput& z, int64_t period_ns, std::string* error);

  // The score of the transition from the previous update's sample to `now` (none at the first
  // update), then the monitor; a change of mode is queued as a decision of `step`. Keeps `now`
  // for the next update. Integers only; allocates nothing.
  void update(const Model& m, State& s, const ObservationMap& obs, const ObsSample& now,
              uint64_t step);

  // Pixel scoring: the score of (the last scored frame, frame.rgb) when a new frame came, then the
  // monitor; a stale frame (frame null, or older than the bound) is a kStale decision and the
  // fallback. Integers only; allocates nothing.
  void update_frame(const Model& m, State& s, const FrameInput* frame, uint64_t step);

  bool enabled() const { return graph_ != format::kNone; }
  bool pixels() const { return pixels_; }
  const PixelInput& pixel_input() const { return pixel_in_; }
  int64_t frame_max_age_ns() const { return frame_max_age_ns_; }
  uint64_t stale_steps() const { return stale_steps_; }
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
  bool configure_monitor(const Model& model, const char* graph_name, std::string* error);
  bool configure_fallback(const Model& model, const NamedSkills& named, const SkillInput& z,
                          std::string* error);
  void reset();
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
  // pixel scoring
  bool pixels_ = false;
  PixelInput pixel_in_;
  bool have_prev_frame_ = false;
  int64_t frame_max_age_ns_ = 0;
  uint64_t stale_steps_ = 0;
  std::array<DecisionRecord, kDecisionCapacity> decisions_{};
  int decision_head_ = 0, decision_count_ = 0;
};

}  // namespace dodont::runner
