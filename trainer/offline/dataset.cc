// Offline datasets: collection (random actions or trained skills), the invariants, and the
// model-file container.
#include "offline/dataset.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <span>
#include <stdexcept>

#include "checkpoint/checkpoint_io.h"
#include "envs/env.h"
#include "envs/robot_model.h"
#include "metra/metra.h"
#include "nn/checkpoint.h"
#include "nn/rng.h"

namespace dodont::offline {

namespace {

constexpr const char* kKind = "dataset";

// One matrix of the file: tensor name, member, columns per row (0: the tensor is absent), and
// whether it has one row per transition or one per episode.
struct Column {
  const char* name;
  std::vector<float> Dataset::*data;
  int cols;
  bool per_episode;
};

std::vector<Column> columns(const Dataset& d) {
  using D = Dataset;
  return {{"dataset/obs", &D::obs, d.obs_dim, false},
          {"dataset/action", &D::action, d.action_dim, false},
          {"dataset/next_obs", &D::next_obs, d.obs_dim, false},
          {"dataset/done", &D::done, 1, false},
          {"dataset/qpos", &D::qpos, d.nq, false},
          {"dataset/qvel", &D::qvel, d.nv, false},
          {"dataset/act", &D::act, d.na, false},
          {"dataset/final_qpos", &D::final_qpos, d.nq, true},
          {"dataset/final_qvel", &D::final_qvel, d.nv, true},
          {"dataset/final_act", &D::final_act, d.na, true},
          {"dataset/skill", &D::skill, d.skill_dim, true}};
}

// MuJoCo's doubles as f32: enough to render a frame (the format has no f64 tensors).
void append_f32(const mjtNum* src, int n, std::vector<float>* dst) {
  for (int i = 0; i < n; ++i) dst->push_back(static_cast<float>(src[i]));
}

[[noreturn]] void bad(const std::string& what) {
  throw std::runtime_error(what);
}

// The skill policy of a skills checkpoint (graph "policy", input concat(s, z)) for config.robot;
// returns its skill size.
int load_skill_policy(const CollectConfig& c, nn::Sequential* policy) {
  const std::string& path = c.checkpoint;
  checkpoint::LoadedFile f;
  checkpoint::load_file(path, &f);
  const envs::RobotSpec& spec = envs::robot_spec(c.robot);
  if (model_find_meta(f.model, "dodont.train.env") == format::kNone)
    bad(path + ": not a skills checkpoint (no dodont.train.env)");
  const std::string env = checkpoint::meta_string(f.model, "dodont.train.env");
  if (env != spec.name) bad(path + ": skills of the " + env + ", not the " + spec.name);
  uint32_t skill_dim = 0;
  if (!model_meta_u32(f.model, "dodont.train.skill_dim", &skill_dim) || skill_dim == 0)
    bad(path + ": no dodont.train.skill_dim");
  std::string error;
  if (!nn::read_sequential(f.model, "policy", policy, &error)) bad(path + ": " + error);
  if (policy->in_features() != spec.obs_dim + static_cast<int>(skill_dim))
    bad(path + ": policy reads " + std::to_string(policy->in_features()) + " inputs, not the " +
        std::to_string(spec.obs_dim) + " observations + " + std::to_string(skill_dim) + " skill");
  return static_cast<int>(skill_dim);
}

}  // namespace

void validate(const CollectConfig& c) {
  if (c.policy != "random" && c.policy != "skills")
    bad("--policy: '" + c.policy + "' is not a collection policy (random, skills)");
  if (c.policy == "skills" && c.checkpoint.empty())
    bad("--policy skills needs --checkpoint (a dodont-train skills checkpoint)");
  if (c.policy == "random" && !c.checkpoint.empty())
    bad("--checkpoint is for --policy skills; random actions need no policy");
  if (c.policy == "skills" && c.protocol != envs::Protocol::kMetra)
    bad("--policy skills runs on --protocol metra: the skills read METRA's observation");
  if (c.protocol == envs::Protocol::kStockDmc && c.robot == envs::Robot::kPointMass)
    bad("--protocol dmc: the point mass is ours and has no stock dm_control protocol");
  if (c.episodes < 1) bad("--episodes: " + std::to_string(c.episodes) + ", at least 1");
  if (c.episode_length < 1)
    bad("--episode-length: " + std::to_string(c.episode_length) + ", at least 1");
  const int64_t n = static_cast<int64_t>(c.episodes) * c.episode_length;
  const int obs_dim = envs::robot_spec(c.robot).obs_dim;
  // Each tensor holds at most 2^32 elements (FORMAT.md §5.2).
  if (n * obs_dim > (int64_t{1} << 32))
    bad(std::to_string(n) + " transitions of " + std::to_string(obs_dim) +
        " observations exceed one tensor's 2^32 elements");
}

Dataset collect(const CollectConfig& c) {
  validate(c);
  const envs::RobotSpec& spec = envs::robot_spec(c.robot);
  const int64_t n = static_cast<int64_t>(c.episodes) * c.episode_length;
  envs::Env env(envs::load_robot(c.robot), c.episode_length, c.protocol);
  const mjModel* m = env.mj_model();
  Dataset d;
  d.env = spec.name;
  d.policy = c.policy;
  d.seed = c.seed;
  d.protocol = envs::protocol_name(c.protocol);
  d.obs_dim = env.obs_dim();
  d.action_dim = spec.action_dim;
  d.episode_length = c.episode_length;
  d.action_repeat = env.action_repeat();
  d.nq = m->nq;
  d.nv = m->nv;
  d.na = m->na;
  const auto rows = static_cast<size_t>(n);
  d.obs.reserve(rows * static_cast<size_t>(d.obs_dim));
  d.next_obs.reserve(rows * static_cast<size_t>(d.obs_dim));
  d.action.reserve(rows * static_cast<size_t>(d.action_dim));
  d.qpos.reserve(rows * static_cast<size_t>(d.nq));
  d.qvel.reserve(rows * static_cast<size_t>(d.nv));
  d.act.reserve(rows * static_cast<size_t>(d.na));
  d.episode.reserve(rows);
  d.done.reserve(rows);

  nn::Sequential policy;
  if (c.policy == "skills") d.skill_dim = load_skill_policy(c, &policy);
  d.skill.reserve(static_cast<size_t>(c.episodes) * static_cast<size_t>(d.skill_dim));

  // One stream for resets and random actions: the seed alone fixes the dataset (skills: a second).
  envs::Rng rng(c.seed);
  nn::Rng skill_rng(c.seed);
  std::vector<float> a(static_cast<size_t>(d.action_dim));
  std::vector<float> z(static_cast<size_t>(d.skill_dim));
  nn::Matrix in(d.obs_dim + d.skill_dim, 1);
  for (int e = 0; e < c.episodes; ++e) {
    if (c.stop_flag && *c.stop_flag) bad("interrupted; no dataset written");
    std::span<const float> s = env.reset(rng);
    if (d.skill_dim > 0) {
      metra::sample_skill(skill_rng, z.data(), d.skill_dim);
      d.skill.insert(d.skill.end(), z.begin(), z.end());
      for (int k = 0; k < d.skill_dim; ++k) in(d.obs_dim + k, 0) = z[static_cast<size_t>(k)];
    }
    const mjData* data = env.mj_data();
    for (int t = 0; t < c.episode_length; ++t) {
      d.obs.insert(d.obs.end(), s.begin(), s.end());
      append_f32(data->qpos, d.nq, &d.qpos);
      append_f32(data->qvel, d.nv, &d.qvel);
      append_f32(data->act, d.na, &d.act);
      if (d.skill_dim > 0) {
        for (int k = 0; k < d.obs_dim; ++k) in(k, 0) = s[static_cast<size_t>(k)];
        const nn::ConstView y = policy.forward(in);
        for (size_t k = 0; k < a.size(); ++k)
          a[k] = std::clamp(y(static_cast<nn::Index>(k), 0), -1.0f, 1.0f);
      } else {
        for (float& v : a) v = static_cast<float>(rng.uniform(-1.0, 1.0));
      }
      d.action.insert(d.action.end(), a.begin(), a.end());
      s = env.step(a);
      d.next_obs.insert(d.next_obs.end(), s.begin(), s.end());
      d.episode.push_back(e);
      d.done.push_back(env.done() ? 1.0f : 0.0f);
    }
    append_f32(data->qpos, d.nq, &d.final_qpos);
    append_f32(data->qvel, d.nv, &d.final_qvel);
    append_f32(data->act, d.na, &d.final_act);
  }
  return d;
}

void validate(const Dataset& d) {
  const auto robot = envs::robot_from_name(d.env);
  if (!robot) bad("dataset of an unknown env '" + d.env + "'");
  const envs::RobotSpec& spec = envs::robot_spec(*robot);
  const auto protocol = envs::protocol_from_name(d.protocol);
  if (!protocol) bad("protocol '" + d.protocol + "' is not metra or dmc");
  const bool stock = *protocol == envs::Protocol::kStockDmc;
  const int want_obs = spec.obs_dim - (stock ? envs::global_position_entries(*robot) : 0);
  const int want_repeat = stock ? 1 : spec.action_repeat;
  if (d.action_repeat != want_repeat)
    bad("action repeat " + std::to_string(d.action_repeat) + " is not protocol " + d.protocol +
        "'s " + std::to_string(want_repeat));
  if (d.obs_dim != want_obs || d.action_dim != spec.action_dim || d.nq != spec.nq ||
      d.nv != spec.nv || d.na < 0)
    bad("dims obs " + std::to_string(d.obs_dim) + ", action " + std::to_string(d.action_dim) +
        ", nq " + std::to_string(d.nq) + ", nv " + std::to_string(d.nv) + " are not the " + d.env +
        "'s " + std::to_string(want_obs) + ", " + std::to_string(spec.action_dim) + ", " +
        std::to_string(spec.nq) + ", " + std::to_string(spec.nv));
  if (d.policy != "random" && d.policy != "skills")
    bad("collection policy '" + d.policy + "' is not random or skills");
  if ((d.policy == "skills") != (d.skill_dim > 0))
    bad("skill size " + std::to_string(d.skill_dim) + " for policy " + d.policy);
  if (d.episode_length < 1) bad("episode length " + std::to_string(d.episode_length));
  const int64_t n = d.transitions();
  if (n < 1 || n % d.episode_length != 0)
    bad(std::to_string(n) + " transitions are not whole episodes of " +
        std::to_string(d.episode_length) + " steps");
  const int64_t episodes = d.episodes();
  for (const Column& c : columns(d)) {
    const int64_t want = (c.per_episode ? episodes : n) * c.cols;
    if (static_cast<int64_t>((d.*c.data).size()) != want)
      bad(std::string(c.name) + " holds " + std::to_string((d.*c.data).size()) +
          " values, expected " + std::to_string(want));
  }
  if (static_cast<int64_t>(d.episode.size()) != n)
    bad("dataset/episode holds " + std::to_string(d.episode.size()) + " values, expected " +
        std::to_string(n));
  for (int64_t t = 0; t < n; ++t) {
    const auto i = static_cast<size_t>(t);
    const int64_t e = t / d.episode_length;
    const float end = (t + 1) % d.episode_length == 0 ? 1.0f : 0.0f;
    if (d.episode[i] != e || d.done[i] != end)
      bad("transition " + std::to_string(t) + ": episode " + std::to_string(d.episode[i]) +
          ", done " + std::to_string(static_cast<int>(d.done[i])) + "; expected episode " +
          std::to_string(e) + ", done " + std::to_string(static_cast<int>(end)));
  }
  for (size_t i = 0; i < d.action.size(); ++i) {
    if (!(std::fabs(d.action[i]) <= 1.0f))
      bad("action " + std::to_string(i / static_cast<size_t>(d.action_dim)) +
          " leaves [-1, 1] or is not finite");
  }
}

void write_dataset(const std::string& path, const Dataset& d, const std::string& producer) {
  try {
    validate(d);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  ModelWriter w;
  w.set_string("dodont.kind", kKind);
  w.set_string("dodont.producer", producer);
  w.set_string("dodont.dataset.env", d.env);
  w.set_string("dodont.dataset.policy", d.policy);
  w.set_string("dodont.dataset.protocol", d.protocol);
  w.set_i64("dodont.dataset.seed", static_cast<int64_t>(d.seed));
  w.set_i64("dodont.dataset.transitions", d.transitions());
  w.set_i64("dodont.dataset.episodes", d.episodes());
  w.set_i64("dodont.dataset.episode_length", d.episode_length);
  w.set_u32("dodont.dataset.obs_dim", static_cast<uint32_t>(d.obs_dim));
  w.set_u32("dodont.dataset.action_dim", static_cast<uint32_t>(d.action_dim));
  w.set_u32("dodont.dataset.action_repeat", static_cast<uint32_t>(d.action_repeat));
  w.set_u32("dodont.dataset.nq", static_cast<uint32_t>(d.nq));
  w.set_u32("dodont.dataset.nv", static_cast<uint32_t>(d.nv));
  w.set_u32("dodont.dataset.na", static_cast<uint32_t>(d.na));
  w.set_u32("dodont.dataset.skill_dim", static_cast<uint32_t>(d.skill_dim));
  const envs::RobotSpec& spec = envs::robot_spec(*envs::robot_from_name(d.env));
  w.set_f64("dodont.dataset.env_step_seconds",
            spec.physics_timestep * spec.control_substeps * d.action_repeat);
  const auto n = static_cast<uint32_t>(d.transitions());
  const auto episodes = static_cast<uint32_t>(d.episodes());
  for (const Column& c : columns(d)) {
    if (c.cols == 0) continue;
    const uint32_t rows = c.per_episode ? episodes : n;
    if (c.cols == 1)
      w.add_tensor(c.name, format::DType::kF32, {rows}, (d.*c.data).data());
    else
      w.add_tensor(c.name, format::DType::kF32, {rows, static_cast<uint32_t>(c.cols)},
                   (d.*c.data).data());
  }
  w.add_tensor("dataset/episode", format::DType::kS32, {n}, d.episode.data());
  checkpoint::write_file(path, w);
}

namespace {

uint32_t meta_u32(const Model& m, const char* key) {
  uint32_t v = 0;
  if (!model_meta_u32(m, key, &v)) bad(std::string("no u32 metadata '") + key + "'");
  return v;
}

// Tensor `name` of `rows` x `cols` elements of dtype, copied into dst.
template <typename T>
void read_column(const Model& m, const std::string& name, format::DType dtype, int64_t rows,
                 int cols, std::vector<T>* dst) {
  const uint32_t t = model_find_tensor(m, name.c_str());
  if (t == format::kNone) bad("no tensor '" + name + "'");
  const TensorView v = model_tensor(m, t);
  const bool shape = cols == 1 ? v.rank == 1 && v.dims[0] == rows
                               : v.rank == 2 && v.dims[0] == rows && v.dims[1] == uint32_t(cols);
  if (v.dtype != static_cast<uint32_t>(dtype) || !shape)
    bad("tensor '" + name + "' is not " + (dtype == format::DType::kF32 ? "f32" : "s32") + " [" +
        std::to_string(rows) + (cols == 1 ? "" : ", " + std::to_string(cols)) + "]");
  dst->resize(static_cast<size_t>(v.elements));
  std::memcpy(dst->data(), v.data, static_cast<size_t>(v.elements) * sizeof(T));
}

}  // namespace

Dataset read_dataset(const std::string& path) {
  checkpoint::LoadedFile f;
  checkpoint::load_file(path, &f);
  const Model& m = f.model;
  try {
    std::string kind;
    if (model_find_meta(m, "dodont.kind") != format::kNone)
      kind = checkpoint::meta_string(m, "dodont.kind");
    if (kind != kKind)
      bad("not a dataset (dodont.kind '" + kind + "'; dodont-train collect writes them)");
    Dataset d;
    d.env = checkpoint::meta_string(m, "dodont.dataset.env");
    d.policy = checkpoint::meta_string(m, "dodont.dataset.policy");
    d.protocol = checkpoint::meta_string(m, "dodont.dataset.protocol");
    d.seed = static_cast<uint64_t>(checkpoint::meta_i64(m, "dodont.dataset.seed"));
    const int64_t n = checkpoint::meta_i64(m, "dodont.dataset.transitions");
    const int64_t episodes = checkpoint::meta_i64(m, "dodont.dataset.episodes");
    const int64_t length = checkpoint::meta_i64(m, "dodont.dataset.episode_length");
    if (length < 1 || length > (int64_t{1} << 31) || episodes < 1 ||
        episodes > (int64_t{1} << 32) || n != episodes * length)
      bad(std::to_string(n) + " transitions are not " + std::to_string(episodes) + " episodes of " +
          std::to_string(length) + " steps");
    d.episode_length = static_cast<int>(length);
    d.obs_dim = static_cast<int>(meta_u32(m, "dodont.dataset.obs_dim"));
    d.action_dim = static_cast<int>(meta_u32(m, "dodont.dataset.action_dim"));
    d.action_repeat = static_cast<int>(meta_u32(m, "dodont.dataset.action_repeat"));
    d.nq = static_cast<int>(meta_u32(m, "dodont.dataset.nq"));
    d.nv = static_cast<int>(meta_u32(m, "dodont.dataset.nv"));
    d.na = static_cast<int>(meta_u32(m, "dodont.dataset.na"));
    d.skill_dim = static_cast<int>(meta_u32(m, "dodont.dataset.skill_dim"));
    for (const Column& c : columns(d)) {
      if (c.cols == 0) continue;
      read_column(m, c.name, format::DType::kF32, c.per_episode ? episodes : n, c.cols,
                  &(d.*c.data));
    }
    read_column(m, "dataset/episode", format::DType::kS32, n, 1, &d.episode);
    validate(d);
    return d;
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

}  // namespace dodont::offline
