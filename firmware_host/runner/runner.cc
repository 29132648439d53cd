// Onboard skill runner: configuration (metadata, quantisation, affine maps) and the integer step.
#include "runner/runner.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "bridge/bridge.h"
#include "bridge/joint_map.h"
#include "bridge/safety/limiter.h"
#include "dodont/metadata.h"

namespace dodont::runner {
namespace {

using format::DType;

struct Quant {
  std::vector<double> scale, zero_point;
};

// <graph>.<io><i>.scale / .zero_point with one entry per element.
bool get_quant(const Model& m, const char* graph, const char* io, uint32_t i, uint64_t elements,
               Quant* q, std::string* error) {
  const std::string key = std::string(graph) + "." + io + std::to_string(i);
  if (!metadata::read_numbers(m, key + ".scale", &q->scale, error) ||
      !metadata::read_numbers(m, key + ".zero_point", &q->zero_point, error)) {
    if (error->empty()) {
      *error = "model has no " + key +
               ".scale / .zero_point (a deployable from dodont-export "
               "publishes both)";
    }
    return false;
  }
  if (q->scale.size() != elements || q->zero_point.size() != elements) {
    *error = key + ".scale/.zero_point have " + std::to_string(q->scale.size()) + "/" +
             std::to_string(q->zero_point.size()) + " entries, the value has " +
             std::to_string(elements) + " elements";
    return false;
  }
  for (double s : q->scale) {
    if (!(s > 0) || !std::isfinite(s)) {
      *error = key + ".scale has a non-positive or non-finite entry";
      return false;
    }
  }
  // Zero points are codes of an int8/int16 value: anything else (NaN, -2^31) would turn the
  // integer maps into undefined casts or a monitor that never trips.
  for (double zp : q->zero_point) {
    if (!(std::fabs(zp) <= 65536)) {
      *error = key + ".zero_point has an entry that is not finite or outside +-65536";
      return false;
    }
  }
  return true;
}

uint64_t isqrt64(uint64_t x) {
  uint64_t r = 0, bit = uint64_t{1} << 62;
  while (bit > x) bit >>= 2;
  while (bit != 0) {
    if (x >= r + bit) {
      x -= r + bit;
      r = (r >> 1) + bit;
    } else {
      r >>= 1;
    }
    bit >>= 2;
  }
  return r;
}

// num / den rounded half away from zero; den > 0.
int64_t round_div(int64_t num, int64_t den) {
  return num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
}

int16_t sat16(int64_t v) {
  return static_cast<int16_t>(std::clamp<int64_t>(v, INT16_MIN, INT16_MAX));
}

const char* field_name(Field f) {
  return f == Field::kQ ? "q" : (f == Field::kQd ? "qd" : (f == Field::kTau ? "tau" : "body"));
}

}  // namespace

bool load_model_file(const std::string& path, std::vector<uint64_t>* storage, Model* model,
                     std::string* error) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    *error = path + ": " + (ec ? ec.message() : std::string("not a regular file"));
    return false;
  }
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) {
    *error = path + ": " + std::strerror(errno);
    return false;
  }
  const std::streamoff size = in.tellg();
  if (size <= 0) {
    *error = path + ": empty file";
    return false;
  }
  storage->assign((static_cast<size_t>(size) + 7) / 8, 0);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(storage->data()), static_cast<std::streamsize>(size));
  if (!in) {
    *error = path + ": read failed";
    return false;
  }
  Error err{};
  const Status s = model_load(reinterpret_cast<const uint8_t*>(storage->data()),
                              static_cast<size_t>(size), model, &err);
  if (s != Status::kOk) {
    *error = path + ": " + err.message;
    return false;
  }
  return true;
}

bool Runner::bind_obs(uint32_t graph, uint32_t input, Input* in, std::string* error) {
  // graph input `input` holds obs_n_ elements starting at element offset `in->index`
  const GraphView g = model_graph(*model_, graph);
  const ValueView v = model_value(*model_, g.inputs[input]);
  Quant q;
  if (!get_quant(*model_, g.name, "input", input, v.elements, &q, error)) return false;
  bool uniform = v.elements > 1;
  for (uint64_t e = 1; e < v.elements; ++e) {
    const size_t i = static_cast<size_t>(e);
    uniform = uniform && q.scale[i] == q.scale[0] && q.zero_point[i] == q.zero_point[0];
  }
  for (int k = 0; k < obs_n_; ++k) {
    const size_t e = in->index + static_cast<size_t>(k);
    if (obs_field_[k] == Field::kAct) {
      // act (Q20) >> 4 = Q16 -> model = act / scale + zp
      if (!make_affine(1.0 / 65536.0 / q.scale[e], q.zero_point[e], INT16_MIN, INT16_MAX,
                       &in->map[static_cast<size_t>(k)])) {
        *error = std::string(g.name) + ".input" + std::to_string(input) + "[" + std::to_string(e) +
                 "]: scale " + std::to_string(q.scale[e]) + " gives no integer map";
        return false;
      }
      continue;
    }
    if (obs_field_[k] == Field::kBody) {
      // value = raw * range / 32767 (BODY_STATE.md §2); model = value / scale + zp. The field
      // must hold every value the graph input can represent for this element (the exporter's
      // calibrated range, less one input step). An input with one scale for all its elements
      // (the safety scorer's [s, s']) represents its widest element's range, not this one's: it
      // checks against what a graph with a scale per element (the policy's) needs of the field.
      const profile::BodyField& bf = profile_->body.fields[static_cast<size_t>(obs_body_[k])];
      const double range = bf.range, s = q.scale[e], zp = q.zero_point[e];
      double need = std::max(std::fabs((INT16_MIN - zp) * s), std::fabs((INT16_MAX - zp) * s)) - s;
      if (!uniform) {
        body_need_[k] = std::max(body_need_[k], need);
      } else if (body_need_[k] > 0) {
        need = body_need_[k];
      }
      if (range < need) {
        char buf[96];
        std::snprintf(buf, sizeof buf, "+-%g %s cannot hold ", range, bf.unit);
        std::string msg = "runner.observation[" + std::to_string(k) + "] '" + bf.name +
                          "': body_state range " + buf + g.name + ".input" + std::to_string(input) +
                          "[" + std::to_string(e) + "]'s calibrated range ";
        std::snprintf(buf, sizeof buf, "+-%g %s", need + s, bf.unit);
        *error = msg + buf + " (widen the field's range in the profile)";
        return false;
      }
      if (!make_affine(range / body_state::kFullScale / s, zp, INT16_MIN, INT16_MAX,
                       &in->map[static_cast<size_t>(k)])) {
        *error = std::string(g.name) + ".input" + std::to_string(input) + "[" + std::to_string(e) +
                 "]: scale " + std::to_string(s) + " gives no integer map";
        return false;
      }
      continue;
    }
    const profile::MotorProfile& mp = profile_->motors[static_cast<size_t>(obs_motor_[k])];
    const double d = mp.direction;
    double range = 0, bits = 0, offset = 0;
    switch (obs_field_[k]) {
      case Field::kAct:
      case Field::kBody:
      case Field::kQ:
        range = mp.ranges.p_max;
        bits = mit::kPositionBits;
        offset = mp.offset_rad;
        break;
      case Field::kQd:
        range = mp.ranges.v_max;
        bits = mit::kVelocityBits;
        break;
      case Field::kTau:
        range = mp.ranges.t_max;
        bits = mit::kTorqueBits;
        break;
    }
    // joint = d * (u * 2 range / (2^bits - 1) - range) + offset; model = joint / scale + zp
    const double lsb = 2 * range / (std::ldexp(1.0, static_cast<int>(bits)) - 1);
    const double a = d * lsb / q.scale[e];
    const double b = (offset - d * range) / q.scale[e] + q.zero_point[e];
    if (!make_affine(a, b, INT16_MIN, INT16_MAX, &in->map[static_cast<size_t>(k)])) {
      *error = std::string(g.name) + ".input" + std::to_string(input) + "[" + std::to_string(e) +
               "]: scale " + std::to_string(q.scale[e]) + " gives no integer map";
      return false;
    }
  }
  in->graph = graph;
  in->index = input;
  return true;
}

