// Action map: limiter bounds and command maps at configure time; the position, torque and servo
// commands, damping and the servos' bridge-period ticks at step time.
#include "runner/action_map.h"

#include <algorithm>
#include <cmath>

#include "bridge/bridge.h"
#include "bridge/joint_map.h"
#include "bridge/safety/limiter.h"
#include "dodont/metadata.h"

namespace dodont::runner {

bool read_action_spec(const Model& model, const profile::RobotProfile& profile, ActionSpec* spec,
                      std::string* error) {
  std::vector<std::string> mode_meta;
  spec->mode = ActionMode::kPosition;
  spec->names.clear();
  if (metadata::read_strings(model, runner_keys::kActionMode.name, &mode_meta, error)) {
    if (mode_meta.size() != 1 ||
        (mode_meta[0] != "position" && mode_meta[0] != "torque" && mode_meta[0] != "servo")) {
      *error = std::string(runner_keys::kActionMode.name) + " '" +
               (mode_meta.empty() ? std::string() : mode_meta[0]) +
               "': expected 'position', 'torque' or 'servo'";
      return false;
    }
    if (mode_meta[0] == "torque") spec->mode = ActionMode::kTorque;
    if (mode_meta[0] == "servo") spec->mode = ActionMode::kServo;
  } else if (!error->empty()) {
    return false;
  }
  if (!metadata::read_strings(model, runner_keys::kAction.name, &spec->names, error)) {
    if (!error->empty()) return false;
    if (spec->mode == ActionMode::kServo) {
      *error = std::string(runner_keys::kActionMode.name) + " 'servo' needs " +
               runner_keys::kAction.name + " (the servos' names)";
      return false;
    }
    for (int i = 0; i < profile.motor_count; ++i) spec->names.push_back(profile.motors[i].joint);
  }
  return true;
}

bool ActionMap::configure(const Model& model, const profile::RobotProfile& profile,
                          const ActionSpec& spec, uint32_t policy_graph, int64_t runner_period_ns,
                          std::string* error) {
  error->clear();
  profile_ = &profile;
  mode_ = spec.mode;
  motors_ = profile.motor_count;
  damped_ = false;
  const GraphView pg = model_graph(model, policy_graph);
  const ValueView av = model_value(model, pg.outputs[0]);
  n_ = static_cast<int>(av.elements);
  Quant aq;
  if (!get_quant(model, "policy", "output", 0, av.elements, &aq, error)) return false;
  configure_limits();
  if (mode_ == ActionMode::kServo) {
    return configure_servos(model, spec, aq, runner_period_ns, error);
  }
  // one action per motor
  if (n_ != motors_ || spec.names.size() != static_cast<size_t>(motors_)) {
    *error = "policy.output0 has " + std::to_string(n_) + " actions but profile '" + profile.name +
             "' has " + std::to_string(motors_) + " motors" +
             (spec.names.size() != static_cast<size_t>(motors_)
                  ? std::string(" (") + runner_keys::kAction.name + " lists " +
                        std::to_string(spec.names.size()) + ")"
                  : "");
    return false;
  }
  return configure_joint_maps(model, spec.names, aq, error);
}

// Every motor's damping and position codes, through the bridge's limiter (configure only).
void ActionMap::configure_limits() {
  for (int i = 0; i < motors_; ++i) {
    const profile::MotorProfile& mp = profile_->motors[static_cast<size_t>(i)];
    const mit::Ranges& r = mp.ranges;
    const bridge::JointLimits lim = bridge::joint_limits(mp);
    bridge::JointCommand lo_c{lim.q_min, 0, mp.default_kp, mp.default_kd, 0};
    bridge::JointCommand hi_c{lim.q_max, 0, mp.default_kp, mp.default_kd, 0};
    bridge::enforce(lim, &lo_c);
    bridge::enforce(lim, &hi_c);
    const float pa = bridge::to_motor(mp, lo_c).p, pb = bridge::to_motor(mp, hi_c).p;
    const float pmin = std::min(pa, pb), pmax = std::max(pa, pb);
    uint32_t rlo = mit::float_to_uint(pmin, -r.p_max, r.p_max, mit::kPositionBits);
    if (mit::uint_to_float(rlo, -r.p_max, r.p_max, mit::kPositionBits) < pmin) ++rlo;
    uint32_t rhi = mit::float_to_uint(pmax, -r.p_max, r.p_max, mit::kPositionBits);
    while (rhi > rlo && mit::uint_to_float(rhi, -r.p_max, r.p_max, mit::kPositionBits) > pmax)
      --rhi;
    p_lo_[static_cast<size_t>(i)] = static_cast<uint16_t>(rlo);
    p_hi_[static_cast<size_t>(i)] = static_cast<uint16_t>(rhi);
    bridge::JointCommand dc{0.5f * (lim.q_min + lim.q_max), 0, 0, mp.damping_kd, 0};
    bridge::enforce(lim, &dc);
    damp_[static_cast<size_t>(i)] = mit::quantize(r, bridge::to_motor(mp, dc));
    // The fields an action does not set: position mode the profile's gains (p, the target, is
    // the action's); torque and servo modes kp = kd = 0 (t is the action's, p only a code).
    hold_[static_cast<size_t>(i)] = mit::quantize(r, bridge::to_motor(mp, lo_c));
    if (mode_ != ActionMode::kPosition) {
      hold_[static_cast<size_t>(i)] = damp_[static_cast<size_t>(i)];
      hold_[static_cast<size_t>(i)].kd = 0;
    }
  }
}

bool ActionMap::configure_servos(const Model& model, const ActionSpec& spec, const Quant& q,
                                 int64_t runner_period_ns, std::string* error) {
  const profile::RobotProfile& profile = *profile_;
  for (const char* key : {runner_keys::kActionOffsetRad.name, runner_keys::kActionScaleRad.name,
                          runner_keys::kActionOffsetNm.name, runner_keys::kActionScaleNm.name}) {
    if (model_find_meta(model, key) != format::kNone) {
      *error =
          std::string(key) + " does not apply to " + runner_keys::kActionMode.name + " 'servo'";
      return false;
    }
  }
  if (spec.names.size() != static_cast<size_t>(n_)) {
    *error = "policy.output0 has " + std::to_string(n_) + " actions, " + runner_keys::kAction.name +
             " " + std::to_string(spec.names.size()) + " servos";
    return false;
  }
  if (runner_period_ns % profile.timing.period_ns != 0) {
    *error = std::string(runner_keys::kPeriodNs.name) + " " + std::to_string(runner_period_ns) +
             " is not a multiple of the profile period " +
             std::to_string(profile.timing.period_ns) +
             " (servos are computed every bridge period)";
    return false;
  }
  return servo_.configure(model, profile, spec.names, q.scale, q.zero_point,
                          profile.timing.period_ns, error);
}

bool ActionMap::configure_joint_maps(const Model& model, const std::vector<std::string>& joints,
                                     const Quant& q, std::string* error) {
  const profile::RobotProfile& profile = *profile_;
  auto fail = [&](const std::string& msg) {
    *error = msg;
    return false;
  };
  const bool torque = mode_ == ActionMode::kTorque;
  // The other mode's keys mean the writer and the mode disagree: refuse rather than guess.
  const char* unit = torque ? "nm" : "rad";
  for (const char* key : {runner_keys::kActionOffsetRad.name, runner_keys::kActionScaleRad.name,
                          runner_keys::kActionOffsetNm.name, runner_keys::kActionScaleNm.name}) {
    const bool own = std::string(key).ends_with(unit);
    if (!own && model_find_meta(model, key) != format::kNone) {
      return fail(std::string(key) + " belongs to action mode '" +
                  (torque ? "position" : "torque") + "', the model's " +
                  runner_keys::kActionMode.name + " is '" + (torque ? "torque" : "position") + "'");
    }
  }
  const std::string off_key =
      torque ? runner_keys::kActionOffsetNm.name : runner_keys::kActionOffsetRad.name;
  const std::string scale_key =
      torque ? runner_keys::kActionScaleNm.name : runner_keys::kActionScaleRad.name;
  std::vector<double> act_off, act_scale;
  const bool has_off = metadata::read_numbers(model, off_key, &act_off, error);
  if (!error->empty()) return false;
  const bool has_scale = metadata::read_numbers(model, scale_key, &act_scale, error);
  if (!error->empty()) return false;
  if (torque && !has_scale) {
    return fail(std::string(runner_keys::kActionMode.name) + " 'torque' needs " +
                runner_keys::kActionScaleNm.name + " (N m per unit action, " + std::to_string(n_) +
                " entries)");
  }
  if ((has_off && act_off.size() != static_cast<size_t>(n_)) ||
      (has_scale && act_scale.size() != static_cast<size_t>(n_))) {
    return fail(off_key + " / " + scale_key + " have " +
                std::to_string(has_off ? act_off.size() : 0) + " / " +
                std::to_string(has_scale ? act_scale.size() : 0) +
                " entries, need one per action (" + std::to_string(n_) + ")");
  }
  for (double v : act_off) {
    if (!std::isfinite(v)) return fail(off_key + " has a non-finite entry");
  }
  for (double v : act_scale) {
    if (!std::isfinite(v)) return fail(scale_key + " has a non-finite entry");
  }
  std::array<bool, profile::kMaxMotors> used{};
  for (int k = 0; k < n_; ++k) {
    const auto ks = static_cast<size_t>(k);
    const int i = profile.find_joint(joints[ks]);
    if (i < 0 || used[static_cast<size_t>(i)]) {
      return fail(std::string(runner_keys::kAction.name) + "[" + std::to_string(k) + "] '" +
                  joints[ks] + "': unknown or repeated joint");
    }
    used[static_cast<size_t>(i)] = true;
    motor_[ks] = static_cast<int8_t>(i);
    const profile::MotorProfile& mp = profile.motors[static_cast<size_t>(i)];
    const mit::Ranges& r = mp.ranges;
    const bridge::JointLimits lim = bridge::joint_limits(mp);
    const int32_t rlo = p_lo_[static_cast<size_t>(i)], rhi = p_hi_[static_cast<size_t>(i)];

    const double s = q.scale[ks], zp = q.zero_point[ks];
    const double d = mp.direction;
    const double off = has_off ? act_off[ks] : 0.0;
    if (torque) {
      // t_ff = off + scale * a (joint, N m) -> t = d t_ff (motor) -> raw, clamped to the
      // bridge limiter's torque codes (|t| <= torque_limit_nm); kp = kd = 0, v = 0.
      const bridge::RawLimits rl = bridge::raw_limits(mp);
      const double sc = act_scale[ks];
      const double per_nm = (std::ldexp(1.0, mit::kTorqueBits) - 1) / (2.0 * r.t_max);
      const double a = d * sc * s * per_nm;
      const double b = (d * (off - sc * s * zp) + r.t_max) * per_nm;
      if (!make_affine(a, b, rl.t_lo, rl.t_hi, &map_[ks])) {
        return fail("action " + std::to_string(k) + ": no integer map for its torque scale");
      }
      continue;
    }
    // action a (real) -> q_des = off + scale * a (joint) -> p = d (q_des - offset) -> raw
    const double off_q = has_off ? off : 0.5 * (double{lim.q_min} + lim.q_max);
    const double sc = has_scale ? act_scale[ks] : 0.5 * (double{lim.q_max} - lim.q_min);
    const double per_rad = (std::ldexp(1.0, mit::kPositionBits) - 1) / (2.0 * r.p_max);
    const double a = d * sc * s * per_rad;
    const double b = (d * (off_q - sc * s * zp - mp.offset_rad) + r.p_max) * per_rad;
    if (!make_affine(a, b, rlo, rhi, &map_[ks])) {
      return fail("action " + std::to_string(k) + ": no integer map for its scale");
    }
  }
  return true;
}

mit::CommandRaw ActionMap::damping(int i, const mit::ReplyRaw& feedback) const {
  mit::CommandRaw c = damp_[static_cast<size_t>(i)];
  c.p = std::clamp(feedback.p, p_lo_[static_cast<size_t>(i)], p_hi_[static_cast<size_t>(i)]);
  return c;
}

mit::CommandRaw ActionMap::torque_command(int i, const mit::ReplyRaw& feedback, uint16_t t) const {
  mit::CommandRaw c = hold_[static_cast<size_t>(i)];
  // kp = 0: p only has to be a code inside the limits; the measured one says "no target".
  c.p = std::clamp(feedback.p, p_lo_[static_cast<size_t>(i)], p_hi_[static_cast<size_t>(i)]);
  c.t = t;
  return c;
}

int ActionMap::apply(const int16_t* action, const mit::ReplyRaw* feedback, mit::CommandRaw* out) {
  damped_ = false;
  if (mode_ == ActionMode::kServo) {
    const int clamped = servo_.set_ctrl(action);
    return clamped + servo_commands(feedback, out);
  }
  const bool torque = mode_ == ActionMode::kTorque;
  int clamped = 0;
  for (int k = 0; k < n_; ++k) {
    const int i = motor_[static_cast<size_t>(k)];
    const AffineMap& m = map_[static_cast<size_t>(k)];
    const int64_t raw = (int64_t{action[k]} * m.mul + m.add) >> m.shift;
    if (raw < m.lo || raw > m.hi) ++clamped;
    if (torque) {
      out[i] = torque_command(i, feedback[i], static_cast<uint16_t>(m.apply(action[k])));
    } else {
      out[i] = hold_[static_cast<size_t>(i)];
      out[i].p = static_cast<uint16_t>(m.apply(action[k]));
    }
  }
  return clamped;
}

void ActionMap::damp(const mit::ReplyRaw* feedback, mit::CommandRaw* out) {
  for (int i = 0; i < motors_; ++i) out[i] = damping(i, feedback[i]);
  damped_ = true;
}

int ActionMap::servo_commands(const mit::ReplyRaw* feedback, mit::CommandRaw* out) {
  const int clamped = servo_.tick(feedback, servo_t_.data());
  for (int i = 0; i < motors_; ++i)
    out[i] = torque_command(i, feedback[i], servo_t_[static_cast<size_t>(i)]);
  return clamped;
}

int ActionMap::servo_tick(const mit::ReplyRaw* feedback, mit::CommandRaw* out) {
  if (mode_ != ActionMode::kServo) return 0;
  if (!damped_) return servo_commands(feedback, out);
  // act keeps following the last ctrl (it is the servos' state, not a command); damping goes out
  servo_.tick(feedback, servo_t_.data());
  for (int i = 0; i < motors_; ++i) out[i] = damping(i, feedback[i]);
  return 0;
}

}  // namespace dodont::runner
