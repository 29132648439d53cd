// Typed reads of model-file metadata (models/FORMAT.md §5.1) for host-side code: configuration
// time in the robot host, the exporter, tools. They allocate (strings, vectors), so they live
// outside the runtime core and are never called from a control loop.
//
// Every reader returns false when the key is absent (leaving *error untouched) or present with
// another type (setting *error to "metadata KEY: expected ..."); callers tell the two apart by
// *error, so a typo'd type is an error, never a silent default.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dodont/runner_keys.h"
#include "dodont/runtime.h"

namespace dodont::metadata {

bool read_int(const Model& m, const std::string& key, int64_t* out, std::string* error);  // any int
bool read_real(const Model& m, const std::string& key, double* out,
               std::string* error);  // f32, f64, int
bool read_numbers(const Model& m, const std::string& key, std::vector<double>* out,
                  std::string* error);  // array of f32, i32 or u32
bool read_strings(const Model& m, const std::string& key, std::vector<std::string>* out,
                  std::string* error);  // a string (one element) or an array of strings

// The same reads of a runner.* key, named by its row of dodont/runner_keys.h.
inline bool read_int(const Model& m, const runner_keys::Key& k, int64_t* out, std::string* error) {
  return read_int(m, k.name, out, error);
}
inline bool read_real(const Model& m, const runner_keys::Key& k, double* out, std::string* error) {
  return read_real(m, k.name, out, error);
}
inline bool read_numbers(const Model& m, const runner_keys::Key& k, std::vector<double>* out,
                         std::string* error) {
  return read_numbers(m, k.name, out, error);
}
inline bool read_strings(const Model& m, const runner_keys::Key& k, std::vector<std::string>* out,
                         std::string* error) {
  return read_strings(m, k.name, out, error);
}

// Every metadata key of the file that starts with "runner." must be a row of runner_keys.h and
// have that row's type (a kString one string): a typo'd key would otherwise be ignored and its
// default used, e.g. a safety threshold the author never meant. False with one line in *error.
bool check_runner_keys(const Model& m, std::string* error);

}  // namespace dodont::metadata
