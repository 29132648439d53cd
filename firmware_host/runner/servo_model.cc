// Host-side position servos: configuration (metadata -> integer coefficients) and the tick.
#include "runner/servo_model.h"

#include <algorithm>
#include <cmath>

#include "bridge/bridge.h"
#include "bridge/joint_map.h"
#include "bridge/safety/limiter.h"
#include "dodont/metadata.h"

namespace dodont::runner {
namespace {

constexpr int kFilterBits = 24;

bool read_per_servo(const Model& m, const std::string& key, size_t n, std::vector<double>* out,
                    std::string* error) {
  if (!metadata::read_numbers(m, key, out, error)) {
    if (error->empty())
      *error = std::string(runner_keys::kActionMode.name) + " 'servo' needs " + key;
    return false;
  }
  if (out->size() != n) {
    *error = key + " has " + std::to_string(out->size()) + " entries, " +
             runner_keys::kAction.name + " " + std::to_string(n);
    return false;
  }
  for (double v : *out) {
    if (!std::isfinite(v)) {
      *error = key + " has a non-finite entry";
      return false;
    }
  }
  return true;
}

}  // namespace

int ServoModel::find(const std::string& actuator) const {
  for (int a = 0; a < n_; ++a) {
    if (names_[static_cast<size_t>(a)] == actuator) return a;
  }
  return -1;
}

bool ServoModel::configure(const Model& model, const profile::RobotProfile& profile,
                           const std::vector<std::string>& actuators,
                           const std::vector<double>& action_scale,
                           const std::vector<double>& action_zp, int64_t tick_ns,
                           std::string* error) {
  error->clear();
  const size_t n = actuators.size();
  if (n < 1 || n > static_cast<size_t>(kMaxServos)) {
    *error = std::string(runner_keys::kActionMode.name) + " 'servo': 1 to 32 actuators in " +
             runner_keys::kAction.name;
    return false;
  }
  n_ = static_cast<int>(n);
  motors_ = profile.motor_count;
  for (size_t a = 0; a < n; ++a) names_[a] = actuators[a];

  std::vector<std::string> joints;
  if (!metadata::read_strings(model, runner_keys::kServoJoints.name, &joints, error)) {
    if (error->empty())
      *error = std::string(runner_keys::kActionMode.name) + " 'servo' needs " +
               runner_keys::kServoJoints.name;
    return false;
  }
  std::vector<int> motor_of(joints.size(), -1);
  std::array<bool, profile::kMaxMotors> driven{};
  for (size_t k = 0; k < joints.size(); ++k) {
    motor_of[k] = profile.find_joint(joints[k]);
    if (motor_of[k] < 0 || driven[static_cast<size_t>(motor_of[k])]) {
      *error = std::string(runner_keys::kServoJoints.name) + "[" + std::to_string(k) + "] '" +
               joints[k] + "': not a motor of profile '" + profile.name + "', or repeated";
      return false;
    }
    driven[static_cast<size_t>(motor_of[k])] = true;
  }
  for (int i = 0; i < motors_; ++i) {
    if (!driven[static_cast<size_t>(i)]) {
      *error = std::string("profile '") + profile.name + "' motor '" + profile.motors[i].joint +
               std::string("' is in no servo's transmission (") + runner_keys::kServoJoints.name +
               "): nothing would command it";
      return false;
    }
  }
  std::vector<double> trn, kp, tau, off, scale;
  if (!metadata::read_numbers(model, runner_keys::kServoTransmission.name, &trn, error)) {
    if (error->empty())
      *error = std::string(runner_keys::kActionMode.name) + " 'servo' needs " +
               runner_keys::kServoTransmission.name;
    return false;
  }
  for (double v : trn) {
    if (!(std::fabs(v) <= 1000)) {
      *error = std::string(runner_keys::kServoTransmission.name) +
               " has an entry that is not finite or above 1000";
      return false;
    }
  }
  if (trn.size() != n * joints.size()) {
    *error = std::string(runner_keys::kServoTransmission.name) + " has " +
             std::to_string(trn.size()) + std::string(" entries, ") + runner_keys::kAction.name +
             " x " + runner_keys::kServoJoints.name + " is " + std::to_string(n) + " x " +
             std::to_string(joints.size());
    return false;
  }
  if (!read_per_servo(model, runner_keys::kServoKp.name, n, &kp, error) ||
      !read_per_servo(model, runner_keys::kServoTauS.name, n, &tau, error) ||
      !read_per_servo(model, runner_keys::kServoCtrlOffset.name, n, &off, error) ||
      !read_per_servo(model, runner_keys::kServoCtrlScale.name, n, &scale, error)) {
    return false;
  }
  const double h = static_cast<double>(tick_ns) * 1e-9;
  const double q20 = std::ldexp(1.0, kActFracBits);
  for (size_t a = 0; a < n; ++a) {
    if (!(kp[a] >= 0) || !(tau[a] >= 0) || !(scale[a] >= 0) ||
        std::fabs(off[a]) + scale[a] > 1000) {
      *error = std::string(runner_keys::kServoKp.name) + " / tau_s / ctrl_scale of '" +
               actuators[a] + "' must be >= 0, |ctrl| <= 1000";
      return false;
    }
    if (tau[a] > 0 && tau[a] < h) {
      *error = std::string(runner_keys::kServoTauS.name) + " of '" + actuators[a] +
               "' is shorter than the bridge period";
      return false;
    }
    filter_mul_[a] =
        tau[a] > 0 ? std::llround(h / tau[a] * std::ldexp(1.0, kFilterBits)) : (1LL << kFilterBits);
    // a (code) -> u = (a - zp) s -> ctrl = off + scale u, Q20; a outside [-1, 1] clamps.
    const double s = action_scale[a], zp = action_zp[a];
    a_lo_[a] = static_cast<int16_t>(std::clamp(std::ceil(zp - 1.0 / s), -32768.0, 32767.0));
    a_hi_[a] = static_cast<int16_t>(std::clamp(std::floor(zp + 1.0 / s), -32768.0, 32767.0));
    const double lo = (off[a] - scale[a]) * q20, hi = (off[a] + scale[a]) * q20;
    if (!make_affine(scale[a] * s * q20, (off[a] - scale[a] * s * zp) * q20,
                     static_cast<int32_t>(std::llround(lo)), static_cast<int32_t>(std::llround(hi)),
                     &ctrl_map_[a])) {
      *error = "policy.output0 scale of '" + actuators[a] + "' gives no integer ctrl map";
      return false;
    }
  }

  if (!fold_torques(profile, motor_of, trn, kp, error)) return false;
  reset();
  return true;
}

// Real coefficients in joint space, then folded with every motor's MIT ranges, direction and
// offset into the integer torque map (c_, a_, b_, shift_) and the limiter's torque codes.
bool ServoModel::fold_torques(const profile::RobotProfile& profile,
                              const std::vector<int>& motor_of, const std::vector<double>& trn,
                              const std::vector<double>& kp, std::string* error) {
  const size_t n = static_cast<size_t>(n_);
  const double q20 = std::ldexp(1.0, kActFracBits);
  // Joint space: tau_j = sum_a G_ja act_a - sum_k K_jk q_k.
  const size_t nj = motor_of.size();
  std::vector<double> g(static_cast<size_t>(motors_) * n, 0.0);
  std::vector<double> kq(static_cast<size_t>(motors_) * static_cast<size_t>(motors_), 0.0);
  for (size_t a = 0; a < n; ++a) {
    for (size_t jj = 0; jj < nj; ++jj) {
      const double tj = trn[a * nj + jj];
      if (tj == 0) continue;
      const auto j = static_cast<size_t>(motor_of[jj]);
      g[j * n + a] += tj * kp[a];
      for (size_t kk = 0; kk < nj; ++kk) {
        const auto k = static_cast<size_t>(motor_of[kk]);
        kq[j * static_cast<size_t>(motors_) + k] += tj * kp[a] * trn[a * nj + kk];
      }
    }
  }
  // Raw torque code of motor j: (d_j tau_j + t_max_j) per_nm_j, with q_k = d_k (p_k lsb_k -
  // p_max_k) + offset_k. One shift for all: the largest that keeps the worst sum below 2^62.
  std::vector<double> ra(static_cast<size_t>(motors_) * n), rb(kq.size()), rc(motors_);
  double worst = 0;
  for (int j = 0; j < motors_; ++j) {
    const profile::MotorProfile& mj = profile.motors[j];
    const double per_nm = (std::ldexp(1.0, mit::kTorqueBits) - 1) / (2.0 * mj.ranges.t_max);
    const double dj = mj.direction;
    double c = mj.ranges.t_max * per_nm, sum = 0;
    for (size_t a = 0; a < n; ++a) {
      ra[static_cast<size_t>(j) * n + a] = dj * g[static_cast<size_t>(j) * n + a] * per_nm / q20;
      sum += std::fabs(ra[static_cast<size_t>(j) * n + a]) * 1000 * q20;
    }
    for (int k = 0; k < motors_; ++k) {
      const profile::MotorProfile& mk = profile.motors[k];
      const double K = kq[static_cast<size_t>(j * motors_ + k)];
      const double lsb = 2.0 * mk.ranges.p_max / (std::ldexp(1.0, mit::kPositionBits) - 1);
      rb[static_cast<size_t>(j * motors_ + k)] = -dj * K * mk.direction * lsb * per_nm;
      c += -dj * K * (-mk.direction * mk.ranges.p_max + mk.offset_rad) * per_nm;
      sum += std::fabs(rb[static_cast<size_t>(j * motors_ + k)]) * 65535;
    }
    rc[static_cast<size_t>(j)] = c;
    // NaN (inf - inf from huge transmissions) would slip past a max(): refuse it explicitly
    worst = std::isfinite(sum + std::fabs(c)) ? std::max(worst, sum + std::fabs(c)) : INFINITY;
  }
  shift_ = 32;
  while (shift_ > 8 && worst * std::ldexp(1.0, shift_) > std::ldexp(1.0, 61)) --shift_;
  if (worst * std::ldexp(1.0, shift_) > std::ldexp(1.0, 61)) {
    *error = "runner.servo_*: gains and ranges give no 64-bit integer torque map";
    return false;
  }
  for (int j = 0; j < motors_; ++j) {
    const auto js = static_cast<size_t>(j);
    c_[js] = std::llround(rc[js] * std::ldexp(1.0, shift_)) + (int64_t{1} << (shift_ - 1));
    for (size_t a = 0; a < n; ++a)
      a_[js][a] = std::llround(ra[js * n + a] * std::ldexp(1.0, shift_));
    for (int k = 0; k < motors_; ++k)
      b_[js][static_cast<size_t>(k)] = std::llround(
          rb[js * static_cast<size_t>(motors_) + static_cast<size_t>(k)] * std::ldexp(1.0, shift_));
    const profile::MotorProfile& mp = profile.motors[j];
    const bridge::RawLimits rl = bridge::raw_limits(mp);
    t_lo_[js] = rl.t_lo;
    t_hi_[js] = rl.t_hi;
  }
  return true;
}

void ServoModel::reset() {
  act_.fill(0);
  ctrl_.fill(0);
}

int ServoModel::set_ctrl(const int16_t* action) {
  int clamped = 0;
  for (int a = 0; a < n_; ++a) {
    const auto as = static_cast<size_t>(a);
    if (action[a] < a_lo_[as] || action[a] > a_hi_[as]) ++clamped;
    ctrl_[as] = ctrl_map_[as].apply(action[a]);
  }
  return clamped;
}

int ServoModel::tick(const mit::ReplyRaw* feedback, uint16_t* t_out) {
  int clamped = 0;
  for (int j = 0; j < motors_; ++j) {
    const auto js = static_cast<size_t>(j);
    int64_t sum = c_[js];
    for (int a = 0; a < n_; ++a)
      sum += a_[js][static_cast<size_t>(a)] * act_[static_cast<size_t>(a)];
    for (int k = 0; k < motors_; ++k) sum += b_[js][static_cast<size_t>(k)] * feedback[k].p;
    const int64_t t = sum >> shift_;  // arithmetic shift (C++20): floor
    if (t < t_lo_[js] || t > t_hi_[js]) ++clamped;
    t_out[j] = static_cast<uint16_t>(std::clamp<int64_t>(t, t_lo_[js], t_hi_[js]));
  }
  // MuJoCo's filter (Euler): act += h (ctrl - act) / tau, after the force used the old act.
  for (int a = 0; a < n_; ++a) {
    const auto as = static_cast<size_t>(a);
    const int64_t d = int64_t{ctrl_[as]} - act_[as];
    act_[as] +=
        static_cast<int32_t>((d * filter_mul_[as] + (1LL << (kFilterBits - 1))) >> kFilterBits);
  }
  return clamped;
}

}  // namespace dodont::runner