// Position and torque modes: one action per motor, an affine map onto its p or t field.
bool Runner::configure_actions(const std::vector<std::string>& action_joints,
                               const std::vector<double>& scale, const std::vector<double>& zps,
                               std::string* error) {
  const Model& model = *model_;
  const profile::RobotProfile& profile = *profile_;
  auto fail = [&](const std::string& msg) {
    *error = msg;
    return false;
  };
  const bool torque = action_mode_ == ActionMode::kTorque;
  // The other mode's keys mean the writer and the mode disagree: refuse rather than guess.
  const char* unit = torque ? "nm" : "rad";
  for (const char* key : {"runner.action_offset_rad", "runner.action_scale_rad",
                          "runner.action_offset_nm", "runner.action_scale_nm"}) {
    const bool own = std::string(key).ends_with(unit);
    if (!own && model_find_meta(model, key) != format::kNone) {
      return fail(std::string(key) + " belongs to action mode '" +
                  (torque ? "position" : "torque") + "', the model's runner.action_mode is '" +
                  (torque ? "torque" : "position") + "'");
    }
  }
  const std::string off_key = std::string("runner.action_offset_") + unit;
  const std::string scale_key = std::string("runner.action_scale_") + unit;
  std::vector<double> act_off, act_scale;
  const bool has_off = metadata::read_numbers(model, off_key, &act_off, error);
  if (!error->empty()) return false;
  const bool has_scale = metadata::read_numbers(model, scale_key, &act_scale, error);
  if (!error->empty()) return false;
  if (torque && !has_scale) {
    return fail("runner.action_mode 'torque' needs runner.action_scale_nm (N m per unit action, " +
                std::to_string(action_n_) + " entries)");
  }
  if ((has_off && act_off.size() != static_cast<size_t>(action_n_)) ||
      (has_scale && act_scale.size() != static_cast<size_t>(action_n_))) {
    return fail(off_key + " / " + scale_key + " have " +
                std::to_string(has_off ? act_off.size() : 0) + " / " +
                std::to_string(has_scale ? act_scale.size() : 0) +
                " entries, need one per action (" + std::to_string(action_n_) + ")");
  }
  for (double v : act_off) {
    if (!std::isfinite(v)) return fail(off_key + " has a non-finite entry");
  }
  for (double v : act_scale) {
    if (!std::isfinite(v)) return fail(scale_key + " has a non-finite entry");
  }
  std::array<bool, profile::kMaxMotors> used{};
  for (int k = 0; k < action_n_; ++k) {
    const int i = profile.find_joint(action_joints[static_cast<size_t>(k)]);
    if (i < 0 || used[static_cast<size_t>(i)]) {
      return fail("runner.action[" + std::to_string(k) + "] '" +
                  action_joints[static_cast<size_t>(k)] + "': unknown or repeated joint");
    }
    used[static_cast<size_t>(i)] = true;
    action_motor_[k] = static_cast<int8_t>(i);
    const profile::MotorProfile& mp = profile.motors[static_cast<size_t>(i)];
    const mit::Ranges& r = mp.ranges;
    const bridge::JointLimits lim = bridge::joint_limits(mp);
    const int32_t rlo = p_lo_[static_cast<size_t>(i)], rhi = p_hi_[static_cast<size_t>(i)];

    const double s = scale[static_cast<size_t>(k)], zp = zps[static_cast<size_t>(k)];
    const double d = mp.direction;
    const double off = has_off ? act_off[static_cast<size_t>(k)] : 0.0;
    if (torque) {
      // t_ff = off + scale * a (joint, N m) -> t = d t_ff (motor) -> raw, clamped to the
      // bridge limiter's torque codes (|t| <= torque_limit_nm); kp = kd = 0, v = 0.
      const bridge::RawLimits rl = bridge::raw_limits(mp);
      const double sc = act_scale[static_cast<size_t>(k)];
      const double per_nm = (std::ldexp(1.0, mit::kTorqueBits) - 1) / (2.0 * r.t_max);
      const double a = d * sc * s * per_nm;
      const double b = (d * (off - sc * s * zp) + r.t_max) * per_nm;
      if (!make_affine(a, b, rl.t_lo, rl.t_hi, &action_map_[k])) {
        return fail("action " + std::to_string(k) + ": no integer map for its torque scale");
      }
      continue;
    }
    // action a (real) -> q_des = off + scale * a (joint) -> p = d (q_des - offset) -> raw
    const double off_q = has_off ? off : 0.5 * (double{lim.q_min} + lim.q_max);
    const double sc =
        has_scale ? act_scale[static_cast<size_t>(k)] : 0.5 * (double{lim.q_max} - lim.q_min);
    const double per_rad = (std::ldexp(1.0, mit::kPositionBits) - 1) / (2.0 * r.p_max);
    const double a = d * sc * s * per_rad;
    const double b = (d * (off_q - sc * s * zp - mp.offset_rad) + r.p_max) * per_rad;
    if (!make_affine(a, b, rlo, rhi, &action_map_[k])) {
      return fail("action " + std::to_string(k) + ": no integer map for its scale");
    }
  }

  return true;
}

