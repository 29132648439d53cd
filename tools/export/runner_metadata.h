// The host-facing metadata of a deployable (`runner.*`, firmware_host/DESIGN.md "Runner metadata"):
// checked against the graphs it describes before a model file leaves the exporter, so a robot host
// never meets an observation layout, action mapping or skill table that does not fit its model.
#pragma once

#include <string>
#include <vector>

#include "dodont/runtime.h"

namespace dodont::exporter {

// Checks every `runner.*` key present in m (absent keys take the runner's documented defaults):
// observation names and units against the policy / phi / safety / controller inputs, actions
// against the policy output, the action mode and its offset and scale arrays, the period, the
// skill dimension and named skills, the safety monitor settings and goal indices. False with one
// line naming the key.
bool check_runner_metadata(const Model& m, std::string* error);

struct NamedSkills {
  std::vector<std::string> names;
  std::vector<float> values;  // names.size() x dim, row-major
  int dim = 0;
};
// Reads a JSON object of named skills, {"run_forward": [0.7, 0.7], "stand": [0, 0]}; every skill
// has the same, non-zero number of finite values. False with one line naming the file.
bool read_named_skills(const std::string& path, NamedSkills* out, std::string* error);

}  // namespace dodont::exporter
