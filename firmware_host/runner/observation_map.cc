// Observation map: the layout's sources (configure), each graph input's integer maps (bind) and
// the step-time map from raw feedback, body state and servo activations to s16 codes.
#include "runner/observation_map.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dodont/metadata.h"
#include "runner/servo_model.h"

namespace dodont::runner {

bool ObservationMap::configure(const Model& model, const profile::RobotProfile& profile,
                               const std::vector<std::string>* servos, std::string* error) {
  error->clear();
  profile_ = &profile;
  const int motors = profile.motor_count;
  std::vector<std::string> layout;
  if (!metadata::read_strings(model, runner_keys::kObservation.name, &layout, error)) {
    if (!error->empty()) return false;
    for (int i = 0; i < motors; ++i) layout.push_back(std::string("q:") + profile.motors[i].joint);
    for (int i = 0; i < motors; ++i) layout.push_back(std::string("qd:") + profile.motors[i].joint);
  }
  static_assert(runner_keys::kObservation.hi == kMaxObs);
  if (layout.empty() || layout.size() > kMaxObs) {
    *error = std::string(runner_keys::kObservation.name) + ": 1 to 256 entries";
    return false;
  }
  n_ = static_cast<int>(layout.size());
  std::vector<std::string> units;
  if (!metadata::read_strings(model, runner_keys::kObservationUnit.name, &units, error)) {
    if (!error->empty()) return false;
  } else if (units.size() != layout.size()) {
    *error = std::string(runner_keys::kObservationUnit.name) + " has " +
             std::to_string(units.size()) + std::string(" entries, ") +
             runner_keys::kObservation.name + " " + std::to_string(layout.size());
    return false;
  }
  body_n_ = 0;
  body_need_.fill(0.0);
  servo_n_ = servos != nullptr ? static_cast<int>(servos->size()) : 0;
  for (int k = 0; k < n_; ++k) {
    const std::string unit = units.empty() ? std::string() : units[static_cast<size_t>(k)];
    if (!source(k, layout[static_cast<size_t>(k)], unit, servos, error)) return false;
  }
  return true;
}

// Element k of the layout: a motor's q / qd / tau, a servo's act (servo mode), else a field of
// the body-state node; a unit, when given, must be the one the source gives.
bool ObservationMap::source(int k, const std::string& e, const std::string& unit,
                            const std::vector<std::string>* servos, std::string* error) {
  const profile::RobotProfile& profile = *profile_;
  const profile::BodyStateNode& body = profile.body;
  const bool servo = servos != nullptr;
  const auto ks = static_cast<size_t>(k);
  const std::string where =
      std::string(runner_keys::kObservation.name) + "[" + std::to_string(k) + "] '" + e + "'";
  const size_t colon = e.find(':');
  const std::string f = colon == std::string::npos ? e : e.substr(0, colon);
  const std::string joint = colon == std::string::npos ? std::string() : e.substr(colon + 1);
  const int j = (f == "q" || f == "qd" || f == "tau") ? profile.find_joint(joint) : -1;
  if (j >= 0) {
    field_[ks] = f == "q" ? Field::kQ : (f == "qd" ? Field::kQd : Field::kTau);
    motor_[ks] = static_cast<int8_t>(j);
    const char* want = f == "q" ? "rad" : (f == "qd" ? "rad/s" : "N m");
    if (!unit.empty() && unit != want) {
      *error = where + ": " + runner_keys::kObservationUnit.name + " says '" + unit +
               "', motor feedback gives '" + want + "'";
      return false;
    }
    return true;
  }
  if (servo && f == "act") {
    const auto it = std::find(servos->begin(), servos->end(), joint);
    if (it == servos->end()) {
      *error = where + ": no servo of that name in " + runner_keys::kAction.name;
      return false;
    }
    field_[ks] = Field::kAct;
    servo_[ks] = static_cast<int8_t>(it - servos->begin());
    motor_[ks] = 0;
    return true;
  }
  const int bi = body.present ? body.find_field(e) : -1;
  if (bi < 0) {
    *error = where + ": neither a motor's feedback (q, qd, tau of profile '" + profile.name +
             "''s motors)" +
             (servo ? std::string(", a servo's act (") + runner_keys::kAction.name + ")" : "") +
             " nor a field of its body_state node" +
             (body.present ? "" : " (the profile has none)") + ", so the runner cannot source it";
    return false;
  }
  const profile::BodyField& bf = body.fields[static_cast<size_t>(bi)];
  if (!unit.empty() && unit != bf.unit) {
    *error = where + ": " + runner_keys::kObservationUnit.name + " says '" + unit +
             "', the profile's body_state field gives '" + bf.unit + "'";
    return false;
  }
  field_[ks] = Field::kBody;
  body_[ks] = static_cast<int8_t>(bi);
  motor_[ks] = 0;
  ++body_n_;
  return true;
}

bool ObservationMap::bind(const Model& model, uint32_t graph, uint32_t input, uint32_t offset,
                          ObsInput* in, std::string* error) {
  // graph input `input` holds n_ elements starting at element `offset`
  const GraphView g = model_graph(model, graph);
  const ValueView v = model_value(model, g.inputs[input]);
  Quant q;
  if (!get_quant(model, g.name, "input", input, v.elements, &q, error)) return false;
  bool uniform = v.elements > 1;
  for (uint64_t e = 1; e < v.elements; ++e) {
    const size_t i = static_cast<size_t>(e);
    uniform = uniform && q.scale[i] == q.scale[0] && q.zero_point[i] == q.zero_point[0];
  }
  const std::string name = std::string(g.name) + ".input" + std::to_string(input);
  for (int k = 0; k < n_; ++k) {
    const size_t e = offset + static_cast<size_t>(k);
    if (!bind_element(k, name, q, e, uniform, &in->map[static_cast<size_t>(k)], error)) {
      return false;
    }
  }
  in->graph = graph;
  in->input = input;
  in->offset = offset;
  return true;
}

bool ObservationMap::bind_element(int k, const std::string& input, const Quant& q, size_t e,
                                  bool uniform, AffineMap* out, std::string* error) {
  const auto ks = static_cast<size_t>(k);
  auto no_map = [&](double scale) {
    *error = input + "[" + std::to_string(e) + "]: scale " + std::to_string(scale) +
             " gives no integer map";
    return false;
  };
  if (field_[ks] == Field::kAct) {
    // act (Q20) >> 4 = Q16 -> model = act / scale + zp
    if (!make_affine(1.0 / 65536.0 / q.scale[e], q.zero_point[e], INT16_MIN, INT16_MAX, out)) {
      return no_map(q.scale[e]);
    }
    return true;
  }
  if (field_[ks] == Field::kBody) {
    // value = raw * range / 32767 (BODY_STATE.md §2); model = value / scale + zp. The field
    // must hold every value the graph input can represent for this element (the exporter's
    // calibrated range, less one input step). An input with one scale for all its elements
    // (the safety scorer's [s, s']) represents its widest element's range, not this one's: it
    // checks against what a graph with a scale per element (the policy's) needs of the field.
    const profile::BodyField& bf = profile_->body.fields[static_cast<size_t>(body_[ks])];
    const double range = bf.range, s = q.scale[e], zp = q.zero_point[e];
    double need = std::max(std::fabs((INT16_MIN - zp) * s), std::fabs((INT16_MAX - zp) * s)) - s;
    if (!uniform) {
      body_need_[ks] = std::max(body_need_[ks], need);
    } else if (body_need_[ks] > 0) {
      need = body_need_[ks];
    }
    if (range < need) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "+-%g %s cannot hold ", range, bf.unit);
      std::string msg = std::string(runner_keys::kObservation.name) + "[" + std::to_string(k) +
                        "] '" + bf.name + "': body_state range " + buf + input + "[" +
                        std::to_string(e) + "]'s calibrated range ";
      std::snprintf(buf, sizeof buf, "+-%g %s", need + s, bf.unit);
      *error = msg + buf + " (widen the field's range in the profile)";
      return false;
    }
    if (!make_affine(range / body_state::kFullScale / s, zp, INT16_MIN, INT16_MAX, out)) {
      return no_map(s);
    }
    return true;
  }
  const profile::MotorProfile& mp = profile_->motors[static_cast<size_t>(motor_[ks])];
  const double d = mp.direction;
  double range = 0, bits = 0, offset = 0;
  switch (field_[ks]) {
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
  if (!make_affine(a, b, INT16_MIN, INT16_MAX, out)) return no_map(q.scale[e]);
  return true;
}

void ObservationMap::map(const ObsSample& x, const ObsInput& in, int16_t* out) const {
  for (int k = 0; k < n_; ++k) {
    const auto ks = static_cast<size_t>(k);
    int32_t u = 0;
    if (field_[ks] == Field::kAct) {
      u = x.act[servo_[ks]] >> (kActFracBits - 16);
    } else if (field_[ks] == Field::kBody) {
      u = x.body[body_[ks]];
    } else {
      const mit::ReplyRaw& r = x.feedback[motor_[ks]];
      u = field_[ks] == Field::kQ ? r.p : (field_[ks] == Field::kQd ? r.v : r.t);
    }
    out[k] = static_cast<int16_t>(in.map[ks].apply(u));
  }
}

int16_t* ObservationMap::write(const Model& m, State& s, const ObsSample& x,
                               const ObsInput& in) const {
  int16_t* base = input_s16(m, s, in.graph, in.input);
  map(x, in, base + in.offset);
  return base;
}

}  // namespace dodont::runner