bool Runner::configure(const Model& model, const profile::RobotProfile& profile,
                       const RunnerOptions& options, std::string* error) {
  error->clear();
  model_ = &model;
  profile_ = &profile;
  const int motors = profile.motor_count;
  auto fail = [&](const std::string& msg) {
    *error = msg;
    return false;
  };

  // ---- graphs and arena ----
  policy_g_ = model_find_graph(model, "policy");
  if (policy_g_ == format::kNone) return fail("model has no 'policy' graph");
  safety_g_ = model_find_graph(model, "safety");
  phi_g_ = model_find_graph(model, "phi");
  controller_g_ = model_find_graph(model, "controller");
  for (uint32_t g : {policy_g_, safety_g_, phi_g_, controller_g_}) {
    if (g == format::kNone) continue;
    const GraphView gv = model_graph(model, g);
    if ((gv.flags & 1u) != 0)
      return fail(std::string("graph '") + gv.name + "' is float (a checkpoint, not a deployable)");
    for (uint32_t i = 0; i < gv.input_count; ++i) {
      if (model_value(model, gv.inputs[i]).dtype != static_cast<uint32_t>(DType::kS16)) {
        return fail(std::string("graph '") + gv.name + "' input " + std::to_string(i) +
                    " is not s16 (runner graphs are 16x8 MLPs)");
      }
    }
    const uint32_t od = model_value(model, gv.outputs[0]).dtype;
    if (od != static_cast<uint32_t>(DType::kS16) && od != static_cast<uint32_t>(DType::kS8)) {
      return fail(std::string("graph '") + gv.name + "' output 0 is neither s16 nor s8");
    }
    if (model_value(model, gv.outputs[0]).elements > kMaxOut) {
      return fail(std::string("graph '") + gv.name + "' output 0 has more than 256 elements");
    }
  }
  if (model.arena_bytes > kMaxArenaBytes) {
    return fail("model asks for an arena of " + std::to_string(model.arena_bytes) +
                " bytes, more than this host allows (" + std::to_string(kMaxArenaBytes) + ")");
  }
  arena_storage_.assign(static_cast<size_t>(model.arena_bytes / 8 + 16), 0);
  uint8_t* base = reinterpret_cast<uint8_t*>(arena_storage_.data());
  uint8_t* aligned = base + ((64 - reinterpret_cast<uintptr_t>(base) % 64) % 64);
  Error err{};
  if (state_init(model, aligned, static_cast<size_t>(model.arena_bytes), options.kernels, &state_,
                 &err) != Status::kOk) {
    return fail(std::string("arena: ") + err.message);
  }

  int64_t period = profile.timing.period_ns;
  metadata::read_int(model, "runner.period_ns", &period, error);
  if (!error->empty()) return false;
  if (period < 100000 || period > 1000000000) {
    return fail("runner.period_ns " + std::to_string(period) + " outside [100 us, 1 s]");
  }
  period_ns_ = period;

  // The action mode first: in servo mode runner.action names the servos, whose activations the
  // observation may hold ("act:NAME").
  std::vector<std::string> mode_meta;
  action_mode_ = ActionMode::kPosition;
  if (metadata::read_strings(model, "runner.action_mode", &mode_meta, error)) {
    if (mode_meta.size() != 1 ||
        (mode_meta[0] != "position" && mode_meta[0] != "torque" && mode_meta[0] != "servo")) {
      return fail("runner.action_mode '" + (mode_meta.empty() ? std::string() : mode_meta[0]) +
                  "': expected 'position', 'torque' or 'servo'");
    }
    if (mode_meta[0] == "torque") action_mode_ = ActionMode::kTorque;
    if (mode_meta[0] == "servo") action_mode_ = ActionMode::kServo;
  } else if (!error->empty()) {
    return false;
  }
  std::vector<std::string> action_joints;
  if (!metadata::read_strings(model, "runner.action", &action_joints, error)) {
    if (!error->empty()) return false;
    if (action_mode_ == ActionMode::kServo)
      return fail("runner.action_mode 'servo' needs runner.action (the servos' names)");
    for (int i = 0; i < motors; ++i) action_joints.push_back(profile.motors[i].joint);
  }
  const bool servo = action_mode_ == ActionMode::kServo;

  // ---- observation layout ----
  std::vector<std::string> layout;
  if (!metadata::read_strings(model, "runner.observation", &layout, error)) {
    if (!error->empty()) return false;
    for (int i = 0; i < motors; ++i) layout.push_back(std::string("q:") + profile.motors[i].joint);
    for (int i = 0; i < motors; ++i) layout.push_back(std::string("qd:") + profile.motors[i].joint);
  }
  if (layout.empty() || layout.size() > kMaxObs)
    return fail("runner.observation: 1 to 256 entries");
  obs_n_ = static_cast<int>(layout.size());
  std::vector<std::string> units;
  if (!metadata::read_strings(model, "runner.observation_unit", &units, error)) {
    if (!error->empty()) return false;
  } else if (units.size() != layout.size()) {
    return fail("runner.observation_unit has " + std::to_string(units.size()) +
                " entries, runner.observation " + std::to_string(layout.size()));
  }
  body_n_ = 0;
  body_need_.fill(0.0);
  const profile::BodyStateNode& body = profile.body;
  for (int k = 0; k < obs_n_; ++k) {
    const std::string& e = layout[static_cast<size_t>(k)];
    const std::string where = "runner.observation[" + std::to_string(k) + "] '" + e + "'";
    const std::string unit = units.empty() ? std::string() : units[static_cast<size_t>(k)];
    const size_t colon = e.find(':');
    const std::string f = colon == std::string::npos ? e : e.substr(0, colon);
    const std::string joint = colon == std::string::npos ? std::string() : e.substr(colon + 1);
    const int j = (f == "q" || f == "qd" || f == "tau") ? profile.find_joint(joint) : -1;
    if (j >= 0) {
      obs_field_[k] = f == "q" ? Field::kQ : (f == "qd" ? Field::kQd : Field::kTau);
      obs_motor_[k] = static_cast<int8_t>(j);
      const char* want = f == "q" ? "rad" : (f == "qd" ? "rad/s" : "N m");
      if (!unit.empty() && unit != want) {
        return fail(where + ": runner.observation_unit says '" + unit +
                    "', motor feedback gives '" + want + "'");
      }
      continue;
    }
    if (servo && f == "act") {
      const auto it = std::find(action_joints.begin(), action_joints.end(), joint);
      if (it == action_joints.end())
        return fail(where + ": no servo of that name in runner.action");
      obs_field_[k] = Field::kAct;
      obs_servo_[k] = static_cast<int8_t>(it - action_joints.begin());
      obs_motor_[k] = 0;
      continue;
    }
    const int bi = body.present ? body.find_field(e) : -1;
    if (bi < 0) {
      return fail(where + ": neither a motor's feedback (q, qd, tau of profile '" + profile.name +
                  "''s motors)" + (servo ? ", a servo's act (runner.action)" : "") +
                  " nor a field of its body_state node" +
                  (body.present ? "" : " (the profile has none)") +
                  ", so the runner cannot source it");
    }
    const profile::BodyField& bf = body.fields[static_cast<size_t>(bi)];
    if (!unit.empty() && unit != bf.unit) {
      return fail(where + ": runner.observation_unit says '" + unit +
                  "', the profile's body_state field gives '" + bf.unit + "'");
    }
    obs_field_[k] = Field::kBody;
    obs_body_[k] = static_cast<int8_t>(bi);
    obs_motor_[k] = 0;
    ++body_n_;
  }

  // ---- policy ----
  const GraphView pg = model_graph(model, policy_g_);
  const uint64_t in0 = model_value(model, pg.inputs[0]).elements;
  Quant zq;
  if (pg.input_count == 2) {
    policy_concat_ = false;
    if (in0 != static_cast<uint64_t>(obs_n_)) {
      return fail("observation: policy.input0 has " + std::to_string(in0) +
                  " elements, the layout gives " + std::to_string(obs_n_) +
                  " (runner.observation or the profile's " + std::to_string(motors) +
                  " motors x q, qd)");
    }
    const uint64_t zn = model_value(model, pg.inputs[1]).elements;
    skill_n_ = static_cast<int>(zn);
    if (!get_quant(model, "policy", "input", 1, zn, &zq, error)) return false;
    policy_obs_.index = 0;
    if (!bind_obs(policy_g_, 0, &policy_obs_, error)) return false;
  } else if (pg.input_count == 1) {
    policy_concat_ = true;
    if (in0 <= static_cast<uint64_t>(obs_n_)) {
      return fail("observation: policy.input0 has " + std::to_string(in0) +
                  " elements, not more than the layout's " + std::to_string(obs_n_));
    }
    skill_n_ = static_cast<int>(in0) - obs_n_;
    Quant all;
    if (!get_quant(model, "policy", "input", 0, in0, &all, error)) return false;
    zq.scale.assign(all.scale.begin() + obs_n_, all.scale.end());
    zq.zero_point.assign(all.zero_point.begin() + obs_n_, all.zero_point.end());
    policy_obs_.index = 0;
    if (!bind_obs(policy_g_, 0, &policy_obs_, error)) return false;
  } else {
    return fail("policy graph has " + std::to_string(pg.input_count) +
                " inputs; expected (obs, z) or one obs+z input");
  }
  int64_t meta_d = 0;
  if (metadata::read_int(model, "runner.skill_dim", &meta_d, error) && meta_d != skill_n_) {
    return fail("runner.skill_dim is " + std::to_string(meta_d) +
                " but the policy's skill input has " + std::to_string(skill_n_) + " elements");
  }
  if (!error->empty()) return false;
  if (skill_n_ < 1 || skill_n_ > kMaxSkill) return fail("skill dimension must be 1..64");
  for (int k = 0; k < skill_n_; ++k) {
    z_recip_[k] = std::llround(256.0 / zq.scale[static_cast<size_t>(k)]);
    z_zp_[k] = static_cast<int32_t>(zq.zero_point[static_cast<size_t>(k)]);
    if (z_recip_[k] < 1 || z_recip_[k] > (int64_t{1} << 32))
      return fail("policy skill input scale out of range");
  }
  auto quantize_skill = [&](const std::vector<double>& z, std::array<int16_t, kMaxSkill>* out) {
    for (int k = 0; k < skill_n_; ++k) {
      const double q = std::round(z[static_cast<size_t>(k)] / zq.scale[static_cast<size_t>(k)]) +
                       zq.zero_point[static_cast<size_t>(k)];
      (*out)[static_cast<size_t>(k)] =
          sat16(static_cast<int64_t>(std::clamp(q, -40000.0, 40000.0)));
    }
  };

  // named skills: runner.skill_names (n strings) and runner.skills (n x D reals, row-major)
  std::vector<std::string> names;
  std::vector<double> table;
  if (!metadata::read_strings(model, "runner.skill_names", &names, error) && !error->empty())
    return false;
  if (!names.empty()) {
    if (!metadata::read_numbers(model, "runner.skills", &table, error) ||
        table.size() != names.size() * static_cast<size_t>(skill_n_)) {
      if (error->empty())
        *error = "runner.skills must hold " + std::to_string(names.size()) + " x " +
                 std::to_string(skill_n_) + " values for runner.skill_names";
      return false;
    }
    for (double v : table) {
      if (!std::isfinite(v)) return fail("runner.skills has a non-finite value");
    }
  }
  auto named = [&](const std::string& n, std::vector<double>* z) {
    for (size_t r = 0; r < names.size(); ++r) {
      if (names[r] == n) {
        z->assign(
            table.begin() + static_cast<std::ptrdiff_t>(r * static_cast<size_t>(skill_n_)),
            table.begin() + static_cast<std::ptrdiff_t>((r + 1) * static_cast<size_t>(skill_n_)));
        return true;
      }
    }
    return false;
  };

  for (double v : options.goal) {
    if (!std::isfinite(v)) return fail("--goal has a non-finite value");
  }
  mode_ = options.mode;
  std::vector<double> z(static_cast<size_t>(skill_n_), 0.0);
  if (mode_ == SkillMode::kFixed) {
    if (!options.skill_name.empty()) {
      if (!named(options.skill_name, &z)) {
        std::string list;
        for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
        return fail("--skill " + options.skill_name + ": the model names no such skill (has: " +
                    (list.empty() ? "none" : list) + ")");
      }
    } else if (!options.skill.empty()) {
      if (options.skill.size() != static_cast<size_t>(skill_n_)) {
        return fail("--skill has " + std::to_string(options.skill.size()) +
                    " values, the policy's skill dimension is " + std::to_string(skill_n_));
      }
      z = options.skill;
      for (double v : z) {
        if (!std::isfinite(v)) return fail("--skill has a non-finite value");
      }
    }
  }
  quantize_skill(z, &z_fixed_);
  z_ = z_fixed_;

  // ---- actions -> commands ----
  const ValueView av = model_value(model, pg.outputs[0]);
  action_n_ = static_cast<int>(av.elements);
  Quant aq;
  if (!get_quant(model, "policy", "output", 0, av.elements, &aq, error)) return false;
  // Every motor's damping and position codes, through the bridge's limiter (configure only).
  for (int i = 0; i < motors; ++i) {
    const profile::MotorProfile& mp = profile.motors[static_cast<size_t>(i)];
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
    if (action_mode_ != ActionMode::kPosition) {
      hold_[static_cast<size_t>(i)] = damp_[static_cast<size_t>(i)];
      hold_[static_cast<size_t>(i)].kd = 0;
    }
  }
  if (servo) {
    for (const char* key : {"runner.action_offset_rad", "runner.action_scale_rad",
                            "runner.action_offset_nm", "runner.action_scale_nm"}) {
      if (model_find_meta(model, key) != format::kNone)
        return fail(std::string(key) + " does not apply to runner.action_mode 'servo'");
    }
    if (action_joints.size() != static_cast<size_t>(action_n_)) {
      return fail("policy.output0 has " + std::to_string(action_n_) + " actions, runner.action " +
                  std::to_string(action_joints.size()) + " servos");
    }
    if (period_ns_ % profile.timing.period_ns != 0) {
      return fail("runner.period_ns " + std::to_string(period_ns_) +
                  " is not a multiple of the profile period " +
                  std::to_string(profile.timing.period_ns) +
                  " (servos are computed every bridge period)");
    }
    if (!servo_.configure(model, profile, action_joints, aq.scale, aq.zero_point,
                          profile.timing.period_ns, error)) {
      return false;
    }
  }
  if (!servo) {  // one action per motor
    if (action_n_ != motors || action_joints.size() != static_cast<size_t>(motors)) {
      return fail("policy.output0 has " + std::to_string(action_n_) + " actions but profile '" +
                  profile.name + "' has " + std::to_string(motors) + " motors" +
                  (action_joints.size() != static_cast<size_t>(motors)
                       ? " (runner.action lists " + std::to_string(action_joints.size()) + ")"
                       : ""));
    }
    if (!configure_actions(action_joints, aq.scale, aq.zero_point, error)) return false;
  }

  // ---- safety ----
  monitor_.configure({});
  if (safety_g_ != format::kNone) {
    const GraphView sg = model_graph(model, safety_g_);
    if (sg.input_count == 2) {
      safety_concat_ = false;
      for (uint32_t i = 0; i < 2; ++i) {
        if (model_value(model, sg.inputs[i]).elements != static_cast<uint64_t>(obs_n_)) {
          return fail("safety.input" + std::to_string(i) + " has " +
                      std::to_string(model_value(model, sg.inputs[i]).elements) +
                      " elements, the observation " + std::to_string(obs_n_));
        }
      }
      safety_s_.index = 0;
      safety_s2_.index = 0;
      if (!bind_obs(safety_g_, 0, &safety_s_, error) || !bind_obs(safety_g_, 1, &safety_s2_, error))
        return false;
      safety_s2_.index = 1;
    } else if (sg.input_count == 1 &&
               model_value(model, sg.inputs[0]).elements == 2 * static_cast<uint64_t>(obs_n_)) {
      safety_concat_ = true;
      safety_s_.index = 0;
      if (!bind_obs(safety_g_, 0, &safety_s_, error)) return false;
      Input tmp;
      tmp.index = static_cast<uint32_t>(obs_n_);
      if (!bind_obs(safety_g_, 0, &tmp, error)) return false;
      safety_s2_ = tmp;
      safety_s2_.index = 0;
    } else {
      return fail("safety graph must take (s, s') as two inputs of " + std::to_string(obs_n_) +
                  " elements or one of " + std::to_string(2 * obs_n_));
    }
    Quant sq;
    if (!get_quant(model, "safety", "output", 0, model_value(model, sg.outputs[0]).elements, &sq,
                   error))
      return false;
    score_scale_ = sq.scale[0];
    score_zp_ = sq.zero_point[0];
    trip_real_ = 0.5;
    metadata::read_real(model, "runner.safety_threshold", &trip_real_, error);
    recover_real_ = trip_real_ + 0.1;
    metadata::read_real(model, "runner.safety_recover", &recover_real_, error);
    int64_t window = 10;
    metadata::read_int(model, "runner.safety_window", &window, error);
    if (!error->empty()) return false;
    if (window < 1 || window > SafetyMonitor::kMaxWindow)
      return fail("runner.safety_window must be 1..256");
    if (!(recover_real_ >= trip_real_))
      return fail("runner.safety_recover must be >= runner.safety_threshold");
    // A threshold at or below the lowest score the output can represent (-inf, say) would
    // switch the monitor off without a word. One above the highest is fail-safe (the fallback
    // from the first full window on) and stays allowed; so does a recover level never reached.
    const bool s8 = model_value(model, sg.outputs[0]).dtype == static_cast<uint32_t>(DType::kS8);
    const double lo = ((s8 ? INT8_MIN : INT16_MIN) - score_zp_) * score_scale_;
    if (!(trip_real_ > lo) || !std::isfinite(trip_real_) || !std::isfinite(recover_real_)) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "runner.safety_threshold %g (recover %g) is not a finite level above the "
                    "lowest score the output represents (%g): the monitor could never trip",
                    trip_real_, recover_real_, lo);
      return fail(buf);
    }
    MonitorConfig mc;
    mc.window = static_cast<int>(window);
    mc.trip_q = static_cast<int32_t>(
        std::clamp(std::ceil(trip_real_ / score_scale_ + score_zp_), -65536.0, 65536.0));
    mc.recover_q = static_cast<int32_t>(
        std::clamp(std::ceil(recover_real_ / score_scale_ + score_zp_), -65536.0, 65536.0));
    monitor_.configure(mc);
    std::vector<std::string> fb;
    fallback_damp_ = true;
    if (metadata::read_strings(model, "runner.safety_fallback", &fb, error) && !fb.empty() &&
        fb[0] != "damp") {
      std::vector<double> zf;
      if (!named(fb[0], &zf))
        return fail("runner.safety_fallback '" + fb[0] + "' is neither 'damp' nor a named skill");
      quantize_skill(zf, &z_fallback_);
      fallback_damp_ = false;
    }
    if (!error->empty()) return false;
  }

  // ---- goal (phi) ----
  if (mode_ == SkillMode::kGoal) {
    if (phi_g_ == format::kNone) return fail("--goal needs a 'phi' graph in the model");
    const GraphView fg = model_graph(model, phi_g_);
    if (fg.input_count != 1 ||
        model_value(model, fg.inputs[0]).elements != static_cast<uint64_t>(obs_n_)) {
      return fail("phi graph must take one input of " + std::to_string(obs_n_) +
                  " elements (the observation)");
    }
    const uint64_t pn = model_value(model, fg.outputs[0]).elements;
    if (pn != static_cast<uint64_t>(skill_n_)) {
      return fail("phi.output0 has " + std::to_string(pn) + " elements, the skill dimension is " +
                  std::to_string(skill_n_));
    }
    phi_n_ = static_cast<int>(pn);
    phi_s_.index = 0;
    if (!bind_obs(phi_g_, 0, &phi_s_, error)) return false;
    Quant in_q, out_q;
    if (!get_quant(model, "phi", "input", 0, static_cast<uint64_t>(obs_n_), &in_q, error))
      return false;
    if (!get_quant(model, "phi", "output", 0, pn, &out_q, error)) return false;
    const double smax = *std::max_element(out_q.scale.begin(), out_q.scale.end());
    for (int k = 0; k < phi_n_; ++k)
      phi_weight_[k] =
          static_cast<int32_t>(std::lround(out_q.scale[static_cast<size_t>(k)] / smax * 1024.0));
    std::vector<double> idx = {0, 1};
    metadata::read_numbers(model, "runner.goal_indices", &idx, error);
    if (!error->empty()) return false;
    if (options.goal.size() != idx.size()) {
      return fail("--goal has " + std::to_string(options.goal.size()) +
                  " values, the model's runner.goal_indices " + std::to_string(idx.size()));
    }
    goal_n_ = static_cast<int>(idx.size());
    for (int k = 0; k < goal_n_; ++k) {
      const double ix = idx[static_cast<size_t>(k)];
      if (!(ix >= 0 && ix < obs_n_) || ix != std::floor(ix))  // NaN fails both comparisons
        return fail("runner.goal_indices[" + std::to_string(k) +
                    "] is not an index into the observation");
      goal_index_[k] = static_cast<int>(ix);
      const size_t e = static_cast<size_t>(ix);
      goal_q_[k] = sat16(static_cast<int64_t>(std::clamp(
          std::round(options.goal[static_cast<size_t>(k)] / in_q.scale[e]) + in_q.zero_point[e],
          -40000.0, 40000.0)));
    }
  }

  // ---- controller ----
  if (mode_ == SkillMode::kController) {
    if (controller_g_ == format::kNone)
      return fail("--controller needs a 'controller' graph in the model");
    const GraphView cg = model_graph(model, controller_g_);
    const uint64_t cin = cg.input_count == 1 ? model_value(model, cg.inputs[0]).elements : 0;
    if (cg.input_count != 1 || cin < static_cast<uint64_t>(obs_n_) ||
        cin > static_cast<uint64_t>(obs_n_ + kMaxGoal) ||
        model_value(model, cg.outputs[0]).elements != static_cast<uint64_t>(skill_n_)) {
      return fail("controller graph must map the observation (" + std::to_string(obs_n_) +
                  "), then up to " + std::to_string(kMaxGoal) + " goal values, to a skill (" +
                  std::to_string(skill_n_) + ")");
    }
    // A goal-conditioned controller (the trainer's: input obs ++ goal) steers to --goal.
    controller_goal_n_ = static_cast<int>(cin) - obs_n_;
    if (options.goal.size() != static_cast<size_t>(controller_goal_n_)) {
      return fail(controller_goal_n_ == 0
                      ? "this controller takes no goal: --goal does not apply"
                      : "the controller takes a goal of " + std::to_string(controller_goal_n_) +
                            " values after the observation: pass --goal with " +
                            std::to_string(controller_goal_n_) + " values");
    }
    controller_s_.index = 0;
    if (!bind_obs(controller_g_, 0, &controller_s_, error)) return false;
    if (controller_goal_n_ > 0) {
      Quant gq;
      if (!get_quant(model, "controller", "input", 0, cin, &gq, error)) return false;
      for (int k = 0; k < controller_goal_n_; ++k) {
        const size_t e = static_cast<size_t>(obs_n_ + k);
        controller_goal_q_[static_cast<size_t>(k)] = sat16(static_cast<int64_t>(std::clamp(
            std::round(options.goal[static_cast<size_t>(k)] / gq.scale[e]) + gq.zero_point[e],
            -40000.0, 40000.0)));
      }
    }
    Quant cq;
    if (!get_quant(model, "controller", "output", 0, static_cast<uint64_t>(skill_n_), &cq, error))
      return false;
    for (int k = 0; k < skill_n_; ++k) {
      const double a = cq.scale[static_cast<size_t>(k)] / zq.scale[static_cast<size_t>(k)];
      const double b =
          zq.zero_point[static_cast<size_t>(k)] - cq.zero_point[static_cast<size_t>(k)] * a;
      if (!make_affine(a, b, INT16_MIN, INT16_MAX, &controller_map_[k]))
        return fail("controller output scale gives no integer map");
    }
    int64_t k_int = 50;
    metadata::read_int(model, "runner.controller_interval", &k_int, error);
    if (!error->empty()) return false;
    if (k_int < 1 || k_int > 100000) return fail("runner.controller_interval must be 1..100000");
    controller_interval_ = static_cast<int>(k_int);
  }

  counters_ = {};
  have_prev_ = false;
  servo_damp_ = false;
  prev_act_.fill(0);
  decision_count_ = decision_head_ = 0;
  return true;
}

