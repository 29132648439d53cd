// Camera records: JSON sidecars, checkpoint metadata and the scorer's view check.
#include "instruction/camera_record.h"

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace dodont::instruction {

namespace {

const char* camera_mode_name(int mode) {
  switch (mode) {
    case mjCAMLIGHT_FIXED:
      return "fixed";
    case mjCAMLIGHT_TRACK:
      return "track";
    case mjCAMLIGHT_TRACKCOM:
      return "trackcom";
    case mjCAMLIGHT_TARGETBODY:
      return "targetbody";
    case mjCAMLIGHT_TARGETBODYCOM:
      return "targetbodycom";
    default:
      return "unknown";
  }
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

}  // namespace

CameraRecord camera_record(const mjModel* m, const std::string& env,
                           const render::RenderConfig& config) {
  CameraRecord r;
  r.env = env;
  r.camera = config.camera.name;
  r.width = config.width;
  r.height = config.height;
  r.floor = render::floor_name(config.floor);
  if (r.camera.rfind("follow:", 0) == 0) {
    r.mode = "follow";
    r.distance = config.camera.distance;
    r.lag = config.camera.lag;
  } else {
    const int id = mj_name2id(m, mjOBJ_CAMERA, r.camera.c_str());
    r.mode = id < 0 ? "unknown" : camera_mode_name(m->cam_mode[id]);
  }
  return r;
}

std::string to_json(const CameraRecord& r) {
  const nlohmann::ordered_json j = {
      {"env", r.env}, {"camera", r.camera}, {"mode", r.mode},     {"distance", r.distance},
      {"lag", r.lag}, {"width", r.width},   {"height", r.height}, {"floor", r.floor}};
  return j.dump();
}

CameraRecord camera_record_from_json(const std::string& text, const std::string& where) {
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    CameraRecord r;
    r.env = j.at("env").get<std::string>();
    r.camera = j.at("camera").get<std::string>();
    r.mode = j.at("mode").get<std::string>();
    r.distance = j.at("distance").get<double>();
    r.lag = j.at("lag").get<double>();
    r.width = j.at("width").get<int>();
    r.height = j.at("height").get<int>();
    // Records written before floors could differ have none: the model's own floor.
    r.floor = j.value("floor", std::string("model"));
    render::Floor f;
    if (!render::floor_from_name(r.floor, &f)) {
      throw std::runtime_error(where + ": bad camera record (floor '" + r.floor +
                               "': model or gradient)");
    }
    return r;
  } catch (const nlohmann::json::exception& e) {
    std::string what = e.what();
    for (char& c : what)
      if (c == '\n') c = ' ';
    throw std::runtime_error(where + ": bad camera record (" + what + ")");
  }
}

std::filesystem::path camera_sidecar_path(const std::filesystem::path& video) {
  std::filesystem::path p = video;
  p.replace_extension(".camera.json");
  return p;
}

void write_camera_sidecar(const std::filesystem::path& video, const CameraRecord& r) {
  const std::filesystem::path path = camera_sidecar_path(video);
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream f(tmp);
    f << to_json(r) << "\n";
    if (!f) throw std::runtime_error(tmp.string() + ": cannot write");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path.string() + ": " + ec.message());
}

std::optional<CameraRecord> read_camera_sidecar(const std::filesystem::path& video) {
  const std::filesystem::path path = camera_sidecar_path(video);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  std::ifstream f(path);
  std::stringstream text;
  text << f.rdbuf();
  if (!f) throw std::runtime_error(path.string() + ": cannot read");
  return camera_record_from_json(text.str(), path.string());
}

std::string camera_mismatch(const CameraRecord& trained, const CameraRecord& used) {
  std::string out;
  auto add = [&](const std::string& what) { out += (out.empty() ? "" : ", ") + what; };
  if (trained.env != used.env) add("env " + trained.env + " vs " + used.env);
  if (trained.camera != used.camera || trained.mode != used.mode) {
    add("camera '" + trained.camera + "' (" + trained.mode + ") vs '" + used.camera + "' (" +
        used.mode + ")");
  }
  if (trained.width != used.width || trained.height != used.height) {
    add("size " + std::to_string(trained.width) + "x" + std::to_string(trained.height) + " vs " +
        std::to_string(used.width) + "x" + std::to_string(used.height));
  }
  if (trained.distance != used.distance) {
    add("distance " + number(trained.distance) + " vs " + number(used.distance) + " m");
  }
  if (trained.lag != used.lag) add("lag " + number(trained.lag) + " vs " + number(used.lag) + " s");
  if (trained.floor != used.floor) add("floor " + trained.floor + " vs " + used.floor);
  return out;
}

std::string describe(const CameraRecord& r) {
  std::string s = r.env + " camera '" + r.camera + "' (" + r.mode + ") " + std::to_string(r.width) +
                  "x" + std::to_string(r.height);
  if (r.mode == "follow")
    s += ", distance " + number(r.distance) + " m, lag " + number(r.lag) + " s";
  if (r.floor != "model") s += ", floor " + r.floor;
  return s;
}

}  // namespace dodont::instruction
