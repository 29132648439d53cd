// The robot's position servos, computed on the host (runner.action_mode "servo"): what the MJCF's
// filtered position actuators do inside the physics, done here with one torque-mode motor per
// hinge. The DMC quadruped's actuators are of this kind: per actuator a,
//   act_a' = (ctrl_a - act_a) / tau_a              (filter dynamics; tau = 0: act = ctrl)
//   F_a    = kp_a (act_a - L_a),  L_a = sum_j T_aj q_j   (transmission: a joint or a fixed tendon)
//   tau_j  = sum_a T_aj F_a                        (the force mapped back onto every hinge)
// so a tendon actuator (lift = .5 pitch - .5 ankle) becomes torques on the two or three hinges it
// spans. The host recomputes the torques from the latest joint feedback every bridge period and
// integrates act with the same period; the policy's observation of act is this state.
//
// Configure time (doubles) reads the runner.servo_* metadata (firmware_host/DESIGN.md) and folds
// transmission, gains, MIT ranges and joint maps into integer coefficients; tick() is integers only
// and allocates nothing.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dodont/runtime.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"
#include "runner/affine.h"

namespace dodont::runner {

inline constexpr int kMaxServos = 32;
// act and ctrl in Q20 of the actuator's ctrl unit (rad for a joint, the tendon's length unit).
inline constexpr int kActFracBits = 20;

class ServoModel {
 public:
  // actuators: the runner.action names (one per policy output); action_scale / action_zp: the
  // policy output quantisation; tick_ns: the bridge period the servos are computed at. On failure
  // *error is one line naming the key.
  bool configure(const Model& model, const profile::RobotProfile& profile,
                 const std::vector<std::string>& actuators, const std::vector<double>& action_scale,
                 const std::vector<double>& action_zp, int64_t tick_ns, std::string* error);

  // A new policy decision: ctrl = offset + scale * clamp(a, -1, 1), as the trainer's env maps
  // actions. Returns the number of actions outside [-1, 1] (clamped).
  int set_ctrl(const int16_t* action);
  // One bridge period: every motor's raw torque code from act and the latest position replies,
  // clamped to the limiter's codes, then act integrates one period towards ctrl. Returns the
  // number of torques the clamp changed.
  int tick(const mit::ReplyRaw* feedback, uint16_t* t_out);
  // Back to the state at enable: act = 0 (the MJCF's initial activation), ctrl = 0.
  void reset();

  int count() const { return n_; }
  int find(const std::string& actuator) const;
  const int32_t* act() const { return act_.data(); }  // Q20

 private:
  // configure()'s second half: the torque map's integer coefficients (motor_of: the motor of each
  // runner.servo_joints entry; trn, kp: the transmission and gains).
  bool fold_torques(const profile::RobotProfile& profile, const std::vector<int>& motor_of,
                    const std::vector<double>& trn, const std::vector<double>& kp,
                    std::string* error);

  int n_ = 0, motors_ = 0;
  std::array<int32_t, kMaxServos> act_{}, ctrl_{};
  std::array<AffineMap, kMaxServos> ctrl_map_{};  // action code -> ctrl (Q20), clamped to its range
  std::array<int16_t, kMaxServos> a_lo_{}, a_hi_{};  // action codes of -1 and +1
  std::array<int64_t, kMaxServos> filter_mul_{};     // h / tau in Q24 (2^24: act = ctrl)
  // raw torque code of motor j = (c_j + sum_a A_ja act_a + sum_k B_jk p_k) >> shift, clamped
  int shift_ = 0;
  std::array<int64_t, profile::kMaxMotors> c_{};
  std::array<std::array<int64_t, kMaxServos>, profile::kMaxMotors> a_{};
  std::array<std::array<int64_t, profile::kMaxMotors>, profile::kMaxMotors> b_{};
  std::array<uint16_t, profile::kMaxMotors> t_lo_{}, t_hi_{};
  std::array<std::string, kMaxServos> names_{};
};

}  // namespace dodont::runner
