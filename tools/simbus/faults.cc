// Fault line parsing and targeting (grammar in faults.h).
#include "faults.h"

#include <charconv>
#include <cmath>
#include <fstream>

namespace dodont::simbus {
namespace {

struct KindName {
  FaultKind kind;
  const char* name;
};
constexpr KindName kKinds[] = {
    {FaultKind::kDrop, "drop"},
    {FaultKind::kDelay, "delay"},
    {FaultKind::kStuckEncoder, "stuck"},
    {FaultKind::kNoisyEncoder, "noise"},
    {FaultKind::kSilent, "silent"},
    {FaultKind::kBusOff, "bus-off"},
    {FaultKind::kErrorPassive, "error-passive"},
    {FaultKind::kReplyLength, "reply-len"},
    {FaultKind::kMotorError, "motor-error"},
    {FaultKind::kStaleCounter, "stale-counter"},
    {FaultKind::kBadCrc, "bad-crc"},
    {FaultKind::kFrozen, "frozen"},
    {FaultKind::kTorn, "torn"},
};

bool body_only(FaultKind k) {
  return k == FaultKind::kStaleCounter || k == FaultKind::kBadCrc || k == FaultKind::kFrozen ||
         k == FaultKind::kTorn;
}

bool parse_double(std::string_view s, double* out) {
  if (s.empty()) return false;
  const std::string tmp(s);
  char* end = nullptr;
  *out = std::strtod(tmp.c_str(), &end);
  return end == tmp.c_str() + tmp.size() && std::isfinite(*out);
}

std::vector<std::string_view> split_ws(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

}  // namespace

const char* fault_kind_name(FaultKind k) {
  for (const KindName& n : kKinds) {
    if (n.kind == k) return n.name;
  }
  return "?";
}

bool parse_fault_line(std::string_view line, const profile::RobotProfile& p, Fault* out,
                      bool* is_fault, std::string* error) {
  *is_fault = false;
  const size_t hash = line.find('#');
  if (hash != std::string_view::npos) line = line.substr(0, hash);
  const std::vector<std::string_view> tok = split_ws(line);
  if (tok.empty()) return true;
  if (tok.size() < 3) {
    *error = "fault '" + std::string(line) + "': expected AT_MS KIND TARGET [key=value ...]";
    return false;
  }
  Fault f;
  f.text = std::string(line.substr(line.find(tok[0])));
  double at_ms = 0;
  // At most a year of bus time: the nanosecond conversion must fit an int64 (1e300 ms did not).
  constexpr double kMaxMs = 365.0 * 86400e3;
  if (!parse_double(tok[0], &at_ms) || at_ms < 0 || at_ms > kMaxMs) {
    *error =
        "fault: start time '" + std::string(tok[0]) + "' is not a number of ms in [0, 3.15e10]";
    return false;
  }
  f.start_ns = static_cast<int64_t>(at_ms * 1e6);
  bool known = false;
  for (const KindName& n : kKinds) {
    if (tok[1] == n.name) {
      f.kind = n.kind;
      known = true;
    }
  }
  if (!known) {
    *error = "fault: unknown kind '" + std::string(tok[1]) +
             "' (drop, delay, stuck, noise, silent, bus-off, error-passive, reply-len, "
             "motor-error; body: stale-counter, bad-crc, frozen, torn)";
    return false;
  }
  const std::string target(tok[2]);
  if (target == "body") {
    if (!p.body.present) {
      *error = "fault: target 'body': profile '" + p.name + "' has no body_state node";
      return false;
    }
    if (!body_only(f.kind) && f.kind != FaultKind::kSilent && f.kind != FaultKind::kDrop) {
      *error = "fault: " + std::string(tok[1]) +
               " is a motor fault; the body-state node takes silent, drop, stale-counter, "
               "bad-crc, frozen and torn";
      return false;
    }
    f.body = true;
    f.bus = p.body.bus;
  } else if (body_only(f.kind)) {
    *error = "fault: " + std::string(tok[1]) + " targets the body-state node (body), not '" +
             target + "'";
    return false;
  } else if (target == "all") {
    f.motor = f.bus = -1;
  } else if (target.rfind("bus", 0) == 0 && target.size() > 3) {
    int b = -1;
    const auto r = std::from_chars(target.data() + 3, target.data() + target.size(), b);
    if (r.ec != std::errc() || r.ptr != target.data() + target.size() || b < 0 ||
        b >= p.bus_count) {
      *error = "fault: target '" + target + "': profile '" + p.name + "' has buses 0.." +
               std::to_string(p.bus_count - 1);
      return false;
    }
    f.bus = b;
  } else {
    f.motor = p.find_joint(target);
    if (f.motor < 0) {
      *error =
          "fault: target '" + target + "' is not a joint of profile '" + p.name + "', busN or all";
      return false;
    }
    f.bus = p.motors[f.motor].bus;
  }
  if ((f.kind == FaultKind::kBusOff || f.kind == FaultKind::kErrorPassive) && f.motor >= 0) {
    *error = "fault: " + std::string(tok[1]) + " targets a bus (busN or all), not a joint";
    return false;
  }
  // Defaults per kind, then key=value overrides.
  switch (f.kind) {
    case FaultKind::kDrop:
      f.value = 1.0;
      break;
    case FaultKind::kDelay:
      f.value = 10e6;
      break;
    case FaultKind::kNoisyEncoder:
      f.value = 0.01;
      break;
    case FaultKind::kReplyLength:
      f.value = 5;
      break;
    case FaultKind::kMotorError:
      f.value = 1;
      break;
    default:
      break;
  }
  for (size_t i = 3; i < tok.size(); ++i) {
    const size_t eq = tok[i].find('=');
    double v = 0;
    const std::string key(tok[i].substr(0, eq == std::string_view::npos ? tok[i].size() : eq));
    if (eq == std::string_view::npos || !parse_double(tok[i].substr(eq + 1), &v)) {
      *error = "fault: option '" + std::string(tok[i]) + "' is not key=number";
      return false;
    }
    bool ok = true;
    if (key == "for") {
      ok = v > 0 && v <= kMaxMs;
      if (ok) f.end_ns = f.start_ns + static_cast<int64_t>(v * 1e6);
    } else if (key == "p" && f.kind == FaultKind::kDrop) {
      ok = v >= 0 && v <= 1;
      f.value = v;
    } else if (key == "ms" && f.kind == FaultKind::kDelay) {
      ok = v >= 0 && v <= 10000;
      f.value = v * 1e6;
    } else if (key == "std" && f.kind == FaultKind::kNoisyEncoder) {
      ok = v >= 0 && v <= 10;
      f.value = v;
    } else if (key == "len" && f.kind == FaultKind::kReplyLength) {
      ok = v >= 0 && v <= 8 && v == std::floor(v);
      f.value = v;
    } else if (key == "code" && f.kind == FaultKind::kMotorError) {
      ok = v >= 1 && v <= 255 && v == std::floor(v);
      f.value = v;
    } else {
      *error = "fault: option '" + key + "' does not apply to " + std::string(tok[1]);
      return false;
    }
    if (!ok) {
      *error = "fault: " + key + "=" + std::string(tok[i].substr(eq + 1)) + " is out of range";
      return false;
    }
  }
  *out = f;
  *is_fault = true;
  return true;
}

bool load_fault_file(const std::string& path, const profile::RobotProfile& p,
                     std::vector<Fault>* out, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot open scenario file";
    return false;
  }
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    Fault f;
    bool is_fault = false;
    if (!parse_fault_line(line, p, &f, &is_fault, error)) {
      *error = path + ":" + std::to_string(n) + ": " + *error;
      return false;
    }
    if (is_fault) out->push_back(f);
  }
  return true;
}

bool fault_targets(const Fault& f, const profile::RobotProfile& p, int motor) {
  if (f.body) return false;
  if (f.motor >= 0) return f.motor == motor;
  return f.bus < 0 || p.motors[motor].bus == f.bus;
}

}  // namespace dodont::simbus
