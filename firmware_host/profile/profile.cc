// Robot profile parsing (nlohmann::json, configure time only) and validation.
#include "profile/profile.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

namespace dodont::profile {
namespace {

using nlohmann::json;

// Thrown inside this file only; parse_profile() turns it into the error line.
struct ProfileError {
  std::string message;
};

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw ProfileError{where + ": " + what};
}

void reject_unknown_keys(const json& obj, const std::set<std::string>& allowed,
                         const std::string& where) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    if (!allowed.count(it.key())) fail(where, "unknown key '" + it.key() + "'");
  }
}

const json& field(const json& obj, const char* key, const std::string& where) {
  if (!obj.contains(key)) fail(where, std::string("missing '") + key + "'");
  return obj.at(key);
}

double number(const json& obj, const char* key, const std::string& where) {
  const json& v = field(obj, key, where);
  if (!v.is_number()) fail(where, std::string("'") + key + "' must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(where, std::string("'") + key + "' must be finite");
  return d;
}

double number_or(const json& obj, const char* key, double fallback, const std::string& where) {
  return obj.contains(key) ? number(obj, key, where) : fallback;
}

int64_t integer(const json& obj, const char* key, const std::string& where) {
  const json& v = field(obj, key, where);
  if (!v.is_number_integer()) fail(where, std::string("'") + key + "' must be an integer");
  return v.get<int64_t>();
}

// An integer field that fits an int32 (counts, ids, indices): a larger JSON integer would be
// truncated by the cast, e.g. stuck_replies 2^33 + 25 read as 25.
int int32(const json& obj, const char* key, const std::string& where) {
  const json& v = field(obj, key, where);
  const bool big = v.is_number_unsigned()
                       ? v.get<uint64_t>() > static_cast<uint64_t>(INT32_MAX)
                       : (v.is_number_integer() &&
                          (v.get<int64_t>() < INT32_MIN || v.get<int64_t>() > INT32_MAX));
  if (big) fail(where, std::string("'") + key + "' is outside the 32-bit integer range");
  return static_cast<int>(integer(obj, key, where));
}

int64_t us_or(const json& obj, const char* key, int64_t fallback_ns, const std::string& where) {
  if (!obj.contains(key)) return fallback_ns;
  const int64_t us = integer(obj, key, where);
  if (us <= 0 || us > 3600LL * 1000000) {
    fail(where, std::string("'") + key + "' must be 1 .. 3600000000 us, got " + std::to_string(us));
  }
  return us * 1000;
}

mit::Ranges parse_ranges(const json& r, const std::string& where) {
  if (!r.is_object()) fail(where, "ranges must be an object or a motor_types name");
  reject_unknown_keys(r, {"p_max", "v_max", "kp_max", "kd_max", "t_max", "source"}, where);
  mit::Ranges out;
  out.p_max = static_cast<float>(number(r, "p_max", where));
  out.v_max = static_cast<float>(number(r, "v_max", where));
  out.kp_max = static_cast<float>(number(r, "kp_max", where));
  out.kd_max = static_cast<float>(number(r, "kd_max", where));
  out.t_max = static_cast<float>(number(r, "t_max", where));
  return out;
}

std::string motor_where(const RobotProfile& p, int i) {
  return "motors[" + std::to_string(i) + "] '" + p.motors[i].joint + "'";
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

const std::set<std::string>& body_units() {
  static const std::set<std::string> units = {"m", "rad", "m/s", "rad/s",    "m/s^2",
                                              "1", "N",   "N m", "asinh(N)", "asinh(N m)"};
  return units;
}

void parse_body_state(const json& b, const std::string& source, BodyStateNode* out) {
  const std::string w = source + ": body_state";
  if (!b.is_object()) fail(w, "must be an object");
  reject_unknown_keys(b,
                      {"comment", "bus", "transport", "base_id", "extended_id", "data_id",
                       "rate_hz", "timeout_us", "max_delta_counter", "sim_latency_us", "fields"},
                      w);
  BodyStateNode n;
  n.present = true;
  n.bus = int32(b, "bus", w);
  const json& t = field(b, "transport", w);
  if (!t.is_string() || (t != "classic" && t != "fd")) {
    fail(w, "'transport' must be \"classic\" or \"fd\"");
  }
  n.layout.transport = t == "fd" ? body_state::Transport::kFd : body_state::Transport::kClassic;
  const int64_t base = integer(b, "base_id", w);
  if (b.contains("extended_id")) {
    if (!b.at("extended_id").is_boolean()) fail(w, "'extended_id' must be true or false");
    n.layout.extended = b.at("extended_id").get<bool>();
  }
  const int64_t id_max = n.layout.extended ? can::kEffMask : can::kSffMask;
  if (base < 0 || base > id_max) {
    fail(w, "base_id " + std::to_string(base) + " outside 0.." + std::to_string(id_max));
  }
  n.layout.base_id = static_cast<uint32_t>(base);
  const int64_t did = integer(b, "data_id", w);
  if (did < 0 || did > 0xFFFF) fail(w, "data_id " + std::to_string(did) + " outside 0..65535");
  n.layout.data_id = static_cast<uint16_t>(did);
  const int64_t rate = integer(b, "rate_hz", w);
  if (rate < 1 || rate > 10000) fail(w, "rate_hz " + std::to_string(rate) + " outside 1..10000");
  n.rate_hz = static_cast<int>(rate);
  n.timeout_ns = us_or(b, "timeout_us", 0, w);
  if (n.timeout_ns == 0) fail(w, "missing 'timeout_us'");
  if (b.contains("max_delta_counter")) {
    const int64_t d = integer(b, "max_delta_counter", w);
    if (d < 1 || d > 7) fail(w, "max_delta_counter " + std::to_string(d) + " outside 1..7");
    n.max_delta_counter = static_cast<int>(d);
  }
  if (b.contains("sim_latency_us")) {
    const int64_t l = integer(b, "sim_latency_us", w);
    if (l < 0 || l > 1000000) fail(w, "sim_latency_us outside 0..1000000");
    n.sim_latency_ns = l * 1000;
  }
  const json& fields = field(b, "fields", w);
  if (!fields.is_array() || fields.empty()) fail(w, "'fields' must be a non-empty array");
  int count = 0;
  for (size_t i = 0; i < fields.size(); ++i) {
    const json& f = fields[i];
    std::string fw = w + ": fields[" + std::to_string(i) + "]";
    if (!f.is_object()) fail(fw, "must be an object");
    const json& name = field(f, "name", fw);
    if (!name.is_string() || name.get<std::string>().empty()) {
      fail(fw, "'name' must be an observation element name");
    }
    const std::string base_name = name.get<std::string>();
    fw += " '" + base_name + "'";
    reject_unknown_keys(
        f, {"name", "components", "unit", "range", "sim_noise_std", "sim_bias", "comment"}, fw);
    int64_t components = 0;  // 0: a scalar element named `name`; k: name:0 .. name:k-1
    if (f.contains("components")) {
      components = integer(f, "components", fw);
      if (components < 1 || components > body_state::kMaxFields) {
        fail(fw, "components must be 1.." + std::to_string(body_state::kMaxFields));
      }
    }
    const json& unit = field(f, "unit", fw);
    if (!unit.is_string() || !body_units().count(unit.get<std::string>())) {
      std::string list;
      for (const auto& u : body_units()) list += (list.empty() ? "" : ", ") + u;
      fail(fw, "'unit' must be one of " + list);
    }
    const double range = number(f, "range", fw);
    if (!(range > 0) || range > 1e6) fail(fw, "range must be in (0, 1e6]");
    const double noise = number_or(f, "sim_noise_std", 0.0, fw);
    if (noise < 0) fail(fw, "sim_noise_std must be >= 0");
    const double bias = number_or(f, "sim_bias", 0.0, fw);
    for (int64_t c = 0; c < std::max<int64_t>(components, 1); ++c) {
      if (count >= body_state::kMaxFields) {
        fail(w, "more than " + std::to_string(body_state::kMaxFields) + " fields");
      }
      const std::string element = components == 0 ? base_name : base_name + ":" + std::to_string(c);
      if (element.size() >= static_cast<size_t>(kMaxBodyFieldName)) {
        fail(fw, "element name '" + element + "' longer than " +
                     std::to_string(kMaxBodyFieldName - 1) + " characters");
      }
      BodyField& bf = n.fields[static_cast<size_t>(count++)];
      std::snprintf(bf.name, sizeof bf.name, "%s", element.c_str());
      std::snprintf(bf.unit, sizeof bf.unit, "%s", unit.get<std::string>().c_str());
      bf.range = static_cast<float>(range);
      bf.sim_noise_std = static_cast<float>(noise);
      bf.sim_bias = static_cast<float>(bias);
    }
  }
  n.layout.field_count = count;
  *out = n;
}

}  // namespace

int BodyStateNode::find_field(const std::string& name) const {
  for (int i = 0; i < layout.field_count; ++i) {
    if (name == fields[static_cast<size_t>(i)].name) return i;
  }
  return -1;
}

int64_t body_frame_worst_ns(const body_state::Layout& l) {
  const int64_t bits = 55 + 10 * int64_t{body_state::frame_length(l)} + (l.extended ? 25 : 0) +
                       (l.transport == body_state::Transport::kFd ? 20 : 0);
  return bits * 1000;  // 1 bit = 1000 ns at 1 Mbit/s
}

namespace {

// The body node's own rules and how it shares its bus with the motors; "" when valid.
std::string validate_body(const RobotProfile& p, const std::array<int, kMaxBuses>& per_bus) {
  const BodyStateNode& n = p.body;
  const std::string w = "body_state";
  const body_state::Layout& l = n.layout;
  if (n.bus < 0 || n.bus >= p.bus_count) {
    return w + ": bus " + std::to_string(n.bus) + " but the profile has " +
           std::to_string(p.bus_count) + " bus(es)";
  }
  const int limit =
      l.transport == body_state::Transport::kFd ? body_state::kMaxFdFields : body_state::kMaxFields;
  if (l.field_count < 1 || l.field_count > limit) {
    return w + ": " + std::to_string(l.field_count) + " fields, a " +
           (l.transport == body_state::Transport::kFd ? "CAN FD frame (E2E P01 bound)"
                                                      : "classic sample") +
           " carries 1.." + std::to_string(limit);
  }
  if (!body_state::valid_layout(l)) {
    return w + ": base_id " + std::to_string(l.base_id) + " + " +
           std::to_string(body_state::frame_count(l)) + " frames leave the identifier range";
  }
  const int frames = body_state::frame_count(l);
  if (!l.extended) {
    for (int k = 0; k < frames; ++k) {
      const uint32_t id = l.base_id + static_cast<uint32_t>(k);
      if (id == p.host_id) return w + ": frame id " + std::to_string(id) + " is the host_id";
      for (int i = 0; i < p.motor_count; ++i) {
        if (p.motors[i].bus == n.bus && p.motors[i].can_id == id) {
          return w + ": frame id " + std::to_string(id) + " is motor '" + p.motors[i].joint +
                 "''s can_id on bus " + std::to_string(n.bus);
        }
      }
    }
  }
  const int64_t period = n.sample_period_ns();
  if (n.timeout_ns < period) {
    return w + ": timeout_us " + std::to_string(n.timeout_ns / 1000) +
           " is shorter than one sample period (" + std::to_string(period / 1000) + " us)";
  }
  // A silence long enough for the 4-bit counter to come round again must be caught as stale
  // before a sample could look like the next one.
  if (n.timeout_ns * n.rate_hz >= 1000000000LL * body_state::kCounterModulo) {
    return w + ": timeout_us " + std::to_string(n.timeout_ns / 1000) +
           " is 15 or more sample periods: the counter could wrap unseen";
  }
  if (n.timeout_ns > p.timing.reply_timeout_ns) {
    return w + ": timeout_us " + std::to_string(n.timeout_ns / 1000) +
           " exceeds watchdog.reply_timeout_us " +
           std::to_string(p.timing.reply_timeout_ns / 1000) +
           " (a silent body node must damp as fast as a silent motor)";
  }
  for (int i = 0; i < l.field_count; ++i) {
    const std::string name = n.fields[static_cast<size_t>(i)].name;
    for (int j = 0; j < i; ++j) {
      if (name == n.fields[static_cast<size_t>(j)].name) {
        return w + ": element '" + name + "' listed twice";
      }
    }
    const size_t colon = name.find(':');
    const std::string kind = name.substr(0, colon);
    if (colon != std::string::npos && (kind == "q" || kind == "qd" || kind == "tau") &&
        p.find_joint(name.substr(colon + 1)) >= 0) {
      return w + ": element '" + name + "' is a motor's feedback (one source per element)";
    }
  }
  // Bus time: the node's frames per control period next to the motors' exchanges.
  const int64_t need = per_bus[n.bus] * kExchangeWorstNs + frames * body_frame_worst_ns(l) *
                                                               p.timing.period_ns * n.rate_hz /
                                                               1000000000LL;
  if (need * 10 > p.timing.period_ns * 8) {
    return w + ": bus " + std::to_string(n.bus) + " needs " + std::to_string(need / 1000) +
           " us per period for " + std::to_string(per_bus[n.bus]) + " motors and " +
           std::to_string(frames) + " body frame(s) at " + std::to_string(n.rate_hz) +
           " Hz, over 80% of period " + std::to_string(p.timing.period_ns / 1000) + " us";
  }
  return "";
}

}  // namespace

int RobotProfile::find_joint(const std::string& joint) const {
  for (int i = 0; i < motor_count; ++i) {
    if (joint == motors[i].joint) return i;
  }
  return -1;
}

std::string validate_profile(const RobotProfile& p) {
  const Timing& t = p.timing;
  if (p.bus_count < 1 || p.bus_count > kMaxBuses) {
    return "buses must be 1.." + std::to_string(kMaxBuses) + ", got " + std::to_string(p.bus_count);
  }
  if (p.motor_count < 1 || p.motor_count > kMaxMotors) {
    return "motors: need 1.." + std::to_string(kMaxMotors) + ", got " +
           std::to_string(p.motor_count);
  }
  if (p.host_id > 0x7FF) return "host_id must be a standard id 0..0x7FF";
  if (t.period_ns < 100000 || t.period_ns > 100000000) return "period_us must be 100 .. 100000";
  if (t.setpoint_timeout_ns < t.period_ns) return "setpoint_timeout_us is shorter than one period";
  if (t.reply_timeout_ns < t.period_ns) return "reply_timeout_us is shorter than one period";
  if (t.bus_lost_ns < t.reply_timeout_ns) return "bus_lost_us is shorter than reply_timeout_us";
  if (t.enable_reply_timeout_ns < 2 * t.period_ns) {
    return "enable_reply_timeout_us is shorter than two periods";
  }
  if (t.enobufs_fault_cycles < 1 || t.enobufs_fault_cycles > 10000) {
    return "enobufs_fault_cycles must be 1..10000";
  }
  const EncoderChecks& e = p.encoder;
  if (e.stuck_replies < 0 || e.stuck_replies > 100000) {
    return "encoder_checks.stuck_replies must be 0..100000";
  }
  if (!(e.stuck_motion_rad > 0) || !(e.stuck_velocity_rad_s > 0) || !(e.jump_margin_rad > 0) ||
      !(e.velocity_error_rad_s > 0)) {
    return "encoder_checks: stuck_motion_rad, stuck_velocity_rad_s, jump_margin_rad and "
           "velocity_error_rad_s must be > 0";
  }
  if (e.implausible_window < 1 || e.implausible_window > 32) {
    return "encoder_checks.implausible_window must be 1..32";
  }
  if (e.implausible_count < 0 || e.implausible_count > e.implausible_window) {
    return "encoder_checks.implausible_count must be 0..implausible_window";
  }
  if (!(p.enable_tolerance_rad >= 0 && p.enable_tolerance_rad <= 0.2f)) {
    return "enable_tolerance_rad " + fmt(p.enable_tolerance_rad) + " outside [0, 0.2]";
  }
  std::array<int, kMaxBuses> per_bus{};
  for (int i = 0; i < p.motor_count; ++i) {
    const MotorProfile& m = p.motors[i];
    const std::string w = motor_where(p, i);
    const mit::Ranges& r = m.ranges;
    if (m.joint[0] == '\0') return "motors[" + std::to_string(i) + "]: empty joint name";
    for (int j = 0; j < i; ++j) {
      if (std::string(p.motors[j].joint) == m.joint) return w + ": joint name used twice";
      if (p.motors[j].bus == m.bus && p.motors[j].can_id == m.can_id) {
        return w + ": can_id " + std::to_string(m.can_id) + " on bus " + std::to_string(m.bus) +
               " already used by " + motor_where(p, j);
      }
    }
    if (m.can_id < 1 || m.can_id > kMaxCanId) {
      return w + ": can_id " + std::to_string(m.can_id) + " outside 1.." +
             std::to_string(kMaxCanId);
    }
    // Replies arrive on host_id; a motor with that id could not be told apart from them.
    if (m.can_id == p.host_id) return w + ": can_id equals host_id " + std::to_string(p.host_id);
    if (m.bus >= p.bus_count) {
      return w + ": bus " + std::to_string(m.bus) + " but the profile has " +
             std::to_string(p.bus_count) + " bus(es)";
    }
    ++per_bus[m.bus];
    if (m.direction != 1 && m.direction != -1) return w + ": direction must be 1 or -1";
    // Bounded above as well: a range beyond float32's precision for the 12- and 16-bit codes (t_max
    // 1e35) would encode every zero as code 0, i.e. -max, on the enabling frames too.
    const auto sane = [](float x) { return x > 0 && x <= 1e5f; };
    if (!(sane(r.p_max) && sane(r.v_max) && sane(r.kp_max) && sane(r.kd_max) && sane(r.t_max))) {
      return w + ": every protocol range (p_max, v_max, kp_max, kd_max, t_max) must be in (0, 1e5]";
    }
    if (!(m.position_min_rad < m.position_max_rad)) {
      return w + ": position_limits_rad min " + fmt(m.position_min_rad) + " is not below max " +
             fmt(m.position_max_rad);
    }
    // Joint limits mapped to motor space must stay inside +-P_MAX, else the 16-bit field saturates
    // (or the motor wraps) and feedback is meaningless.
    const float a = static_cast<float>(m.direction) * (m.position_min_rad - m.offset_rad);
    const float b = static_cast<float>(m.direction) * (m.position_max_rad - m.offset_rad);
    if (std::fabs(a) >= r.p_max || std::fabs(b) >= r.p_max) {
      return w + ": position limits [" + fmt(m.position_min_rad) + ", " + fmt(m.position_max_rad) +
             "] rad with offset " + fmt(m.offset_rad) + " leave the protocol range +-" +
             fmt(r.p_max);
    }
    if (std::fabs(a) + p.enable_tolerance_rad >= r.p_max ||
        std::fabs(b) + p.enable_tolerance_rad >= r.p_max) {
      return w + ": position limits widened by enable_tolerance_rad " +
             fmt(p.enable_tolerance_rad) + " leave the protocol range +-" + fmt(r.p_max);
    }
    if (!(m.torque_limit_nm > 0 && m.torque_limit_nm <= r.t_max)) {
      return w + ": torque_limit_nm " + fmt(m.torque_limit_nm) + " outside (0, t_max " +
             fmt(r.t_max) + "]";
    }
    if (!(m.default_kp >= 0 && m.default_kp <= r.kp_max)) {
      return w + ": default_kp " + fmt(m.default_kp) + " outside [0, kp_max " + fmt(r.kp_max) + "]";
    }
    if (!(m.default_kd >= 0 && m.default_kd <= r.kd_max)) {
      return w + ": default_kd " + fmt(m.default_kd) + " outside [0, kd_max " + fmt(r.kd_max) + "]";
    }
    if (!(m.damping_kd > 0 && m.damping_kd <= r.kd_max)) {
      return w + ": damping_kd " + fmt(m.damping_kd) + " outside (0, kd_max " + fmt(r.kd_max) + "]";
    }
  }
  // Bus budget: every exchange of a cycle must fit in 80% of the period (worst-case stuffing).
  for (int b = 0; b < p.bus_count; ++b) {
    const int64_t need = per_bus[b] * kExchangeWorstNs;
    if (need * 10 > t.period_ns * 8) {
      return "bus " + std::to_string(b) + ": " + std::to_string(per_bus[b]) + " motors need " +
             std::to_string(need / 1000) + " us per cycle, over 80% of period " +
             std::to_string(t.period_ns / 1000) + " us (at 1 Mbit/s)";
    }
    if (per_bus[b] == 0 && !(p.body.present && p.body.bus == b)) {
      return "bus " + std::to_string(b) + " has no motors";
    }
  }
  if (p.body.present) return validate_body(p, per_bus);
  return "";
}

namespace {
// A refusal is one line: names echoed from the file (a key with a newline in it, say) have their
// control bytes shown as \xNN.
std::string one_line(const std::string& message) {
  std::string out;
  for (const char c : message) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", static_cast<unsigned char>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out;
}
bool parse_profile_unchecked(const std::string& text, const std::string& source, RobotProfile* out,
                             std::string* error);
}  // namespace

bool parse_profile(const std::string& text, const std::string& source, RobotProfile* out,
                   std::string* error) {
  const bool ok = parse_profile_unchecked(text, source, out, error);
  if (!ok) *error = one_line(*error);
  return ok;
}

namespace {

// "watchdog": the bridge's timeouts (us), over the defaults already in *t.
void parse_watchdog(const json& w, const std::string& source, Timing* t_out) {
  Timing& t = *t_out;
  const std::string ww = source + ": watchdog";
  if (!w.is_object()) fail(ww, "must be an object");
  reject_unknown_keys(
      w,
      {"setpoint_timeout_us", "setpoint_exit_us", "reply_timeout_us", "bus_lost_us",
       "enable_reply_timeout_us", "gain_ramp_us", "damp_before_exit_us", "enobufs_fault_cycles"},
      ww);
  t.setpoint_timeout_ns = us_or(w, "setpoint_timeout_us", t.setpoint_timeout_ns, ww);
  t.setpoint_exit_ns = us_or(w, "setpoint_exit_us", t.setpoint_exit_ns, ww);
  t.reply_timeout_ns = us_or(w, "reply_timeout_us", t.reply_timeout_ns, ww);
  t.bus_lost_ns = us_or(w, "bus_lost_us", t.bus_lost_ns, ww);
  t.enable_reply_timeout_ns = us_or(w, "enable_reply_timeout_us", t.enable_reply_timeout_ns, ww);
  t.gain_ramp_ns = us_or(w, "gain_ramp_us", t.gain_ramp_ns, ww);
  t.damp_before_exit_ns = us_or(w, "damp_before_exit_us", t.damp_before_exit_ns, ww);
  if (w.contains("enobufs_fault_cycles")) {
    t.enobufs_fault_cycles = int32(w, "enobufs_fault_cycles", ww);
  }
}

// "encoder_checks": the bridge's encoder plausibility thresholds, over the defaults in *c.
void parse_encoder_checks(const json& e, const std::string& source, EncoderChecks* c_out) {
  EncoderChecks& c = *c_out;
  const std::string ew = source + ": encoder_checks";
  if (!e.is_object()) fail(ew, "must be an object");
  reject_unknown_keys(
      e,
      {"stuck_replies", "stuck_motion_rad", "stuck_velocity_rad_s", "jump_margin_rad",
       "velocity_error_rad_s", "implausible_window", "implausible_count"},
      ew);
  if (e.contains("stuck_replies")) {
    c.stuck_replies = int32(e, "stuck_replies", ew);
  }
  c.stuck_motion_rad = static_cast<float>(number_or(e, "stuck_motion_rad", c.stuck_motion_rad, ew));
  c.stuck_velocity_rad_s =
      static_cast<float>(number_or(e, "stuck_velocity_rad_s", c.stuck_velocity_rad_s, ew));
  c.jump_margin_rad = static_cast<float>(number_or(e, "jump_margin_rad", c.jump_margin_rad, ew));
  c.velocity_error_rad_s =
      static_cast<float>(number_or(e, "velocity_error_rad_s", c.velocity_error_rad_s, ew));
  if (e.contains("implausible_window")) {
    c.implausible_window = int32(e, "implausible_window", ew);
  }
  if (e.contains("implausible_count")) {
    c.implausible_count = int32(e, "implausible_count", ew);
  }
}

// motors[i]: the joint, CAN id and bus, direction and offset, ranges (inline or a motor_types
// name), limits and gains.
void parse_motor(const json& m, int i, const std::string& source,
                 const std::map<std::string, mit::Ranges>& types, MotorProfile* mp_out) {
  MotorProfile& mp = *mp_out;
  std::string w = source + ": motors[" + std::to_string(i) + "]";
  if (!m.is_object()) fail(w, "must be an object");
  reject_unknown_keys(
      m,
      {"joint", "can_id", "bus", "direction", "offset_rad", "ranges", "position_limits_rad",
       "torque_limit_nm", "default_kp", "default_kd", "damping_kd", "comment"},
      w);
  const json& joint = field(m, "joint", w);
  if (!joint.is_string()) fail(w, "'joint' must be a string");
  const std::string jn = joint.get<std::string>();
  if (jn.empty() || jn.size() >= static_cast<size_t>(kMaxJointName)) {
    fail(w, "joint name must be 1.." + std::to_string(kMaxJointName - 1) + " characters");
  }
  std::snprintf(mp.joint, sizeof mp.joint, "%s", jn.c_str());
  w += " '" + jn + "'";
  const int64_t id = integer(m, "can_id", w);
  const int64_t bus = integer(m, "bus", w);
  if (id < 0 || id > 255) fail(w, "can_id " + std::to_string(id) + " outside 1..127");
  if (bus < 0 || bus >= kMaxBuses) fail(w, "bus " + std::to_string(bus) + " outside 0..7");
  mp.can_id = static_cast<uint8_t>(id);
  mp.bus = static_cast<uint8_t>(bus);
  const int64_t dir = m.contains("direction") ? integer(m, "direction", w) : 1;
  if (dir != 1 && dir != -1) fail(w, "direction must be 1 or -1");
  mp.direction = static_cast<int8_t>(dir);
  mp.offset_rad = static_cast<float>(number_or(m, "offset_rad", 0.0, w));
  const json& r = field(m, "ranges", w);
  if (r.is_string()) {
    const auto t = types.find(r.get<std::string>());
    if (t == types.end()) fail(w, "ranges '" + r.get<std::string>() + "' not in motor_types");
    mp.ranges = t->second;
  } else {
    mp.ranges = parse_ranges(r, w + ": ranges");
  }
  const json& lim = field(m, "position_limits_rad", w);
  if (!lim.is_array() || lim.size() != 2 || !lim[0].is_number() || !lim[1].is_number()) {
    fail(w, "'position_limits_rad' must be [min, max]");
  }
  mp.position_min_rad = lim[0].get<float>();
  mp.position_max_rad = lim[1].get<float>();
  mp.torque_limit_nm = static_cast<float>(number(m, "torque_limit_nm", w));
  mp.default_kp = static_cast<float>(number(m, "default_kp", w));
  mp.default_kd = static_cast<float>(number(m, "default_kd", w));
  mp.damping_kd = static_cast<float>(number(m, "damping_kd", w));
}

bool parse_profile_unchecked(const std::string& text, const std::string& source, RobotProfile* out,
                             std::string* error) {
  RobotProfile p;
  try {
    // JSON allows a key twice and nlohmann keeps the last; a profile must say a thing once.
    std::vector<std::set<std::string>> keys;
    std::string duplicate;
    const json::parser_callback_t once = [&](int, json::parse_event_t ev, json& parsed) {
      if (ev == json::parse_event_t::object_start) keys.emplace_back();
      if (ev == json::parse_event_t::object_end && !keys.empty()) keys.pop_back();
      if (ev == json::parse_event_t::key && !keys.empty() &&
          !keys.back().insert(parsed.get<std::string>()).second && duplicate.empty()) {
        duplicate = parsed.get<std::string>();
      }
      return true;
    };
    const json doc = json::parse(text, once);
    if (!duplicate.empty()) fail(source, "key '" + duplicate + "' appears twice in one object");
    if (!doc.is_object()) fail(source, "top level must be an object");
    reject_unknown_keys(
        doc,
        {"name", "model", "comment", "host_id", "buses", "period_us", "watchdog", "encoder_checks",
         "enable_tolerance_rad", "motor_types", "motors", "body_state"},
        source);
    const json& name = field(doc, "name", source);
    if (!name.is_string()) fail(source, "'name' must be a string");
    p.name = name.get<std::string>();
    if (doc.contains("model")) p.model = doc.at("model").get<std::string>();
    if (doc.contains("host_id")) p.host_id = static_cast<uint32_t>(int32(doc, "host_id", source));
    p.bus_count = int32(doc, "buses", source);
    p.timing.period_ns = us_or(doc, "period_us", p.timing.period_ns, source);
    p.enable_tolerance_rad =
        static_cast<float>(number_or(doc, "enable_tolerance_rad", p.enable_tolerance_rad, source));
    if (doc.contains("watchdog")) parse_watchdog(doc.at("watchdog"), source, &p.timing);
    if (doc.contains("encoder_checks")) {
      parse_encoder_checks(doc.at("encoder_checks"), source, &p.encoder);
    }
    std::map<std::string, mit::Ranges> types;
    if (doc.contains("motor_types")) {
      const json& mt = doc.at("motor_types");
      if (!mt.is_object()) fail(source, "'motor_types' must be an object of named ranges");
      for (auto it = mt.begin(); it != mt.end(); ++it) {
        types[it.key()] = parse_ranges(it.value(), source + ": motor_types." + it.key());
      }
    }
    const json& motors = field(doc, "motors", source);
    if (!motors.is_array()) fail(source, "'motors' must be an array");
    if (motors.size() > static_cast<size_t>(kMaxMotors)) {
      fail(source,
           std::to_string(motors.size()) + " motors, at most " + std::to_string(kMaxMotors));
    }
    p.motor_count = static_cast<int>(motors.size());
    for (int i = 0; i < p.motor_count; ++i) {
      parse_motor(motors[static_cast<size_t>(i)], i, source, types, &p.motors[i]);
    }
    if (doc.contains("body_state")) parse_body_state(doc.at("body_state"), source, &p.body);
  } catch (const ProfileError& e) {
    *error = e.message;
    return false;
  } catch (const json::exception& e) {
    // nlohmann messages carry the byte position for syntax errors.
    *error = source + ": " + e.what();
    return false;
  }
  const std::string problem = validate_profile(p);
  if (!problem.empty()) {
    *error = source + ": " + problem;
    return false;
  }
  *out = std::move(p);
  return true;
}

}  // namespace

bool load_profile(const std::string& path, RobotProfile* out, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = path + ": cannot open profile";
    return false;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_profile(ss.str(), path, out, error);
}

}  // namespace dodont::profile