void Runner::map_obs(const mit::ReplyRaw* fb, const int16_t* body, const int32_t* act,
                     const Input& in, int16_t* out) const {
  for (int k = 0; k < obs_n_; ++k) {
    int32_t u = 0;
    if (obs_field_[k] == Field::kAct) {
      u = act[obs_servo_[k]] >> (kActFracBits - 16);
    } else if (obs_field_[k] == Field::kBody) {
      u = body[obs_body_[k]];
    } else {
      const mit::ReplyRaw& r = fb[obs_motor_[k]];
      u = obs_field_[k] == Field::kQ ? r.p : (obs_field_[k] == Field::kQd ? r.v : r.t);
    }
    out[k] = static_cast<int16_t>(in.map[static_cast<size_t>(k)].apply(u));
  }
}

namespace {
int32_t read_out(const Model& m, const State& s, uint32_t graph, uint32_t e) {
  const ValueView v = model_value(m, model_graph(m, graph).outputs[0]);
  const void* p = graph_output(m, s, graph, 0);
  if (v.dtype == static_cast<uint32_t>(DType::kS8)) return static_cast<const int8_t*>(p)[e];
  return static_cast<const int16_t*>(p)[e];
}
}  // namespace

void Runner::run_policy(const int16_t* z) {
  auto* in0 = static_cast<int16_t*>(graph_input(*model_, state_, policy_g_, 0));
  std::memcpy(in0, obs_.data(), sizeof(int16_t) * static_cast<size_t>(obs_n_));
  int16_t* zin = policy_concat_ ? in0 + obs_n_
                                : static_cast<int16_t*>(graph_input(*model_, state_, policy_g_, 1));
  std::memcpy(zin, z, sizeof(int16_t) * static_cast<size_t>(skill_n_));
  graph_run(*model_, state_, policy_g_);
  for (int k = 0; k < action_n_; ++k)
    action_[k] =
        static_cast<int16_t>(read_out(*model_, state_, policy_g_, static_cast<uint32_t>(k)));
}

