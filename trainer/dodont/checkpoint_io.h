// Reading and writing the trainer's state in the model container: parameter lists, Adam moments,
// and whole-file helpers (load + validate, write atomically).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "envs/host_layout.h"
#include "nn/adam.h"

namespace dodont::dodont {

// A validated file kept in memory (the Model points into storage).
struct LoadedFile {
  std::vector<uint64_t> storage;
  Model model{};
};
// Throws std::runtime_error "path: reason" when the file is missing or invalid.
void load_file(const std::string& path, LoadedFile* out);
void write_file(const std::string& path, const ModelWriter& w);

// Tensors "<prefix>p<i>" for each parameter.
void add_params(ModelWriter& w, const std::string& prefix, const std::vector<nn::ParamRef>& ps);
// Parameters, moments "<prefix>m<i>" / "<prefix>v<i>" and the step count as metadata.
void add_adam(ModelWriter& w, const std::string& prefix, const std::string& meta_key,
              nn::Adam& adam);
// The reverse; throw std::runtime_error naming the tensor when it is absent or has another size.
void read_params(const Model& m, const std::string& prefix, const std::vector<nn::ParamRef>& ps);
void read_adam(const Model& m, const std::string& prefix, const std::string& meta_key,
               nn::Adam& adam);
// Copies tensor `name` (exactly `count` floats) into dst.
void read_tensor(const Model& m, const std::string& name, float* dst, uint64_t count);
// The robot host's `runner.*` metadata (firmware_host/DESIGN.md) for a policy trained on layout h
// with skill dimension skill_dim: observation names and units, what the actions drive and how,
// the control period, and the safety monitor's defaults. The exporter checks and carries them.
void add_runner_metadata(ModelWriter& w, const envs::HostLayout& h, int skill_dim);
int64_t meta_i64(const Model& m, const std::string& key);
std::string meta_string(const Model& m, const std::string& key);

}  // namespace dodont::dodont
