// The runner.* metadata keys: the contract between the trainer (which writes them into its
// checkpoints), dodont-export (which checks them against the graphs and carries them) and the
// robot host's runner (which reads them at configure time). One row a key, in the style of
// MuJoCo's X-macro lists: every reader and writer names a key through this table, so a key is
// spelled once, and models/FORMAT.md §10.1 documents the same rows (runner_keys_test compares
// them).
//
// Columns: X(id, key, type, lo, hi, default, meaning)
//   type     kInt (any integer type), kReal (f32, f64 or an integer), kString (one string),
//            kStrings (an array of strings, or one string), kNumbers (an array of f32, i32 or u32)
//   lo, hi   the range a value must lie in, checked where the key is read: lo <= v <= hi for
//            kInt, lo < v <= hi for kReal (a real bound is a positive quantity's), the number
//            of entries lo to hi for an array; 0, 0 where the rule is not a range
//   default  what the runner uses when the key is absent, in words
// Header-only and dependency-free, so trainer, tools and the robot host all include it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

// clang-format off
#define DODONT_RUNNER_KEYS(X)                                                                      \
  X(kPeriodNs, "runner.period_ns", kInt, 100000, 1000000000, "the profile's timing.period_ns",     \
    "control period of the policy in ns (100 us to 1 s), a multiple of the profile period")        \
  X(kObservation, "runner.observation", kStrings, 1, 256,                                          \
    "q of every motor, then qd (profile order)",                                                   \
    "the policy's observation, one entry an element: q:JOINT, qd:JOINT, tau:JOINT (JOINT a "       \
    "profile motor), act:ACTUATOR (servo mode), or a field of the profile's body_state node "      \
    "(q:rootx, xpos:torso:0, sensor:imu_gyro:2, ...)")                                             \
  X(kObservationUnit, "runner.observation_unit", kStrings, 0, 0, "not checked",                    \
    "one unit per observation element, which must be the unit its source gives: rad, rad/s, "      \
    "N m for motor feedback, the field's unit for the body state")                                 \
  X(kAction, "runner.action", kStrings, 0, 0, "every motor, profile order",                        \
    "what each policy output drives: a profile joint (position, torque) or an MJCF actuator "      \
    "(servo)")                                                                                     \
  X(kActionMode, "runner.action_mode", kString, 0, 0, "position",                                  \
    "position (q_des), torque (t_ff) or servo (the host computes filtered position servos)")       \
  X(kActionOffsetRad, "runner.action_offset_rad", kNumbers, 0, 0, "the joint range's centre",      \
    "position mode, one per action: q_des = offset + scale * a")                                   \
  X(kActionScaleRad, "runner.action_scale_rad", kNumbers, 0, 0, "half the joint range",            \
    "position mode, one per action")                                                               \
  X(kActionOffsetNm, "runner.action_offset_nm", kNumbers, 0, 0, "0",                               \
    "torque mode, one per action: t_ff = offset + scale * a")                                      \
  X(kActionScaleNm, "runner.action_scale_nm", kNumbers, 0, 0, "required in torque mode",           \
    "torque mode, one per action, N m per unit action")                                            \
  X(kServoJoints, "runner.servo_joints", kStrings, 0, 0, "required in servo mode",                 \
    "the hinges the servos' transmissions span, each a profile motor, every motor listed")         \
  X(kServoTransmission, "runner.servo_transmission", kNumbers, 0, 0, "required in servo mode",     \
    "actions x servo_joints, row-major: length_a = sum_j T_aj q_j; entries within +-1000")         \
  X(kServoKp, "runner.servo_kp", kNumbers, 0, 0, "required in servo mode",                         \
    "one per action: force = kp (act - length)")                                                   \
  X(kServoTauS, "runner.servo_tau_s", kNumbers, 0, 0, "required in servo mode",                    \
    "one per action: act' = (ctrl - act) / tau; 0: act = ctrl")                                    \
  X(kServoCtrlOffset, "runner.servo_ctrl_offset", kNumbers, 0, 0, "required in servo mode",        \
    "one per action: ctrl = offset + scale * clamp(a, -1, 1)")                                     \
  X(kServoCtrlScale, "runner.servo_ctrl_scale", kNumbers, 0, 0, "required in servo mode",          \
    "one per action")                                                                              \
  X(kSkillDim, "runner.skill_dim", kInt, 0, 0, "the policy's skill input",                         \
    "the skill dimension D; when present it must equal the policy's skill input")                  \
  X(kSkillNames, "runner.skill_names", kStrings, 0, 0, "none",                                     \
    "names of the skills in runner.skills, for dodont-run --skill NAME")                           \
  X(kSkills, "runner.skills", kNumbers, 0, 0, "none",                                              \
    "names x D finite values, row-major: each named skill's z")                                    \
  X(kSafetyThreshold, "runner.safety_threshold", kReal, 0, 0, "0.5",                               \
    "the monitor trips below this score; must lie above the lowest score the output can hold")     \
  X(kSafetyRecover, "runner.safety_recover", kReal, 0, 0, "threshold + 0.1",                       \
    "a full window at or above this ends the fallback; at least the threshold")                    \
  X(kSafetyWindow, "runner.safety_window", kInt, 1, 256, "10",                                     \
    "how many scores the monitor averages")                                                        \
  X(kSafetyFallback, "runner.safety_fallback", kString, 0, 0, "damp",                              \
    "what a trip does: damp, or run the named skill")                                              \
  X(kFrameMaxAgeMs, "runner.frame_max_age_ms", kReal, 0, 1000, "three runner periods",             \
    "a camera frame older than this at a step is stale and trips the monitor")                     \
  X(kGoalIndices, "runner.goal_indices", kNumbers, 0, 0, "[0, 1]",                                 \
    "the observation indices dodont-run --goal sets, integers inside the observation, at most "    \
    "256")                                                                                         \
  X(kControllerInterval, "runner.controller_interval", kInt, 1, 100000, "50",                      \
    "K: the goal controller picks a new skill every K policy steps")
// clang-format on

namespace dodont::runner_keys {
enum class Type { kInt, kReal, kString, kStrings, kNumbers };

struct Key {
  const char* name;
  Type type;
  double lo, hi;  // see the header comment; 0, 0 when the rule is not a range
  const char* default_value;
  const char* meaning;

  // kInt: lo <= v <= hi (a huge integer rounds to a double still outside); kReal: lo < v <=
  // hi.
  constexpr bool in_range(int64_t v) const {
    const double d = static_cast<double>(v);
    return d >= lo && d <= hi;
  }
  constexpr bool in_range(double v) const { return v > lo && v <= hi; }
};

#define DODONT_RUNNER_KEY_DEFINE(id, key, type, lo, hi, def, meaning) \
  inline constexpr Key id{key, Type::type, lo, hi, def, meaning};
DODONT_RUNNER_KEYS(DODONT_RUNNER_KEY_DEFINE)
#undef DODONT_RUNNER_KEY_DEFINE

#define DODONT_RUNNER_KEY_ENTRY(id, key, type, lo, hi, def, meaning) id,
inline constexpr Key kAll[] = {DODONT_RUNNER_KEYS(DODONT_RUNNER_KEY_ENTRY)};
#undef DODONT_RUNNER_KEY_ENTRY

inline constexpr std::string_view kPrefix = "runner.";

// The row of a key, or nullptr when it is not a runner key.
inline const Key* find(std::string_view name) {
  for (const Key& k : kAll) {
    if (name == k.name) return &k;
  }
  return nullptr;
}

}  // namespace dodont::runner_keys
