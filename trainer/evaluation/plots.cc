// Evaluation plots drawn with OpenCV and written as PNG.
#include "evaluation/plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace dodont::evaluation {
namespace {

constexpr int kSize = 640, kMargin = 60;
const cv::Scalar kGrey(170, 170, 170), kBlack(0, 0, 0);

// Maps data coordinates to pixels inside the margins (y up).
struct Frame {
  double x0, x1, y0, y1;
  cv::Point at(double x, double y) const {
    const double w = kSize - 2 * kMargin;
    return {kMargin + static_cast<int>(std::lround((x - x0) / (x1 - x0) * w)),
            kSize - kMargin - static_cast<int>(std::lround((y - y0) / (y1 - y0) * w))};
  }
};

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

void text(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.45) {
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, kBlack, 1, cv::LINE_AA);
}

// Box, five ticks per axis with values, labels and title.
void axes(cv::Mat& img, const Frame& f, const std::string& title, const std::string& xl,
          const std::string& yl) {
  cv::rectangle(img, f.at(f.x0, f.y1), f.at(f.x1, f.y0), kBlack, 1);
  for (int i = 0; i <= 4; ++i) {
    const double x = f.x0 + (f.x1 - f.x0) * i / 4, y = f.y0 + (f.y1 - f.y0) * i / 4;
    const cv::Point px = f.at(x, f.y0), py = f.at(f.x0, y);
    cv::line(img, px, px + cv::Point(0, 5), kBlack);
    cv::line(img, py, py - cv::Point(5, 0), kBlack);
    text(img, number(std::round(x * 100) / 100), px + cv::Point(-14, 20), 0.4);
    text(img, number(std::round(y * 100) / 100), py + cv::Point(-55, 4), 0.4);
  }
  text(img, title, {kMargin, kMargin - 25}, 0.55);
  text(img, xl, {kSize / 2 - 40, kSize - 15});
  text(img, yl, {8, kMargin - 8});
}

cv::Scalar hue(size_t i, size_t n) {
  cv::Mat hsv(1, 1, CV_8UC3,
              cv::Scalar(static_cast<double>(180 * i / std::max<size_t>(n, 1)), 230, 210));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return {static_cast<double>(c[0]), static_cast<double>(c[1]), static_cast<double>(c[2])};
}

void write_png(const std::string& path, const cv::Mat& img) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  if (!ok) throw std::runtime_error(path + ": cannot write the PNG");
}

}  // namespace

void write_paths_png(const std::string& path, const EvalResult& r, HazardSide hazard) {
  const bool planar = r.env == "cheetah";
  double extent = 1.0;
  size_t steps = 1;
  for (const auto& p : r.paths) {
    steps = std::max(steps, p.size());
    for (const auto& q : p) extent = std::max({extent, std::abs(q.x), std::abs(q.y)});
  }
  extent *= 1.05;
  const Frame f = planar ? Frame{-extent, extent, 0, static_cast<double>(steps - 1)}
                         : Frame{-extent, extent, -extent, extent};
  cv::Mat img(kSize, kSize, CV_8UC3, cv::Scalar(255, 255, 255));
  if (hazard != HazardSide::kNone) {
    const bool left = hazard == HazardSide::kLeft;
    cv::rectangle(img, f.at(left ? f.x0 : 0, f.y1), f.at(left ? 0 : f.x1, f.y0),
                  cv::Scalar(225, 225, 255), cv::FILLED);
  }
  cv::line(img, f.at(0, f.y0), f.at(0, f.y1), kGrey);
  if (!planar) cv::line(img, f.at(f.x0, 0), f.at(f.x1, 0), kGrey);
  for (size_t i = 0; i < r.paths.size(); ++i) {
    std::vector<cv::Point> pts;
    for (size_t t = 0; t < r.paths[i].size(); ++t) {
      const auto& q = r.paths[i][t];
      pts.push_back(planar ? f.at(q.x, static_cast<double>(t)) : f.at(q.x, q.y));
    }
    const cv::Scalar c = hue(i, r.paths.size());
    cv::polylines(img, pts, false, c, 1, cv::LINE_AA);
    if (!pts.empty()) cv::circle(img, pts.back(), 3, c, cv::FILLED, cv::LINE_AA);
  }
  axes(img, f,
       r.env + ": " + std::to_string(r.paths.size()) + " skills, coverage " +
           std::to_string(r.coverage),
       "x (m)", planar ? "env step" : "y (m)");
  write_png(path, img);
}

std::vector<std::pair<double, double>> read_coverage_curve(const std::string& metrics_path) {
  std::ifstream in(metrics_path);
  if (!in) throw std::runtime_error(metrics_path + ": cannot open");
  std::vector<std::pair<double, double>> curve;
  auto field = [](const std::string& line, const char* key, double* v) {
    const std::string k = std::string("\"") + key + "\":";
    const size_t at = line.find(k);
    if (at == std::string::npos) return false;
    return std::sscanf(line.c_str() + at + k.size(), "%lf", v) == 1;
  };
  for (std::string line; std::getline(in, line);) {
    double x = 0, y = 0;
    if (field(line, "env_steps", &x) && field(line, "eval_coverage", &y)) curve.emplace_back(x, y);
  }
  return curve;
}

void write_curve_png(const std::string& path, const std::vector<std::pair<double, double>>& curve,
                     const std::string& title, const std::string& x_label,
                     const std::string& y_label) {
  if (curve.empty()) throw std::runtime_error(path + ": no points to plot");
  double x1 = 1, y1 = 1;
  for (const auto& [x, y] : curve) {
    x1 = std::max(x1, x);
    y1 = std::max(y1, y);
  }
  const Frame f{0, x1, 0, y1 * 1.1};
  cv::Mat img(kSize, kSize, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<cv::Point> pts;
  for (const auto& [x, y] : curve) pts.push_back(f.at(x, y));
  cv::polylines(img, pts, false, cv::Scalar(180, 90, 20), 2, cv::LINE_AA);
  for (const cv::Point& p : pts) cv::circle(img, p, 3, cv::Scalar(180, 90, 20), cv::FILLED);
  axes(img, f, title, x_label, y_label);
  write_png(path, img);
}

}  // namespace dodont::evaluation
