// Reading and writing the trainer's state in the model container: parameter lists, Adam moments,
// and whole-file helpers (load + validate, write atomically).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dodont/file_io.h"
#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "envs/host_layout.h"
#include "metra/replay_buffer.h"
#include "nn/adam.h"
#include "sac/sac.h"

namespace dodont::checkpoint {

// A validated file kept in memory (the Model points into storage).
struct LoadedFile {
  FileStorage storage;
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
// SAC's training state beyond its graphs: policy, critics and temperature with their Adam moments,
// and the target critics (tensors "train/policy/...", "train/q/...", "train/alpha/...",
// "train/q{1,2}_target/...").
void add_sac_state(ModelWriter& w, sac::Sac& sac);
void read_sac_state(const Model& m, sac::Sac& sac);
// A replay file ("dodont.kind" replay): the ring's columns as stored and its fill, plus the
// counter ("dodont.train.epoch" or "dodont.train.steps") of the checkpoint that names it.
void write_replay_file(const std::string& path, const metra::ReplayBuffer& buffer,
                       const std::string& producer, const std::string& counter_key,
                       int64_t counter);
// "replay-<counter>.dodont": the replay file a checkpoint at that epoch or step names.
std::string replay_file_name(int64_t counter);
// After a checkpoint naming `current` is written: removes dir/*previous (when it is another file)
// and makes current the previous one.
void drop_older_replay(const std::string& dir, const std::string& current, std::string* previous);
// Refills `buffer` from such a file. A buffer of the same capacity gets the ring as it was (so a
// resumed run samples what an uninterrupted one would); another capacity gets the newest
// transitions, oldest first. Throws std::runtime_error "path: reason" when the file does not
// belong to the checkpoint (counter) or to this buffer (sizes).
void read_replay_file(const std::string& path, const std::string& counter_key, int64_t counter,
                      metra::ReplayBuffer* buffer);
// Copies tensor `name` (exactly `count` floats) into dst.
void read_tensor(const Model& m, const std::string& name, float* dst, uint64_t count);
// The robot host's `runner.*` metadata (firmware_host/DESIGN.md) for a policy trained on layout h
// with skill dimension skill_dim: observation names and units, what the actions drive and how,
// the control period, and the safety monitor's defaults. The exporter checks and carries them.
void add_runner_metadata(ModelWriter& w, const envs::HostLayout& h, int skill_dim);
int64_t meta_i64(const Model& m, const std::string& key);
std::string meta_string(const Model& m, const std::string& key);

}  // namespace dodont::checkpoint
