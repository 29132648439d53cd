// Trainer state <-> model container tensors.
#include "checkpoint/checkpoint_io.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "dodont/file_io.h"
#include "dodont/runner_keys.h"

namespace dodont::checkpoint {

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

void add_sac_state(ModelWriter& w, sac::Sac& sac) {
  add_adam(w, "train/policy/", "dodont.train.adam.policy", *sac.policy_opt);
  add_adam(w, "train/q/", "dodont.train.adam.q", *sac.q_opt);
  add_adam(w, "train/alpha/", "dodont.train.adam.alpha", *sac.alpha_opt);
  add_params(w, "train/q1_target/", sac.q1_target.params());
  add_params(w, "train/q2_target/", sac.q2_target.params());
}

void read_sac_state(const Model& m, sac::Sac& sac) {
  read_adam(m, "train/policy/", "dodont.train.adam.policy", *sac.policy_opt);
  read_adam(m, "train/q/", "dodont.train.adam.q", *sac.q_opt);
  read_adam(m, "train/alpha/", "dodont.train.adam.alpha", *sac.alpha_opt);
  read_params(m, "train/q1_target/", sac.q1_target.params());
  read_params(m, "train/q2_target/", sac.q2_target.params());
}

namespace {

// The replay tensors: name, buffer matrix, rows per transition.
struct ReplayColumn {
  const char* name;
  nn::Matrix metra::ReplayBuffer::*matrix;
  int rows;
};

std::vector<ReplayColumn> replay_columns(const metra::ReplayBuffer& b) {
  using B = metra::ReplayBuffer;
  std::vector<ReplayColumn> cols = {{"train/replay/obs", &B::obs, b.obs_dim()},
                                    {"train/replay/next_obs", &B::next_obs, b.obs_dim()},
                                    {"train/replay/action", &B::action, b.action_dim()},
                                    {"train/replay/done", &B::done, 1},
                                    {"train/replay/score", &B::score, 1}};
  if (b.skill_dim() > 0) cols.push_back({"train/replay/skill", &B::skill, b.skill_dim()});
  return cols;
}

}  // namespace

void write_replay_file(const std::string& path, const metra::ReplayBuffer& buffer,
                       const std::string& producer, const std::string& counter_key,
                       int64_t counter) {
  ModelWriter w;
  w.set_string("dodont.kind", "replay");
  w.set_string("dodont.producer", producer);
  w.set_i64(counter_key, counter);
  w.set_i64("dodont.train.replay.size", buffer.size());
  w.set_i64("dodont.train.replay.next", buffer.next());
  w.set_i64("dodont.train.replay.capacity", buffer.capacity());
  const auto n = static_cast<uint32_t>(buffer.size());
  if (n > 0) {
    for (const ReplayColumn& c : replay_columns(buffer)) {
      const auto rows = static_cast<uint32_t>(c.rows);
      const float* data = (buffer.*c.matrix).data();
      if (rows == 1)
        w.add_tensor(c.name, format::DType::kF32, {n}, data);
      else
        w.add_tensor(c.name, format::DType::kF32, {n, rows}, data);
    }
  }
  write_file(path, w);
}

std::string replay_file_name(int64_t counter) {
  return "replay-" + std::to_string(counter) + ".dodont";
}

void drop_older_replay(const std::string& dir, const std::string& current, std::string* previous) {
  if (!previous->empty() && *previous != current) {
    std::error_code ec;
    std::filesystem::remove(dir + "/" + *previous, ec);
  }
  *previous = current;
}

void read_replay_file(const std::string& path, const std::string& counter_key, int64_t counter,
                      metra::ReplayBuffer* buffer) {
  LoadedFile f;
  load_file(path, &f);
  const Model& m = f.model;
  int64_t size = 0, next = 0, capacity = 0;
  try {
    if (meta_i64(m, counter_key) != counter)
      throw std::runtime_error("written at " + counter_key.substr(counter_key.rfind('.') + 1) +
                               " " + std::to_string(meta_i64(m, counter_key)) +
                               ", the checkpoint at " + std::to_string(counter));
    size = meta_i64(m, "dodont.train.replay.size");
    next = meta_i64(m, "dodont.train.replay.next");
    // Files of before the capacity key held a ring no larger than the buffer they came from.
    capacity = model_find_meta(m, "dodont.train.replay.capacity") != format::kNone
                   ? meta_i64(m, "dodont.train.replay.capacity")
                   : buffer->capacity();
    if (size < 0 || size > capacity || next < 0 || (size > 0 && next >= capacity) ||
        (size < capacity && next != size % capacity))
      throw std::runtime_error("replay fill " + std::to_string(size) + " / next " +
                               std::to_string(next) + " does not fit capacity " +
                               std::to_string(capacity));
    if (size == 0) {
      buffer->set_fill(0, 0);
      return;
    }
    const std::vector<ReplayColumn> cols = replay_columns(*buffer);
    std::vector<const float*> src;
    for (const ReplayColumn& c : cols) {
      const uint32_t t = model_find_tensor(m, c.name);
      if (t == format::kNone) throw std::runtime_error("no tensor '" + std::string(c.name) + "'");
      const TensorView v = model_tensor(m, t);
      if (v.dtype != static_cast<uint32_t>(format::DType::kF32) ||
          v.elements != static_cast<uint64_t>(size) * static_cast<uint64_t>(c.rows))
        throw std::runtime_error("tensor '" + std::string(c.name) +
                                 "' does not match this run's sizes");
      src.push_back(static_cast<const float*>(v.data));
    }
    if (capacity == buffer->capacity()) {
      for (size_t k = 0; k < cols.size(); ++k)
        std::memcpy((buffer->*cols[k].matrix).data(), src[k],
                    static_cast<size_t>(size) * static_cast<size_t>(cols[k].rows) * sizeof(float));
      buffer->set_fill(size, next);
      return;
    }
    // Another capacity: the newest transitions, oldest first.
    const int64_t keep = std::min(size, buffer->capacity());
    const int64_t oldest = size < capacity ? 0 : next;  // ring position of the oldest transition
    for (int64_t j = 0; j < keep; ++j) {
      const int64_t from = (oldest + size - keep + j) % capacity;
      for (size_t k = 0; k < cols.size(); ++k) {
        const auto rows = static_cast<size_t>(cols[k].rows);
        std::memcpy((buffer->*cols[k].matrix).data() + static_cast<size_t>(j) * rows,
                    src[k] + static_cast<size_t>(from) * rows, rows * sizeof(float));
      }
    }
    buffer->set_fill(keep, keep % buffer->capacity());
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

void add_runner_metadata(ModelWriter& w, const envs::HostLayout& h, int skill_dim) {
  w.set_array_string(runner_keys::kObservation.name, h.observation);
  w.set_array_string(runner_keys::kObservationUnit.name, h.observation_unit);
  w.set_array_string(runner_keys::kAction.name, h.action);
  w.set_string(runner_keys::kActionMode.name, h.action_mode);
  if (h.action_mode == "servo") {
    w.set_array_f32(runner_keys::kServoCtrlOffset.name, h.action_offset);
    w.set_array_f32(runner_keys::kServoCtrlScale.name, h.action_scale);
    w.set_array_string(runner_keys::kServoJoints.name, h.servo_joints);
    w.set_array_f32(runner_keys::kServoTransmission.name, h.servo_transmission);
    w.set_array_f32(runner_keys::kServoKp.name, h.servo_kp);
    w.set_array_f32(runner_keys::kServoTauS.name, h.servo_tau_s);
  } else {
    const bool torque = h.action_mode == "torque";
    w.set_array_f32(torque ? runner_keys::kActionOffsetNm.name : runner_keys::kActionOffsetRad.name,
                    h.action_offset);
    w.set_array_f32(torque ? runner_keys::kActionScaleNm.name : runner_keys::kActionScaleRad.name,
                    h.action_scale);
  }
  w.set_i64(runner_keys::kPeriodNs.name, h.period_ns);
  w.set_u32(runner_keys::kSkillDim.name, static_cast<uint32_t>(skill_dim));
  // The monitor's defaults, written out so the host never has to guess them (DESIGN.md).
  w.set_f32(runner_keys::kSafetyThreshold.name, 0.5f);
  w.set_f32(runner_keys::kSafetyRecover.name, 0.6f);
  w.set_u32(runner_keys::kSafetyWindow.name, 10);
  w.set_string(runner_keys::kSafetyFallback.name, "damp");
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

}  // namespace dodont::checkpoint