void Runner::select_goal_skill() {
  std::array<int32_t, kMaxSkill> phi_s{};
  auto* in = static_cast<int16_t*>(graph_input(*model_, state_, phi_g_, 0));
  map_obs(prev_.data(), prev_body_.data(), prev_act_.data(), phi_s_,
          in);  // prev_ holds this step's feedback (see step())
  graph_run(*model_, state_, phi_g_);
  for (int k = 0; k < phi_n_; ++k)
    phi_s[k] = read_out(*model_, state_, phi_g_, static_cast<uint32_t>(k));
  in = static_cast<int16_t*>(graph_input(*model_, state_, phi_g_, 0));
  map_obs(prev_.data(), prev_body_.data(), prev_act_.data(), phi_s_, in);
  for (int k = 0; k < goal_n_; ++k) in[goal_index_[k]] = goal_q_[k];
  graph_run(*model_, state_, phi_g_);
  // z = normalise(phi(g) - phi(s)) with the output scales folded in as weights
  std::array<int64_t, kMaxSkill> e{};
  uint64_t norm2 = 0;
  for (int k = 0; k < phi_n_; ++k) {
    e[k] = int64_t{read_out(*model_, state_, phi_g_, static_cast<uint32_t>(k)) - phi_s[k]} *
           phi_weight_[k];
    norm2 += static_cast<uint64_t>(e[k] * e[k]);
  }
  const int64_t norm = static_cast<int64_t>(isqrt64(norm2));
  if (norm == 0) {
    ++counters_.goal_reached;
    return;
  }
  for (int k = 0; k < skill_n_; ++k) {
    z_[k] = sat16(round_div(e[k] * z_recip_[k], norm * 256) + z_zp_[k]);
  }
}

