// Action map: the policy's action codes -> one MIT command per motor, in one of three modes
// (runner.action_mode): a position target with the profile's gains, a feed-forward torque with
// kp = kd = 0, or the ctrl of host-side position servos (servo_model.h) whose torques are
// recomputed every bridge period. Every commanded field is clamped to the codes the bridge's
// limiter allows; the hold and damping commands are the limiter's too.
//
// Configure time (doubles allowed): the limiter bounds of every motor, one integer affine map per
// action onto its p or t field, the servos' coefficients. Step time: apply(), damp() and
// servo_tick() are integers only and allocate nothing.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dodont/runtime.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"
#include "runner/affine.h"
#include "runner/graph_io.h"
#include "runner/servo_model.h"

namespace dodont::runner {

// What a policy action commands (runner.action_mode): a position target with the profile's
// gains, a feed-forward torque with kp = kd = 0, or the ctrl of a host-side position servo
// (servo_model.h) whose torques are recomputed every bridge period.
enum class ActionMode : uint8_t { kPosition, kTorque, kServo };

// runner.action_mode and runner.action: the joints (position, torque) or the servos (servo) the
// policy's outputs command, one name per output.
struct ActionSpec {
  ActionMode mode = ActionMode::kPosition;
  std::vector<std::string> names;
};

// Reads the spec; runner.action defaults to the profile's joints (required in servo mode). On
// failure *error is one line naming the key.
bool read_action_spec(const Model& model, const profile::RobotProfile& profile, ActionSpec* spec,
                      std::string* error);

class ActionMap {
 public:
  // The commands of output 0 of `policy_graph` (its scale / zero point per element) under spec.
  // runner_period_ns: the runner's period (servo mode: a multiple of the profile's, the servos'
  // tick). The profile must outlive the map. On failure *error is one line naming the key.
  bool configure(const Model& model, const profile::RobotProfile& profile, const ActionSpec& spec,
                 uint32_t policy_graph, int64_t runner_period_ns, std::string* error);

  // One policy decision: size() action codes -> every motor's command to out (feedback: the
  // latest replies, profile order). Servo mode: the servos' new ctrl and this period's torques.
  // Returns the command fields the limits changed (servo mode: ctrls outside [-1, 1] and clamped
  // torques).
  int apply(const int16_t* action, const mit::ReplyRaw* feedback, mit::CommandRaw* out);
  // Damping on every motor (the fallback or a missing body state); servo_tick() damps too until
  // the next apply().
  void damp(const mit::ReplyRaw* feedback, mit::CommandRaw* out);
  // Servo mode, one bridge period between two decisions: the servos' torques from feedback, or
  // damping after damp() (the servos' act still follows the last ctrl). Returns the torques the
  // clamp changed (0 while damping). Nothing in the other modes.
  int servo_tick(const mit::ReplyRaw* feedback, mit::CommandRaw* out);

  // Damping command for motor i from its feedback (kp 0, kd damping_kd, v 0, t 0).
  mit::CommandRaw damping(int i, const mit::ReplyRaw& feedback) const;

  ActionMode mode() const { return mode_; }
  int size() const { return n_; }
  // Servo mode: the servos' activations (Q20), an observation source; zeros in the other modes.
  const int32_t* servo_act() const { return servo_.act(); }

 private:
  void configure_limits();
  // Position and torque modes: one action per motor, an affine map onto its p or t field.
  bool configure_joint_maps(const Model& model, const std::vector<std::string>& joints,
                            const Quant& q, std::string* error);
  bool configure_servos(const Model& model, const ActionSpec& spec, const Quant& q,
                        int64_t runner_period_ns, std::string* error);
  // Torque-mode command of motor i: hold_ with t and the measured p inside the limits.
  mit::CommandRaw torque_command(int i, const mit::ReplyRaw& feedback, uint16_t t) const;
  // Servo mode: one bridge period's torque commands from the servos; returns the clamped ones.
  int servo_commands(const mit::ReplyRaw* feedback, mit::CommandRaw* out);

  const profile::RobotProfile* profile_ = nullptr;
  ActionMode mode_ = ActionMode::kPosition;
  int n_ = 0;
  int motors_ = 0;
  std::array<int8_t, profile::kMaxMotors> motor_{};  // action element -> motor
  // action -> the commanded field (position: p, torque: t), clamped to the limiter's codes
  std::array<AffineMap, profile::kMaxMotors> map_{};
  // the other fields (position: v, kp, kd, t; torque and servo: v, kp = kd = 0), limited
  std::array<mit::CommandRaw, profile::kMaxMotors> hold_{};
  std::array<mit::CommandRaw, profile::kMaxMotors> damp_{};
  std::array<uint16_t, profile::kMaxMotors> p_lo_{}, p_hi_{};  // limiter bounds, raw
  ServoModel servo_;
  std::array<uint16_t, profile::kMaxMotors> servo_t_{};  // the servos' torque codes, this tick
  bool damped_ = false;  // the last decision damped (fallback damp, no body state)
};

}  // namespace dodont::runner
