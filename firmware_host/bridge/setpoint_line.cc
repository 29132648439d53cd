// Parser for dodont-bridge input lines (grammar in setpoint_line.h).
#include "bridge/setpoint_line.h"

#include <charconv>
#include <cmath>

namespace dodont::bridge {
namespace {

std::string_view next_token(std::string_view* s) {
  const size_t b = s->find_first_not_of(" \t");
  if (b == std::string_view::npos) {
    *s = {};
    return {};
  }
  *s = s->substr(b);
  const size_t e = s->find_first_of(" \t");
  const std::string_view tok = s->substr(0, e);
  *s = e == std::string_view::npos ? std::string_view{} : s->substr(e);
  return tok;
}

bool parse_float(std::string_view s, float* out) {
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(*out);
}

}  // namespace

bool parse_setpoint_line(std::string_view line, const profile::RobotProfile& p, ParsedLine* out,
                         std::string* error) {
  out->kind = LineKind::kEmpty;
  out->set.fill(false);
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.remove_suffix(1);
  const size_t hash = line.find('#');
  if (hash != std::string_view::npos) line = line.substr(0, hash);
  std::string_view rest = line;
  const std::string_view first = next_token(&rest);
  if (first.empty()) return true;
  const auto no_more = [&](const char* what) {
    if (!next_token(&rest).empty()) {
      *error = std::string("'") + what + "' takes no further arguments";
      return false;
    }
    return true;
  };
  if (first == "enable") return out->kind = LineKind::kEnable, no_more("enable");
  if (first == "disable") return out->kind = LineKind::kDisable, no_more("disable");
  if (first == "estop") return out->kind = LineKind::kEstop, no_more("estop");
  if (first == "rearm") return out->kind = LineKind::kRearm, no_more("rearm");
  if (first == "status") return out->kind = LineKind::kStatus, no_more("status");
  if (first == "zero") {
    const std::string_view who = next_token(&rest);
    if (who.empty()) {
      *error = "'zero' needs a joint name or 'all'";
      return false;
    }
    out->zero_motor = who == "all" ? -1 : p.find_joint(std::string(who));
    if (who != "all" && out->zero_motor < 0) {
      *error = "zero: unknown joint '" + std::string(who) + "'";
      return false;
    }
    out->kind = LineKind::kZero;
    return no_more("zero JOINT");
  }
  if (first == "wait") {
    const std::string_view ms = next_token(&rest);
    float v = 0;
    if (!parse_float(ms, &v) || v < 0 || v > 3.6e6f) {
      *error = "wait: expected milliseconds 0..3600000, got '" + std::string(ms) + "'";
      return false;
    }
    out->kind = LineKind::kWait;
    out->wait_ns = static_cast<int64_t>(static_cast<double>(v) * 1e6);
    return no_more("wait MS");
  }
  // Setpoint tokens.
  for (std::string_view tok = first; !tok.empty(); tok = next_token(&rest)) {
    const size_t eq = tok.find('=');
    if (eq == std::string_view::npos || eq == 0) {
      *error = "'" + std::string(tok) + "': expected JOINT=q[,qd[,kp[,kd[,tau]]]] or a command";
      return false;
    }
    const std::string name(tok.substr(0, eq));
    const bool all = name == "*";
    const int idx = all ? -1 : p.find_joint(name);
    if (!all && idx < 0) {
      *error = "unknown joint '" + name + "'";
      return false;
    }
    float v[5] = {0, 0, 0, 0, 0};
    int n = 0;
    std::string_view vals = tok.substr(eq + 1);
    while (true) {
      const size_t comma = vals.find(',');
      const std::string_view f = vals.substr(0, comma);
      if (n == 5 || !parse_float(f, &v[n])) {
        *error = "joint '" + name + "': expected 1 to 5 finite numbers q,qd,kp,kd,tau, got '" +
                 std::string(tok.substr(eq + 1)) + "'";
        return false;
      }
      ++n;
      if (comma == std::string_view::npos) break;
      vals = vals.substr(comma + 1);
    }
    for (int i = 0; i < p.motor_count; ++i) {
      if (!all && i != idx) continue;
      const profile::MotorProfile& m = p.motors[i];
      out->command[i] = {v[0], n > 1 ? v[1] : 0.0f, n > 2 ? v[2] : m.default_kp,
                         n > 3 ? v[3] : m.default_kd, n > 4 ? v[4] : 0.0f};
      out->set[i] = true;
    }
  }
  out->kind = LineKind::kSetpoints;
  return true;
}

}  // namespace dodont::bridge