void Runner::select_controller_skill() {
  auto* in = static_cast<int16_t*>(graph_input(*model_, state_, controller_g_, 0));
  map_obs(prev_.data(), prev_body_.data(), prev_act_.data(), controller_s_, in);
  for (int k = 0; k < controller_goal_n_; ++k) in[obs_n_ + k] = controller_goal_q_[k];
  graph_run(*model_, state_, controller_g_);
  for (int k = 0; k < skill_n_; ++k) {
    z_[k] = static_cast<int16_t>(controller_map_[k].apply(
        read_out(*model_, state_, controller_g_, static_cast<uint32_t>(k))));
  }
}

void Runner::push_decision(Decision d) {
  const int slot = (decision_head_ + decision_count_) % kDecisionCapacity;
  decisions_[static_cast<size_t>(slot)] = {counters_.steps, d, monitor_.mean()};
  if (decision_count_ < kDecisionCapacity) {
    ++decision_count_;
  } else {
    decision_head_ = (decision_head_ + 1) % kDecisionCapacity;  // oldest lost
  }
}

bool Runner::pop_decision(DecisionRecord* out) {
  if (decision_count_ == 0) return false;
  *out = decisions_[static_cast<size_t>(decision_head_)];
  decision_head_ = (decision_head_ + 1) % kDecisionCapacity;
  --decision_count_;
  return true;
}

