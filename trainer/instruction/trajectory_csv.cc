// CSV writing and strict parsing of state trajectories.
#include "instruction/trajectory_csv.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace dodont::instruction {

void write_trajectory_csv(const std::string& path, const Trajectory& t) {
  const std::string tmp = path + ".tmp-writing";
  {
    std::ofstream f(tmp);
    if (!f) throw std::runtime_error(path + ": cannot open for writing");
    f << "step";
    for (int i = 0; i < t.obs_dim; ++i) f << ",obs" << i;
    for (int i = 0; i < t.nq; ++i) f << ",qpos" << i;
    for (int i = 0; i < t.nv; ++i) f << ",qvel" << i;
    for (int i = 0; i < t.action_dim; ++i) f << ",act" << i;
    f << '\n';
    char buf[32];
    auto put = [&](double v) {
      std::snprintf(buf, sizeof(buf), ",%.9g", v);
      f << buf;
    };
    for (size_t r = 0; r < t.rows(); ++r) {
      f << r;
      for (const float v : t.obs[r]) put(v);
      for (const double v : t.qpos[r]) put(v);
      for (const double v : t.qvel[r]) put(v);
      for (const float v : t.action[r]) put(v);
      f << '\n';
    }
    if (!f.flush()) throw std::runtime_error(path + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path + ": cannot move the finished file into place");
}

Trajectory read_trajectory_csv(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open the trajectory");
  std::string line;
  if (!std::getline(f, line)) throw std::runtime_error(path + ":1: empty file, expected a header");
  Trajectory t;
  {
    std::stringstream ss(line);
    std::string col;
    std::getline(ss, col, ',');
    if (col != "step") throw std::runtime_error(path + ":1: header must start with 'step'");
    // Columns must come grouped in the documented order.
    int stage = 0;
    while (std::getline(ss, col, ',')) {
      const char* names[] = {"obs", "qpos", "qvel", "act"};
      int* counts[] = {&t.obs_dim, &t.nq, &t.nv, &t.action_dim};
      int s = -1;
      for (int k = 0; k < 4; ++k) {
        if (col.rfind(names[k], 0) == 0 && col.size() > std::string(names[k]).size() &&
            col.substr(std::string(names[k]).size()) == std::to_string(*counts[k])) {
          s = k;
        }
      }
      if (s < stage) {
        throw std::runtime_error(path + ":1: unexpected column '" + col +
                                 "' (expected obs0.., qpos0.., qvel0.., act0.. in order)");
      }
      stage = s;
      ++*counts[s];
    }
    if (t.obs_dim == 0) throw std::runtime_error(path + ":1: no obs columns");
  }
  const size_t cols = static_cast<size_t>(t.obs_dim + t.nq + t.nv + t.action_dim);
  std::vector<double> v(cols);
  for (int lineno = 2; std::getline(f, line); ++lineno) {
    if (line.empty()) continue;
    const char* p = line.c_str();
    char* end = nullptr;
    std::strtol(p, &end, 10);
    if (end == p) throw std::runtime_error(path + ":" + std::to_string(lineno) + ": bad step");
    p = end;
    for (size_t c = 0; c < cols; ++c) {
      if (*p != ',') {
        throw std::runtime_error(path + ":" + std::to_string(lineno) + ": expected " +
                                 std::to_string(cols + 1) + " fields");
      }
      ++p;
      v[c] = std::strtod(p, &end);
      if (end == p) {
        throw std::runtime_error(path + ":" + std::to_string(lineno) + ": field " +
                                 std::to_string(c + 2) + " is not a number");
      }
      p = end;
    }
    if (*p != '\0' && *p != '\r') {
      throw std::runtime_error(path + ":" + std::to_string(lineno) + ": extra fields");
    }
    size_t k = 0;
    t.obs.emplace_back(v.begin(), v.begin() + t.obs_dim);
    k += static_cast<size_t>(t.obs_dim);
    t.qpos.emplace_back(v.begin() + static_cast<std::ptrdiff_t>(k),
                        v.begin() + static_cast<std::ptrdiff_t>(k) + t.nq);
    k += static_cast<size_t>(t.nq);
    t.qvel.emplace_back(v.begin() + static_cast<std::ptrdiff_t>(k),
                        v.begin() + static_cast<std::ptrdiff_t>(k) + t.nv);
    k += static_cast<size_t>(t.nv);
    t.action.emplace_back(v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  }
  if (t.rows() < 2) {
    throw std::runtime_error(path + ": " + std::to_string(t.rows()) +
                             " state row(s); a transition needs 2");
  }
  return t;
}

std::vector<std::string> expand_csv_paths(const std::vector<std::string>& inputs) {
  std::vector<std::string> out;
  for (const std::string& in : inputs) {
    std::error_code ec;
    if (std::filesystem::is_directory(in, ec)) {
      std::vector<std::string> found;
      for (const auto& e : std::filesystem::directory_iterator(in, ec)) {
        if (e.is_regular_file() && e.path().extension() == ".csv") found.push_back(e.path());
      }
      if (found.empty()) throw std::runtime_error(in + ": the directory holds no .csv files");
      std::sort(found.begin(), found.end());
      out.insert(out.end(), found.begin(), found.end());
    } else {
      out.push_back(in);
    }
  }
  return out;
}

}  // namespace dodont::instruction
