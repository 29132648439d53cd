// The exporter: an f32 checkpoint and calibration data in, one deployable fixed-point model file
// and an accuracy report out.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "export/quantize.h"
#include "export/runner_metadata.h"

namespace dodont::exporter {

inline constexpr const char* kExporterVersion = "dodont-export 0.1.0";

struct ExportOptions {
  QuantizeOptions quantize;
  double max_action_error = 0.02;  // policy/controller: max |Δa| as a fraction of the action range
  double min_agreement = 0.99;     // safety/instruction: decisions that agree at the threshold
  double max_auc_drop = 0.005;     // labelled decision rows: float AUC - integer AUC at most
  double held_out_fraction = 0.2;  // of the calibration rows (every 5th), kept for the report and
                                   // self-tests
  double safety_threshold = -1;    // >= 0: runner.safety_threshold (and the report's), else taken
                                   // from the checkpoints (default 0.5)
  double frame_max_age_ms = -1;    // > 0: runner.frame_max_age_ms (pixel safety: how old a camera
                                   // frame may be at a runner step; default three periods)
  NamedSkills skills;              // non-empty: runner.skill_names / runner.skills
  // Fully connected layers whose precision the user fixes ("policy/fc0" -> "16x8" or "16x16");
  // the exporter chooses the others of policy/controller graphs (see export_model).
  std::map<std::string, std::string> precision;
};

// One input checkpoint; name (its file name) prefixes messages about it.
struct Checkpoint {
  std::string name;
  std::vector<uint8_t> bytes;
};

// Accuracy of one layer (a value written by an op) against float, on held-out rows, in real units.
struct LayerAccuracy {
  std::string layer;
  double max_abs_error = 0, mean_abs_error = 0, float_abs_max = 0;
};

// The precision chosen for one fully connected layer of a 16x8 graph, and why.
struct LayerPrecision {
  std::string layer, precision;  // "policy/fc0", "16x8" or "16x16"
  uint64_t weights = 0;
  std::string reason;  // "promoted", "forced", "not needed", "does not lower the error" (over
                       // budget all the same), "no action check" (not a policy or controller)
  // promoted: the held-out max action error (fraction of the range) before and after
  double error_before = 0, error_after = 0;
};

struct GraphReport {
  std::string graph, mode;
  std::vector<LayerPrecision> precision;
  double action_error_all_16x8 = -1;  // fraction of the range with every layer 16x8 (-1: not run)
  double headroom = 0;                // the activation headroom used (QuantizeOptions::headroom)
  std::vector<std::pair<double, double>> headroom_tried;  // (headroom, best error) in order
  uint32_t held_out_rows = 0;
  std::vector<LayerAccuracy> layers;
  std::string check;  // "action" (policy, controller), "decision" (safety, instruction) or ""
  double action_range = 0, action_max_error = 0;  // real units
  double threshold = 0, agreement = 1;
  // decision graphs with labelled calibration rows: ROC AUC of the float and integer outputs
  // against the labels on the held-out rows (-1: no labels, or one class only)
  double auc_float = -1, auc_int = -1;
  double auc_output_steps = -1;  // the float outputs rounded to the integer output's steps
  bool pass = true;
};

struct Report {
  std::vector<GraphReport> graphs;
  bool pass = true;
  std::string to_json() const;
  std::string to_table() const;
};

// Quantises every float graph of the checkpoints (a graph name may appear in one of them only)
// into one deployable, carrying their metadata (runner.* keys and the robot trained on must
// agree; dodont.train.* is cut to provenance) and checking the runner.* keys against the graphs.
// Returns false with one line when an input is bad; a model that fails the accuracy thresholds
// is still returned (report.pass says so).
// Precision: a policy/controller graph (16x8) starts with every fully connected layer at 16x8;
// while its held-out max action error exceeds max_action_error, the layer whose 16x16 promotion
// lowers that error most per added weight byte is promoted; promotions that turn out unneeded
// once later ones are in are dropped again. options.precision fixes layers beforehand. When no
// choice meets the budget at options.quantize.headroom, the search is repeated at 4/3 and 2 times
// that headroom (states beyond the calibrated ranges clip), and the first that meets it, else the
// lowest error, is kept.
bool export_model(const std::vector<Checkpoint>& checkpoints, const CalibrationSet& calib,
                  const ExportOptions& options, std::vector<uint8_t>* model, Report* report,
                  std::string* error);

}  // namespace dodont::exporter