mit::CommandRaw Runner::damping(int i, const mit::ReplyRaw& feedback) const {
  mit::CommandRaw c = damp_[static_cast<size_t>(i)];
  c.p = std::clamp(feedback.p, p_lo_[static_cast<size_t>(i)], p_hi_[static_cast<size_t>(i)]);
  return c;
}

void Runner::step(const mit::ReplyRaw* feedback, const int16_t* body, mit::CommandRaw* out) {
  const int motors = profile_->motor_count;
  if (body_n_ > 0 && body == nullptr) {
    // Callers wait for a sample; should one not be there, nothing is known about the base.
    for (int i = 0; i < motors; ++i) out[i] = damping(i, feedback[i]);
    ++counters_.body_missing;
    ++counters_.steps;
    servo_damp_ = true;
    return;
  }
  const int32_t* act = servo_.act();
  // 1. feedback, body state and servo activations -> observation
  map_obs(feedback, body, act, policy_obs_, obs_.data());

  // 2. safety score of the last transition (s, s'), then the monitor
  if (safety_g_ != format::kNone && have_prev_) {
    auto* s = static_cast<int16_t*>(graph_input(*model_, state_, safety_g_, 0));
    map_obs(prev_.data(), prev_body_.data(), prev_act_.data(), safety_s_, s);
    int16_t* s2 = safety_concat_
                      ? s + obs_n_
                      : static_cast<int16_t*>(graph_input(*model_, state_, safety_g_, 1));
    map_obs(feedback, body, act, safety_s2_, s2);
    graph_run(*model_, state_, safety_g_);
    score_ = read_out(*model_, state_, safety_g_, 0);
    if (monitor_.update(score_)) {
      push_decision(monitor_.mode() == MonitorMode::kFallback ? Decision::kTrip
                                                              : Decision::kRecover);
    }
  }
  std::copy(feedback, feedback + motors, prev_.begin());
  if (body_n_ > 0) std::copy(body, body + profile_->body.field_count(), prev_body_.begin());
  std::copy(act, act + servo_.count(), prev_act_.begin());
  have_prev_ = true;

  // 3. skill selection (or the fallback)
  const bool fallback = monitor_.mode() == MonitorMode::kFallback;
  if (fallback) {
    ++counters_.fallback_steps;
    if (fallback_damp_) {
      for (int i = 0; i < motors; ++i) out[i] = damping(i, feedback[i]);
      ++counters_.steps;
      servo_damp_ = true;
      return;
    }
  } else if (mode_ == SkillMode::kGoal) {
    select_goal_skill();
  } else if (mode_ == SkillMode::kController) {
    if (counters_.steps % static_cast<uint64_t>(controller_interval_) == 0)
      select_controller_skill();
  } else {
    z_ = z_fixed_;
  }

  // 4. policy, 5. actions -> limited command fields
  run_policy(fallback ? z_fallback_.data() : z_.data());
  servo_damp_ = false;
  if (action_mode_ == ActionMode::kServo) {
    counters_.clamped += static_cast<uint64_t>(servo_.set_ctrl(action_.data()));
    servo_commands(feedback, out);
    ++counters_.steps;
    return;
  }
  const bool torque = action_mode_ == ActionMode::kTorque;
  for (int k = 0; k < action_n_; ++k) {
    const int i = action_motor_[k];
    const AffineMap& m = action_map_[k];
    const int64_t raw = (int64_t{action_[k]} * m.mul + m.add) >> m.shift;
    if (raw < m.lo || raw > m.hi) ++counters_.clamped;
    if (torque) {
      out[i] = torque_command(i, feedback[i], static_cast<uint16_t>(m.apply(action_[k])));
    } else {
      out[i] = hold_[static_cast<size_t>(i)];
      out[i].p = static_cast<uint16_t>(m.apply(action_[k]));
    }
  }
  ++counters_.steps;
}

