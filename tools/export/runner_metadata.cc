// Checks of the runner.* keys against the graphs of a deployable (the runner's own rules,
// firmware_host/runner/ and its stages, applied before the file reaches a robot).
#include "export/runner_metadata.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "dodont/metadata.h"

namespace dodont::exporter {
namespace {

struct Checker {
  const Model& m;
  std::string* error;

  bool fail(const std::string& message) {
    *error = message;
    return false;
  }
  // Absent: false with *error empty; present with another type: false with *error set.
  bool strings(const char* key, std::vector<std::string>* out) {
    return metadata::read_strings(m, key, out, error);
  }
  bool numbers(const char* key, std::vector<double>* out) {
    return metadata::read_numbers(m, key, out, error);
  }
  bool integer(const char* key, int64_t* out) { return metadata::read_int(m, key, out, error); }
  bool real(const char* key, double* out) { return metadata::read_real(m, key, out, error); }

  uint32_t graph(const char* name) { return model_find_graph(m, name); }
  uint64_t elements(uint32_t g, bool input, uint32_t i) {
    const GraphView v = model_graph(m, g);
    return model_value(m, input ? v.inputs[i] : v.outputs[i]).elements;
  }
};

std::string num(uint64_t v) {
  return std::to_string(v);
}

bool seen_name(const std::vector<std::string>& names, const std::string& n) {
  for (const auto& x : names) {
    if (x == n) return true;
  }
  return false;
}

// What the sections of check_runner_metadata pass on to the later ones.
struct Keys {
  std::vector<std::string> obs;  // runner.observation
  bool has_obs = false;
  int64_t skill_dim = -1;          // runner.skill_dim, else the policy's skill input
  uint64_t actions = 0;            // policy.output0's elements
  std::vector<std::string> names;  // runner.skill_names
};

// runner.observation (KIND:NAME entries) and runner.observation_unit (one per entry).
bool check_observation(Checker& c, Keys* keys) {
  std::string* error = c.error;
  std::vector<std::string>& obs = keys->obs;
  std::vector<std::string> units;
  keys->has_obs = c.strings(runner_keys::kObservation.name, &obs);
  if (!error->empty()) return false;
  if (keys->has_obs) {
    if (obs.empty()) return c.fail(std::string(runner_keys::kObservation.name) + " is empty");
    for (size_t k = 0; k < obs.size(); ++k) {
      const size_t colon = obs[k].find(':');
      if (colon == 0 || colon == std::string::npos || colon + 1 == obs[k].size()) {
        return c.fail(std::string(runner_keys::kObservation.name) + "[" + num(k) + "] '" + obs[k] +
                      "': expected KIND:NAME (q:JOINT, qd:JOINT, tau:JOINT, ...)");
      }
    }
  }
  if (c.strings(runner_keys::kObservationUnit.name, &units)) {
    if (!keys->has_obs)
      return c.fail(std::string(runner_keys::kObservationUnit.name) + " without " +
                    runner_keys::kObservation.name);
    if (units.size() != obs.size()) {
      return c.fail(std::string(runner_keys::kObservationUnit.name) + " has " + num(units.size()) +
                    " entries, " + std::string(runner_keys::kObservation.name) + " " +
                    num(obs.size()));
    }
  }
  return error->empty();
}

// runner.skill_dim and the graphs' sizes against the observation: the policy's (obs, z), phi,
// the safety scorer's (s, s'), the controller's z. Sets keys->skill_dim and keys->actions.
bool check_graph_sizes(Checker& c, Keys* keys) {
  std::string* error = c.error;
  const Model& m = c.m;
  const uint32_t policy = c.graph("policy"), phi = c.graph("phi"), safety = c.graph("safety"),
                 controller = c.graph("controller");
  const std::vector<std::string>& obs = keys->obs;
  const bool has_obs = keys->has_obs;
  int64_t& skill_dim = keys->skill_dim;
  uint64_t& actions = keys->actions;
  if (c.integer(runner_keys::kSkillDim.name, &skill_dim) && (skill_dim < 1 || skill_dim > 64)) {
    return c.fail(std::string(runner_keys::kSkillDim.name) + " " + std::to_string(skill_dim) +
                  " outside 1..64");
  }
  if (!error->empty()) return false;

  // policy: (obs, z) as two inputs, or one obs ++ z input
  if (policy != format::kNone) {
    const GraphView g = model_graph(m, policy);
    const uint64_t in0 = c.elements(policy, true, 0);
    const uint64_t z = g.input_count == 2 ? c.elements(policy, true, 1)
                       : skill_dim > 0    ? static_cast<uint64_t>(skill_dim)
                                          : 0;
    if (g.input_count == 2 && skill_dim > 0 && z != static_cast<uint64_t>(skill_dim)) {
      return c.fail(std::string(runner_keys::kSkillDim.name) + " is " + std::to_string(skill_dim) +
                    ", the policy's skill input has " + num(z) + " elements");
    }
    if (has_obs && z > 0) {
      const uint64_t want = g.input_count == 2 ? obs.size() : obs.size() + z;
      if (in0 != want) {
        return c.fail(std::string(runner_keys::kObservation.name) + " names " + num(obs.size()) +
                      " elements, policy.input0 has " + num(in0) +
                      (g.input_count == 2 ? "" : " (observation then " + num(z) + " skill)"));
      }
    }
    actions = c.elements(policy, false, 0);
    if (skill_dim < 0 && z > 0) skill_dim = static_cast<int64_t>(z);  // for the named skills
  }
  if (has_obs && phi != format::kNone && c.elements(phi, true, 0) != obs.size()) {
    return c.fail(std::string(runner_keys::kObservation.name) + " names " + num(obs.size()) +
                  " elements, phi.input0 has " + num(c.elements(phi, true, 0)));
  }
  if (has_obs && safety != format::kNone) {
    const GraphView g = model_graph(m, safety);
    const bool ok = g.input_count == 1 ? c.elements(safety, true, 0) == 2 * obs.size()
                                       : c.elements(safety, true, 0) == obs.size() &&
                                             c.elements(safety, true, 1) == obs.size();
    if (!ok) {
      return c.fail("safety graph does not score (s, s') over the " + num(obs.size()) +
                    std::string(" observation elements ") + runner_keys::kObservation.name +
                    " names");
    }
  }
  if (controller != format::kNone && skill_dim > 0 &&
      c.elements(controller, false, 0) != static_cast<uint64_t>(skill_dim)) {
    return c.fail("controller.output0 has " + num(c.elements(controller, false, 0)) +
                  std::string(" elements, ") + runner_keys::kSkillDim.name + " is " +
                  std::to_string(skill_dim));
  }

  return true;
}

// runner.action, runner.action_mode and each mode's keys (servo transmission, offsets, scales),
// runner.period_ns.
bool check_actions(Checker& c, const Keys& keys) {
  std::string* error = c.error;
  const uint32_t policy = c.graph("policy");
  const uint64_t actions = keys.actions;
  // actions
  std::vector<std::string> action, mode_v;
  const bool has_action = c.strings(runner_keys::kAction.name, &action);
  if (!error->empty()) return false;
  if (has_action && policy != format::kNone && action.size() != actions) {
    return c.fail(std::string(runner_keys::kAction.name) + " names " + num(action.size()) +
                  " joints, policy.output0 has " + num(actions) + " actions");
  }
  std::string mode = "position";
  if (c.strings(runner_keys::kActionMode.name, &mode_v)) mode = mode_v.empty() ? "" : mode_v[0];
  if (!error->empty()) return false;
  if (mode != "position" && mode != "torque" && mode != "servo") {
    return c.fail(std::string(runner_keys::kActionMode.name) + " '" + mode +
                  "': expected position, torque or servo");
  }
  if (mode == "servo") {
    // Host-side servos (firmware_host/runner/servo_model.h): one entry per actuator, and the
    // transmission over the named hinges.
    std::vector<std::string> joints;
    if (!c.strings(runner_keys::kServoJoints.name, &joints) || joints.empty())
      return error->empty() ? c.fail(std::string(runner_keys::kActionMode.name) + " servo needs " +
                                     runner_keys::kServoJoints.name)
                            : false;
    const uint64_t n = has_action ? action.size() : actions;
    for (const char* key : {runner_keys::kServoKp.name, runner_keys::kServoTauS.name,
                            runner_keys::kServoCtrlOffset.name, runner_keys::kServoCtrlScale.name,
                            runner_keys::kServoTransmission.name}) {
      std::vector<double> v;
      if (!c.numbers(key, &v))
        return error->empty()
                   ? c.fail(std::string(runner_keys::kActionMode.name) + " servo needs " + key)
                   : false;
      const uint64_t want =
          std::string(key) == runner_keys::kServoTransmission.name ? n * joints.size() : n;
      if (v.size() != want) {
        return c.fail(std::string(key) + " has " + num(v.size()) + " entries, " + num(want) +
                      " expected");
      }
      for (double x : v) {
        if (!std::isfinite(x)) return c.fail(std::string(key) + " has a non-finite entry");
      }
    }
  }
  // Each of offset and scale: the mode's own key, and the other mode's, which must be absent.
  namespace rk = runner_keys;
  const bool torque = mode == "torque";
  const struct {
    const rk::Key& own;
    const rk::Key& other;
    bool scale;
  } joint_maps[] = {
      {torque ? rk::kActionOffsetNm : rk::kActionOffsetRad,
       torque ? rk::kActionOffsetRad : rk::kActionOffsetNm, false},
      {torque ? rk::kActionScaleNm : rk::kActionScaleRad,
       torque ? rk::kActionScaleRad : rk::kActionScaleNm, true},
  };
  for (const auto& key : joint_maps) {
    std::vector<double> v;
    if (c.numbers(key.other.name, &v)) {
      return c.fail(std::string(key.other.name) + " given, but " + rk::kActionMode.name + " is " +
                    mode);
    }
    if (!error->empty()) return false;
    const bool present = c.numbers(key.own.name, &v);
    if (!error->empty()) return false;
    if (!present) {
      if (torque)
        return c.fail(std::string(rk::kActionMode.name) + " torque needs " + key.own.name);
      continue;
    }
    const uint64_t n = has_action ? action.size() : actions;
    if (n > 0 && v.size() != n) {
      return c.fail(std::string(key.own.name) + " has " + num(v.size()) + " entries for " + num(n) +
                    " actions");
    }
    for (double x : v) {
      if (!std::isfinite(x) || (key.scale && x == 0)) {
        return c.fail(std::string(key.own.name) + " has a " +
                      (std::isfinite(x) ? "zero" : "non-finite") + " entry");
      }
    }
  }

  int64_t period = 0;
  if (c.integer(runner_keys::kPeriodNs.name, &period) && !runner_keys::kPeriodNs.in_range(period)) {
    return c.fail(std::string(runner_keys::kPeriodNs.name) + " " + std::to_string(period) +
                  " outside [100 us, 1 s]");
  }
  return error->empty();
}

// runner.skill_names with runner.skills: unique names, finite values, names x skill_dim.
bool check_named_skills(Checker& c, Keys* keys) {
  std::string* error = c.error;
  const int64_t skill_dim = keys->skill_dim;
  std::vector<std::string>& names = keys->names;
  // named skills
  std::vector<double> table;
  const bool has_names = c.strings(runner_keys::kSkillNames.name, &names);
  if (!error->empty()) return false;
  const bool has_table = c.numbers(runner_keys::kSkills.name, &table);
  if (!error->empty()) return false;
  if (has_names != has_table)
    return c.fail(std::string(runner_keys::kSkillNames.name) + " and " + runner_keys::kSkills.name +
                  " come together");
  if (has_names) {
    std::set<std::string> seen;
    for (const auto& n : names) {
      if (n.empty() || !seen.insert(n).second)
        return c.fail(std::string(runner_keys::kSkillNames.name) + ": empty or repeated name '" +
                      n + "'");
    }
    if (skill_dim < 1) {
      return c.fail(std::string(runner_keys::kSkills.name) + " needs the skill dimension: " +
                    runner_keys::kSkillDim.name + " or a policy (obs, z)");
    }
    if (table.size() != names.size() * static_cast<size_t>(skill_dim)) {
      return c.fail(std::string(runner_keys::kSkills.name) + " has " + num(table.size()) +
                    " values, " + num(names.size()) + " skills x " + std::to_string(skill_dim) +
                    " expected");
    }
    for (double x : table) {
      if (!std::isfinite(x))
        return c.fail(std::string(runner_keys::kSkills.name) + " has a non-finite value");
    }
  }

  return true;
}

// The safety monitor's keys, the goal indices and the controller interval.
bool check_monitor_and_goals(Checker& c, const Keys& keys) {
  std::string* error = c.error;
  const std::vector<std::string>& names = keys.names;
  const std::vector<std::string>& obs = keys.obs;
  const bool has_obs = keys.has_obs;
  // safety monitor
  double threshold = 0.5, recover = 0.6;
  const bool has_threshold = c.real(runner_keys::kSafetyThreshold.name, &threshold);
  if (!error->empty()) return false;
  if (has_threshold && !(threshold >= 0 && threshold <= 1)) {
    return c.fail(std::string(runner_keys::kSafetyThreshold.name) + " " +
                  std::to_string(threshold) + " outside [0, 1]");
  }
  if (!c.real(runner_keys::kSafetyRecover.name, &recover)) {
    if (!error->empty()) return false;
    recover = threshold + 0.1;
  }
  if (!(recover >= threshold))
    return c.fail(std::string(runner_keys::kSafetyRecover.name) + " is below " +
                  runner_keys::kSafetyThreshold.name);
  double max_age_ms = 0;
  if (c.real(runner_keys::kFrameMaxAgeMs.name, &max_age_ms) &&
      !runner_keys::kFrameMaxAgeMs.in_range(max_age_ms)) {
    return c.fail(std::string(runner_keys::kFrameMaxAgeMs.name) + " " + std::to_string(max_age_ms) +
                  " outside (0, 1000]");
  }
  if (!error->empty()) return false;
  int64_t window = 10;
  if (c.integer(runner_keys::kSafetyWindow.name, &window) &&
      !runner_keys::kSafetyWindow.in_range(window)) {
    return c.fail(std::string(runner_keys::kSafetyWindow.name) + " " + std::to_string(window) +
                  " outside 1..256");
  }
  if (!error->empty()) return false;
  std::vector<std::string> fallback;
  if (c.strings(runner_keys::kSafetyFallback.name, &fallback)) {
    const std::string f = fallback.empty() ? "" : fallback[0];
    if (f != "damp" && !seen_name(names, f)) {
      return c.fail(std::string(runner_keys::kSafetyFallback.name) + " '" + f +
                    "' is neither damp nor a named skill");
    }
  }
  if (!error->empty()) return false;

  std::vector<double> goal;
  if (c.numbers(runner_keys::kGoalIndices.name, &goal)) {
    for (double g : goal) {
      if (g < 0 || (has_obs && g >= static_cast<double>(obs.size())) || g != std::floor(g)) {
        return c.fail(std::string(runner_keys::kGoalIndices.name) + ": " + std::to_string(g) +
                      " is not an observation index");
      }
    }
  }
  if (!error->empty()) return false;
  int64_t interval = 50;
  if (c.integer(runner_keys::kControllerInterval.name, &interval) &&
      !runner_keys::kControllerInterval.in_range(interval)) {
    return c.fail(std::string(runner_keys::kControllerInterval.name) + " " +
                  std::to_string(interval) + " outside 1..100000");
  }
  return error->empty();
}

}  // namespace

bool check_runner_metadata(const Model& m, std::string* error) {
  error->clear();
  if (!metadata::check_runner_keys(m, error)) return false;
  Checker c{m, error};
  Keys k;
  return check_observation(c, &k) && check_graph_sizes(c, &k) && check_actions(c, k) &&
         check_named_skills(c, &k) && check_monitor_and_goals(c, k);
}

bool read_named_skills(const std::string& path, NamedSkills* out, std::string* error) {
  std::ifstream f(path);
  if (!f) {
    *error = path + ": cannot open";
    return false;
  }
  nlohmann::ordered_json j;
  try {
    f >> j;
  } catch (const nlohmann::ordered_json::exception& e) {
    *error = path + ": not JSON (" + std::string(e.what()) + ")";
    return false;
  }
  if (!j.is_object() || j.empty()) {
    *error = path + ": expected an object of named skills, {\"name\": [z1, z2, ...], ...}";
    return false;
  }
  *out = NamedSkills{};
  for (const auto& [name, z] : j.items()) {
    if (!z.is_array() || z.empty() || (out->dim && static_cast<int>(z.size()) != out->dim)) {
      *error = path + ": skill '" + name +
               "' must be a non-empty array of numbers, as long as the others";
      return false;
    }
    out->dim = static_cast<int>(z.size());
    for (const auto& x : z) {
      if (!x.is_number() || !std::isfinite(x.get<double>())) {
        *error = path + ": skill '" + name + "' has a value that is not a finite number";
        return false;
      }
      out->values.push_back(x.get<float>());
    }
    out->names.push_back(name);
  }
  return true;
}

}  // namespace dodont::exporter
