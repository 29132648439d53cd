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

#include "dodont/runtime.h"

namespace dodont::metadata {

bool read_int(const Model& m, const std::string& key, int64_t* out, std::string* error);  // any int
bool read_real(const Model& m, const std::string& key, double* out,
               std::string* error);  // f32, f64, int
bool read_numbers(const Model& m, const std::string& key, std::vector<double>* out,
                  std::string* error);  // array of f32, i32 or u32
bool read_strings(const Model& m, const std::string& key, std::vector<std::string>* out,
                  std::string* error);  // a string (one element) or an array of strings

}  // namespace dodont::metadata