mit::CommandRaw Runner::torque_command(int i, const mit::ReplyRaw& feedback, uint16_t t) const {
  mit::CommandRaw c = hold_[static_cast<size_t>(i)];
  // kp = 0: p only has to be a code inside the limits; the measured one says "no target".
  c.p = std::clamp(feedback.p, p_lo_[static_cast<size_t>(i)], p_hi_[static_cast<size_t>(i)]);
  c.t = t;
  return c;
}

void Runner::servo_commands(const mit::ReplyRaw* feedback, mit::CommandRaw* out) {
  counters_.clamped += static_cast<uint64_t>(servo_.tick(feedback, servo_t_.data()));
  for (int i = 0; i < profile_->motor_count; ++i)
    out[i] = torque_command(i, feedback[i], servo_t_[static_cast<size_t>(i)]);
}

void Runner::servo_tick(const mit::ReplyRaw* feedback, mit::CommandRaw* out) {
  if (action_mode_ != ActionMode::kServo) return;
  if (!servo_damp_) {
    servo_commands(feedback, out);
    return;
  }
  // act keeps following the last ctrl (it is the servos' state, not a command); damping goes out
  servo_.tick(feedback, servo_t_.data());
  for (int i = 0; i < profile_->motor_count; ++i) out[i] = damping(i, feedback[i]);
}

std::string Runner::describe() const {
  char buf[512];
  const char* mode =
      mode_ == SkillMode::kFixed ? "fixed" : (mode_ == SkillMode::kGoal ? "goal" : "controller");
  char body[48] = "";
  if (body_n_ > 0) std::snprintf(body, sizeof body, " (%d from the body state)", body_n_);
  std::snprintf(buf, sizeof buf,
                "period %lld us, observation %d%s, skill %d (%s), actions %d (%s), safety %s",
                static_cast<long long>(period_ns_ / 1000), obs_n_, body, skill_n_, mode, action_n_,
                action_mode_ == ActionMode::kTorque
                    ? "torque"
                    : (action_mode_ == ActionMode::kServo ? "servo" : "position"),
                safety_g_ == format::kNone ? "none" : "");
  std::string s = buf;
  if (safety_g_ != format::kNone) {
    std::snprintf(buf, sizeof buf,
                  "window %d, trip < %.3f (q %d), recover >= %.3f (q %d), fallback %s",
                  monitor_.config().window, trip_real_, monitor_.config().trip_q, recover_real_,
                  monitor_.config().recover_q, fallback_damp_ ? "damp" : "skill");
    s += buf;
  }
  (void)field_name;
  return s;
}

}  // namespace dodont::runner
