// PNG plots of an evaluation (OpenCV drawing): the evaluated skills' paths, and the coverage
// curve a skills run logs in metrics.jsonl (eval_coverage against env_steps).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "evaluation/evaluate.h"

namespace dodont::evaluation {

// Torso paths in the x-y plane, one colour per trajectory, the hazardous half shaded; for the
// planar cheetah (y = 0) x against the env step instead. Throws std::runtime_error on a write
// failure.
void write_paths_png(const std::string& path, const EvalResult& r, HazardSide hazard);

// (env_steps, eval_coverage) of each metrics line that has both.
std::vector<std::pair<double, double>> read_coverage_curve(const std::string& metrics_path);
// A line plot of the curve (at least one point), titled `title`.
void write_curve_png(const std::string& path, const std::vector<std::pair<double, double>>& curve,
                     const std::string& title, const std::string& x_label,
                     const std::string& y_label);

}  // namespace dodont::evaluation
