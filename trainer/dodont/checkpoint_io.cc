// Trainer state <-> model container tensors.
#include "dodont/checkpoint_io.h"

#include <cstring>
#include <stdexcept>

namespace dodont::dodont {

void load_file(const std::string& path, LoadedFile* out) {
  size_t size = 0;
  std::string error;
  if (!read_file_aligned(path, &out->storage, &size, &error)) throw std::runtime_error(error);
  Error err;
  if (model_load(reinterpret_cast<const uint8_t*>(out->storage.data()), size, &out->model, &err) !=
      Status::kOk) {
    throw std::runtime_error(path + ": " + err.message);
  }
}

void write_file(const std::string& path, const ModelWriter& w) {
  std::vector<uint8_t> bytes;
  std::string error;
  if (!w.finish(&bytes, &error) || !write_file_atomic(path, bytes, &error)) {
    throw std::runtime_error(path + ": " + error);
  }
}

void add_params(ModelWriter& w, const std::string& prefix, const std::vector<nn::ParamRef>& ps) {
  for (size_t i = 0; i < ps.size(); ++i) {
    w.add_tensor(prefix + "p" + std::to_string(i), format::DType::kF32,
                 {static_cast<uint32_t>(ps[i].size)}, ps[i].value);
  }
}

void add_adam(ModelWriter& w, const std::string& prefix, const std::string& meta_key,
              nn::Adam& adam) {
  add_params(w, prefix, adam.params());
  for (size_t i = 0; i < adam.params().size(); ++i) {
    const auto n = static_cast<uint32_t>(adam.params()[i].size);
    w.add_tensor(prefix + "m" + std::to_string(i), format::DType::kF32, {n}, adam.m(i).data());
    w.add_tensor(prefix + "v" + std::to_string(i), format::DType::kF32, {n}, adam.v(i).data());
  }
  w.set_i64(meta_key, adam.steps());
}

void read_tensor(const Model& m, const std::string& name, float* dst, uint64_t count) {
  const uint32_t t = model_find_tensor(m, name.c_str());
  if (t == format::kNone) throw std::runtime_error("checkpoint has no tensor '" + name + "'");
  const TensorView v = model_tensor(m, t);
  if (v.dtype != static_cast<uint32_t>(format::DType::kF32) || v.elements != count) {
    throw std::runtime_error("checkpoint tensor '" + name + "' has " + std::to_string(v.elements) +
                             " elements, expected " + std::to_string(count) +
                             " f32 (different network sizes?)");
  }
  std::memcpy(dst, v.data, count * sizeof(float));
}

void read_params(const Model& m, const std::string& prefix, const std::vector<nn::ParamRef>& ps) {
  for (size_t i = 0; i < ps.size(); ++i) {
    read_tensor(m, prefix + "p" + std::to_string(i), ps[i].value,
                static_cast<uint64_t>(ps[i].size));
  }
}

void read_adam(const Model& m, const std::string& prefix, const std::string& meta_key,
               nn::Adam& adam) {
  read_params(m, prefix, adam.params());
  for (size_t i = 0; i < adam.params().size(); ++i) {
    const auto n = static_cast<uint64_t>(adam.params()[i].size);
    read_tensor(m, prefix + "m" + std::to_string(i), adam.m(i).data(), n);
    read_tensor(m, prefix + "v" + std::to_string(i), adam.v(i).data(), n);
  }
  adam.set_steps(meta_i64(m, meta_key));
}

void add_runner_metadata(ModelWriter& w, const envs::HostLayout& h, int skill_dim) {
  w.set_array_string("runner.observation", h.observation);
  w.set_array_string("runner.observation_unit", h.observation_unit);
  w.set_array_string("runner.action", h.action);
  w.set_string("runner.action_mode", h.action_mode);
  const std::string unit = h.action_mode == "torque" ? "_nm" : "_rad";
  w.set_array_f32("runner.action_offset" + unit, h.action_offset);
  w.set_array_f32("runner.action_scale" + unit, h.action_scale);
  w.set_i64("runner.period_ns", h.period_ns);
  w.set_u32("runner.skill_dim", static_cast<uint32_t>(skill_dim));
  // The monitor's defaults, written out so the host never has to guess them (DESIGN.md).
  w.set_f32("runner.safety_threshold", 0.5f);
  w.set_f32("runner.safety_recover", 0.6f);
  w.set_u32("runner.safety_window", 10);
  w.set_string("runner.safety_fallback", "damp");
}

int64_t meta_i64(const Model& m, const std::string& key) {
  int64_t v = 0;
  if (!model_meta_i64(m, key.c_str(), &v)) {
    throw std::runtime_error("file has no i64 metadata '" + key + "'");
  }
  return v;
}

std::string meta_string(const Model& m, const std::string& key) {
  const char* s = nullptr;
  uint32_t n = 0;
  if (!model_meta_string(m, key.c_str(), &s, &n)) {
    throw std::runtime_error("file has no string metadata '" + key + "'");
  }
  return std::string(s, n);
}

}  // namespace dodont::dodont
