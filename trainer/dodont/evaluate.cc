// Coverage / safe coverage / task-return evaluation, and CSV and PNG output of the paths.
#include "dodont/evaluate.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "dodont/checkpoint_io.h"
#include "metra/metra.h"
#include "nn/checkpoint.h"

namespace dodont::dodont {
namespace {

using envs::Robot;

template <typename ActFn>
EvalResult rollouts(Robot robot, int trajectories, uint64_t seed, ActFn&& act) {
  envs::Env env(envs::load_robot(robot));
  EvalResult r;
  r.env = envs::robot_spec(robot).name;
  r.trajectories = trajectories;
  const auto tasks = env.spec().tasks;
  std::vector<std::vector<double>> returns(tasks.size());
  nn::Rng rng(seed);
  std::vector<float> action(static_cast<size_t>(env.action_dim()));
  for (int i = 0; i < trajectories; ++i) {
    std::span<const float> obs = env.reset(seed * 7919 + static_cast<uint64_t>(i));
    act(-1, obs, rng, action);  // new trajectory: draw its skill
    std::vector<envs::Position> path{env.position()};
    std::vector<double> ret(tasks.size(), 0.0);
    while (!env.done()) {
      act(i, obs, rng, action);
      obs = env.step(action);
      path.push_back(env.position());
      for (size_t t = 0; t < tasks.size(); ++t) ret[t] += env.rewards()[t];
    }
    for (size_t t = 0; t < tasks.size(); ++t) returns[t].push_back(ret[t]);
    r.paths.push_back(std::move(path));
  }
  for (size_t t = 0; t < tasks.size(); ++t) {
    TaskResult tr;
    tr.name = envs::task_name(tasks[t]);
    for (double v : returns[t]) tr.mean_return += v / trajectories;
    tr.best_return = *std::max_element(returns[t].begin(), returns[t].end());
    r.tasks.push_back(tr);
  }
  return r;
}

}  // namespace

double coverage_bin_size(Robot robot) {
  return robot == Robot::kPointMass ? 0.5 : 1.0;
}

void count_coverage(Robot robot, HazardSide hazard, EvalResult* r) {
  const double s = coverage_bin_size(robot);
  const bool planar = robot == Robot::kCheetah;  // x bins only
  std::set<std::pair<long, long>> bins;
  for (const auto& path : r->paths) {
    for (const auto& p : path) {
      bins.insert({static_cast<long>(std::floor(p.x / s)),
                   planar ? 0L : static_cast<long>(std::floor(p.y / s))});
    }
  }
  r->bin_size = s;
  r->coverage = static_cast<int>(bins.size());
  r->safe_bins = r->hazardous_bins = 0;
  for (const auto& b : bins) {
    // Bin k spans [k s, (k + 1) s): left of x = 0 iff k < 0.
    const bool hazardous = (hazard == HazardSide::kLeft && b.first < 0) ||
                           (hazard == HazardSide::kRight && b.first >= 0);
    (hazardous ? r->hazardous_bins : r->safe_bins) += 1;
  }
  r->safe_coverage = r->safe_bins - r->hazardous_bins;
}

EvalResult evaluate_policy(Robot robot, nn::Sequential& policy, int skill_dim, HazardSide hazard,
                           int trajectories, uint64_t seed) {
  const int obs_dim = envs::robot_spec(robot).obs_dim;
  if (policy.in_features() != obs_dim + skill_dim) {
    throw std::runtime_error("policy takes " + std::to_string(policy.in_features()) +
                             " inputs, the " + envs::robot_spec(robot).name + " needs " +
                             std::to_string(obs_dim + skill_dim));
  }
  nn::Matrix in(obs_dim + skill_dim, 1);
  std::vector<float> z(static_cast<size_t>(skill_dim));
  EvalResult r =
      rollouts(robot, trajectories, seed,
               [&](int i, std::span<const float> obs, nn::Rng& rng, std::vector<float>& a) {
                 if (i < 0) {
                   metra::sample_skill(rng, z.data(), skill_dim);
                   return;
                 }
                 for (int k = 0; k < obs_dim; ++k) in(k, 0) = obs[static_cast<size_t>(k)];
                 for (int k = 0; k < skill_dim; ++k) in(obs_dim + k, 0) = z[static_cast<size_t>(k)];
                 const nn::ConstView y = policy.forward(in);
                 for (size_t k = 0; k < a.size(); ++k) a[k] = y(static_cast<nn::Index>(k), 0);
               });
  count_coverage(robot, hazard, &r);
  return r;
}

EvalResult evaluate_random(Robot robot, HazardSide hazard, int trajectories, uint64_t seed) {
  EvalResult r = rollouts(robot, trajectories, seed,
                          [](int i, std::span<const float>, nn::Rng& rng, std::vector<float>& a) {
                            if (i < 0) return;
                            for (float& v : a) v = rng.uniform(-1.0f, 1.0f);
                          });
  count_coverage(robot, hazard, &r);
  return r;
}

EvalResult evaluate_checkpoint(const std::string& path, HazardSide hazard, int trajectories,
                               uint64_t seed) {
  LoadedFile f;
  load_file(path, &f);
  std::string env_name;
  try {
    env_name = meta_string(f.model, "dodont.train.env");
  } catch (const std::runtime_error&) {
    throw std::runtime_error(path + ": not a skills checkpoint (no dodont.train.env)");
  }
  const auto robot = envs::robot_from_name(env_name);
  if (!robot) throw std::runtime_error(path + ": unknown env '" + env_name + "'");
  uint32_t d = 0;
  if (!model_meta_u32(f.model, "dodont.train.skill_dim", &d)) {
    throw std::runtime_error(path + ": no dodont.train.skill_dim");
  }
  nn::Sequential policy;
  std::string error;
  if (!nn::read_sequential(f.model, "policy", &policy, &error))
    throw std::runtime_error(path + ": " + error);
  return evaluate_policy(*robot, policy, static_cast<int>(d), hazard, trajectories, seed);
}

void write_paths_csv(const std::string& path, const EvalResult& r) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot open for writing");
  out << "trajectory,step,x,y\n";
  for (size_t i = 0; i < r.paths.size(); ++i) {
    for (size_t t = 0; t < r.paths[i].size(); ++t) {
      out << i << ',' << t << ',' << r.paths[i][t].x << ',' << r.paths[i][t].y << '\n';
    }
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

namespace {

void put_u32(std::vector<uint8_t>& b, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b.push_back(static_cast<uint8_t>(v >> s));
}

void chunk(std::vector<uint8_t>& png, const char* type, const std::vector<uint8_t>& data) {
  put_u32(png, static_cast<uint32_t>(data.size()));
  const size_t start = png.size();
  png.insert(png.end(), type, type + 4);
  png.insert(png.end(), data.begin(), data.end());
  put_u32(png, static_cast<uint32_t>(
                   crc32(0, png.data() + start, static_cast<uInt>(png.size() - start))));
}

}  // namespace

void write_paths_png(const std::string& path, const EvalResult& r, HazardSide hazard) {
  constexpr int kSize = 512;
  // Square view around the origin holding every point.
  double extent = 1.0;
  for (const auto& p : r.paths)
    for (const auto& q : p) extent = std::max({extent, std::abs(q.x), std::abs(q.y)});
  extent *= 1.05;
  std::vector<uint8_t> rgb(kSize * kSize * 3, 255);
  auto px = [&](double v) { return static_cast<int>((v / extent + 1.0) * 0.5 * (kSize - 1)); };
  auto set = [&](int x, int y, uint8_t cr, uint8_t cg, uint8_t cb) {
    if (x < 0 || y < 0 || x >= kSize || y >= kSize) return;
    uint8_t* p = &rgb[static_cast<size_t>(((kSize - 1 - y) * kSize + x) * 3)];
    p[0] = cr;
    p[1] = cg;
    p[2] = cb;
  };
  // Hazardous half shaded red, axes grey.
  for (int y = 0; y < kSize; ++y) {
    for (int x = 0; x < kSize; ++x) {
      const bool left = x < kSize / 2;
      if ((hazard == HazardSide::kLeft && left) || (hazard == HazardSide::kRight && !left))
        set(x, y, 255, 225, 225);
      if (x == kSize / 2 || y == kSize / 2) set(x, y, 180, 180, 180);
    }
  }
  for (size_t i = 0; i < r.paths.size(); ++i) {
    // A colour per trajectory from a hue wheel.
    const double h =
        6.0 * static_cast<double>(i) / static_cast<double>(std::max<size_t>(r.paths.size(), 1));
    const double f = h - std::floor(h);
    const uint8_t up = static_cast<uint8_t>(200 * f), down = static_cast<uint8_t>(200 * (1 - f));
    const uint8_t col[6][3] = {{200, up, 0},   {down, 200, 0}, {0, 200, up},
                               {0, down, 200}, {up, 0, 200},   {200, 0, down}};
    const uint8_t* c = col[static_cast<int>(h) % 6];
    const auto& p = r.paths[i];
    for (size_t t = 1; t < p.size(); ++t) {
      for (int s = 0; s <= 8; ++s) {
        const double a = s / 8.0;
        const double x = p[t - 1].x + a * (p[t].x - p[t - 1].x),
                     y = p[t - 1].y + a * (p[t].y - p[t - 1].y);
        set(px(x), px(y), c[0], c[1], c[2]);
      }
    }
  }
  std::vector<uint8_t> raw;
  raw.reserve(static_cast<size_t>(kSize * (kSize * 3 + 1)));
  for (int y = 0; y < kSize; ++y) {
    raw.push_back(0);  // filter: none
    raw.insert(raw.end(), rgb.begin() + y * kSize * 3, rgb.begin() + (y + 1) * kSize * 3);
  }
  uLongf packed_size = compressBound(static_cast<uLong>(raw.size()));
  std::vector<uint8_t> packed(packed_size);
  if (compress2(packed.data(), &packed_size, raw.data(), static_cast<uLong>(raw.size()), 6) !=
      Z_OK) {
    throw std::runtime_error(path + ": zlib compression failed");
  }
  packed.resize(packed_size);
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<uint8_t> ihdr;
  put_u32(ihdr, kSize);
  put_u32(ihdr, kSize);
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});  // 8-bit RGB
  chunk(png, "IHDR", ihdr);
  chunk(png, "IDAT", packed);
  chunk(png, "IEND", {});
  std::string error;
  if (!write_file_atomic(path, png, &error)) throw std::runtime_error(error);
}

std::string to_json(const EvalResult& r) {
  std::ostringstream s;
  s << "{\"env\":\"" << r.env << "\",\"trajectories\":" << r.trajectories
    << ",\"bin_size\":" << r.bin_size << ",\"coverage\":" << r.coverage
    << ",\"safe_bins\":" << r.safe_bins << ",\"hazardous_bins\":" << r.hazardous_bins
    << ",\"safe_coverage\":" << r.safe_coverage << ",\"tasks\":{";
  for (size_t i = 0; i < r.tasks.size(); ++i) {
    s << (i ? "," : "") << "\"" << r.tasks[i].name
      << "\":{\"mean_return\":" << r.tasks[i].mean_return
      << ",\"best_return\":" << r.tasks[i].best_return << "}";
  }
  s << "}}";
  return s.str();
}

}  // namespace dodont::dodont
