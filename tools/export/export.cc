// The exporter's pipeline: load the checkpoint, quantise each float graph, write the deployable
// with its metadata and self-tests, then measure it against float on held-out rows.
#include "export/export.h"

#include <cstdio>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "dodont/runner_keys.h"
#include "export/runner_metadata.h"

namespace dodont::exporter {

using namespace format;

namespace {

// ROC AUC as the chance that a Do row outscores a Don't row (ties count half): a plain count over
// pairs, which the few hundred held-out rows afford. -1 when a class is missing.
double roc_auc(const std::vector<double>& scores, const std::vector<double>& labels) {
  double wins = 0, pairs = 0;
  for (size_t a = 0; a < scores.size(); ++a) {
    if (labels[a] < 0.5) continue;
    for (size_t b = 0; b < scores.size(); ++b) {
      if (labels[b] >= 0.5) continue;
      wins += scores[a] > scores[b] ? 1.0 : scores[a] == scores[b] ? 0.5 : 0.0;
      pairs += 1;
    }
  }
  return pairs > 0 ? wins / pairs : -1;
}

struct AlignedModel {
  std::vector<uint64_t> words;
  Model model{};
  bool load(const std::vector<uint8_t>& bytes, std::string* error, const std::string& what) {
    words.assign(bytes.size() / 8 + 1, 0);
    std::memcpy(words.data(), bytes.data(), bytes.size());
    Error err;
    if (model_load(reinterpret_cast<const uint8_t*>(words.data()), bytes.size(), &model, &err) !=
        Status::kOk) {
      *error = what + ": " + err.message;
      return false;
    }
    return true;
  }
};

// A model file loaded to run its graphs: the file, an arena aligned to 64 bytes, a state.
struct RunningModel {
  AlignedModel file;
  std::vector<uint64_t> arena_words;
  State s{};
  bool load(const std::vector<uint8_t>& bytes, std::string* error, const std::string& what) {
    if (!file.load(bytes, error, what)) return false;
    return init_state(error);
  }
  bool init_state(std::string* error) {
    arena_words.assign(file.model.arena_bytes / 8 + 16, 0);
    uint8_t* arena = reinterpret_cast<uint8_t*>(
        (reinterpret_cast<uintptr_t>(arena_words.data()) + 63) / 64 * 64);
    Error err;
    if (state_init(file.model, arena, file.model.arena_bytes, KernelChoice::kAuto, &s, &err) !=
        Status::kOk) {
      *error = err.message;
      return false;
    }
    return true;
  }
};

// The keys the exporter writes itself: the container's and every graph's <graph>.input<i>.* /
// .output<i>.* quantisation records (not, say, instruction.input_scale, which the host reads).
bool reserved_key(const std::string& key) {
  const auto io_record = [&](const char* part) {
    for (size_t at = key.find(part); at != std::string::npos; at = key.find(part, at + 1)) {
      const size_t d = at + std::strlen(part);
      if (d < key.size() && key[d] >= '0' && key[d] <= '9') return true;
    }
    return false;
  };
  return key == "dodont.kind" || key == "dodont.producer" || key == "dodont.exporter" ||
         key == "dodont.source_checkpoint_crc32c" || io_record(".input") || io_record(".output");
}

void set_io_metadata(ModelWriter& w, const QuantizedGraph& q, const FloatGraph& fg) {
  const GraphView& g = fg.graph();
  const auto put = [&](const std::string& key, uint32_t v) {
    const ValueQuant& vq = q.quant[v - g.first_value];
    w.set_array_f32(key + ".scale", std::vector<float>(vq.scale.begin(), vq.scale.end()));
    w.set_array_i32(key + ".zero_point", vq.zero_point);
  };
  for (uint32_t i = 0; i < g.input_count; ++i)
    put(q.name + ".input" + std::to_string(i), g.inputs[i]);
  for (uint32_t i = 0; i < g.output_count; ++i)
    put(q.name + ".output" + std::to_string(i), g.outputs[i]);
}

// dodont.train.* keys a deployable keeps (provenance); the rest (configuration text, optimiser
// step counts, replay file names) only matter to the trainer.
bool kept_training_key(const std::string& key) {
  return key == "dodont.train.env" || key == "dodont.train.variant" || key == "dodont.train.seed" ||
         key == "dodont.train.epoch" || key == "dodont.train.skill_dim";
}

// Keys two checkpoints must agree on: what the robot host reads, and the robot trained on.
bool must_agree(const std::string& key) {
  return key.starts_with(runner_keys::kPrefix) || key == "dodont.train.env";
}

struct MetaEntry {
  uint32_t type;
  std::vector<uint8_t> raw;
  std::string source;
};

std::string hex32(uint32_t v) {
  char b[9];
  std::snprintf(b, sizeof b, "%08x", v);
  return b;
}

// The op that writes graph output 0.
uint32_t output_producer(const FloatGraph& fg) {
  const Model& m = fg.model();
  const GraphView& g = fg.graph();
  for (uint32_t k = 0; k < g.op_count; ++k) {
    if (model_op(m, g.first_op + k).output == g.outputs[0]) return model_op(m, g.first_op + k).op;
  }
  return 0;
}

// The action range of a policy/controller: a tanh output spans [-1, 1]; otherwise the float
// outputs' observed span [lo, hi].
double action_range(const FloatGraph& fg, double lo, double hi) {
  return output_producer(fg) == static_cast<uint32_t>(OpType::kTanh) ? 2.0
                                                                     : std::max(hi - lo, 1e-12);
}

// Chooses the 16x16 layers of one policy/controller graph (export.h) and records why.
class PrecisionSearch {
 public:
  PrecisionSearch(FloatGraph& fg, const InputRows& cal, const InputRows& held,
                  const ExportOptions& options, double headroom)
      : fg_(fg), cal_(cal), held_(held), options_(options), headroom_(headroom) {
    double lo = 1e300, hi = -1e300;
    for (const auto& row : held_) {
      fg_.run(row);
      float_out_.push_back(fg_.value(fg_.graph().outputs[0] - fg_.graph().first_value));
      for (double y : float_out_.back()) lo = std::min(lo, y), hi = std::max(hi, y);
    }
    range_ = action_range(fg_, lo, hi);
  }

  // Fills `chosen` with the graph's 16x16 layers, `report` with one entry per layer and `final`
  // with the error they leave.
  bool run(std::set<std::string>* chosen, std::vector<LayerPrecision>* report, double* all_16x8,
           double* final, std::string* error) {
    const std::vector<std::string> layers = fc_layer_names(fg_);
    std::map<std::string, uint64_t> weights;
    for (uint32_t k = 0, l = 0; k < fg_.graph().op_count; ++k) {
      const OpView o = model_op(fg_.model(), fg_.graph().first_op + k);
      if (o.op == static_cast<uint32_t>(OpType::kFullyConnected)) {
        weights[layers[l++]] = model_tensor(fg_.model(), o.tensors[kSlotWeights]).elements;
      }
    }
    std::set<std::string> wide, fixed;
    for (const std::string& l : layers) {
      const auto it = options_.precision.find(l);
      if (it == options_.precision.end()) continue;
      fixed.insert(l);
      if (it->second == "16x16") wide.insert(l);
    }
    std::map<std::string, LayerPrecision> entry;
    for (const std::string& l : layers) {
      entry[l] = {l,          wide.count(l) ? "16x16" : "16x8",
                  weights[l], fixed.count(l) ? "forced" : "not needed",
                  0,          0};
    }
    double err;
    if (!error_of({}, all_16x8, error) || !error_of(wide, &err, error)) return false;
    const double budget = options_.max_action_error;
    std::vector<std::string> promoted;
    while (err > budget) {
      // the candidate that lowers the error most per added weight byte (one byte per weight);
      // the search ends when no promotion lowers it (the error then lies elsewhere: activation
      // ranges, tables) or every free layer is 16x16
      std::string best;
      double best_err = 0, best_gain = 0;
      for (const std::string& l : layers) {
        if (wide.count(l) || fixed.count(l)) continue;
        std::set<std::string> trial = wide;
        trial.insert(l);
        double e;
        if (!error_of(trial, &e, error)) return false;
        const double gain = (err - e) / static_cast<double>(weights[l]);
        if (gain > best_gain) {
          best = l;
          best_err = e;
          best_gain = gain;
        }
      }
      if (best.empty()) break;
      entry[best] = {best, "16x16", weights[best], "promoted", err, best_err};
      wide.insert(best);
      promoted.push_back(best);
      err = best_err;
    }
    if (err > budget) {  // over budget with every helpful promotion made
      for (const std::string& l : layers) {
        if (!wide.count(l) && !fixed.count(l)) entry[l].reason = "does not lower the error";
      }
    }
    // a promotion that later ones made unnecessary goes back to 16x8 (latest first)
    for (auto it = promoted.rbegin(); err <= budget && it != promoted.rend(); ++it) {
      std::set<std::string> trial = wide;
      trial.erase(*it);
      double e;
      if (!error_of(trial, &e, error)) return false;
      if (e <= budget) {
        wide = trial;
        entry[*it] = {*it, "16x8", weights[*it], "not needed", 0, 0};
        err = e;
      }
    }
    *chosen = wide;
    *final = err;
    report->clear();
    for (const std::string& l : layers) report->push_back(entry[l]);
    return true;
  }

 private:
  // Held-out max action error, as a fraction of the range, with `wide` at 16x16; the graph is
  // quantised on its own into a scratch file.
  bool error_of(const std::set<std::string>& wide, double* out, std::string* error) {
    QuantizeOptions qo = options_.quantize;
    qo.headroom = headroom_;
    qo.weights16 = wide;
    qo.selftest_vectors = 0;
    ModelWriter w;
    QuantizedGraph q;
    std::vector<uint8_t> bytes;
    RunningModel trial;
    if (!quantize_graph(fg_, cal_, {}, qo, w, &q, error) || !w.finish(&bytes, error) ||
        !trial.load(bytes, error, "trial model")) {
      return false;
    }
    const Model& dm = trial.file.model;
    State& s = trial.s;
    const GraphView& g = fg_.graph();
    const ValueQuant& oq = q.quant[g.outputs[0] - g.first_value];
    double worst = 0;
    for (size_t r = 0; r < held_.size(); ++r) {
      for (uint32_t i = 0; i < g.input_count; ++i) {
        const std::vector<uint8_t> b = quantize_inputs(q, fg_, i, held_[r][i]);
        std::memcpy(graph_input(dm, s, 0, i), b.data(), b.size());
      }
      graph_run(dm, s, 0);
      const int16_t* y = static_cast<const int16_t*>(graph_output(dm, s, 0, 0));
      for (size_t e = 0; e < float_out_[r].size(); ++e) {
        const double real = (y[e] - oq.zero_point[e]) * oq.scale[e];
        worst = std::max(worst, std::fabs(real - float_out_[r][e]));
      }
    }
    *out = worst / range_;
    return true;
  }

  FloatGraph& fg_;
  const InputRows& cal_;
  const InputRows& held_;
  const ExportOptions& options_;
  std::vector<std::vector<double>> float_out_;
  double headroom_;
  double range_ = 1;
};

// Activation headrooms tried for a policy/controller, the user's first: when no choice of
// precisions meets the budget, held-out states beyond the calibrated ranges are usually clipping
// (a larger headroom trades int16 resolution, plentiful, for room).
std::vector<double> headrooms_to_try(double user) {
  std::vector<double> h = {user};
  for (double f : {4.0 / 3.0, 2.0}) {
    if (user * f <= 16.0) h.push_back(user * f);
  }
  return h;
}

// What the checkpoints bring: each loaded, their float graphs in order (checkpoint, graph index),
// the metadata carried over and each file's CRC-32C.
struct Sources {
  std::vector<AlignedModel> ckpts;
  std::vector<std::pair<size_t, uint32_t>> graphs;
  std::map<std::string, MetaEntry> meta;
  std::vector<std::string> crcs;
};

// Checkpoint c's float graphs into src->graphs; a graph name may appear in one checkpoint only.
bool add_float_graphs(const std::vector<Checkpoint>& checkpoints, size_t c, Sources* src,
                      std::string* error) {
  const Model& m = src->ckpts[c].model;
  for (uint32_t g = 0; g < m.graph_count; ++g) {
    if (!(model_graph(m, g).flags & kGraphFlagFloat)) continue;
    const std::string gname = model_graph(m, g).name;
    for (const auto& [oc, og] : src->graphs) {
      if (gname == model_graph(src->ckpts[oc].model, og).name) {
        *error = checkpoints[c].name + ": graph '" + gname + "' is also in " + checkpoints[oc].name;
        return false;
      }
    }
    src->graphs.emplace_back(c, g);
  }
  return true;
}

// The checkpoint's own metadata into `meta`, but for the keys the exporter writes itself and the
// trainer's own; what the host reads must agree with what an earlier checkpoint said.
bool carry_metadata(const Model& m, const std::string& name, std::map<std::string, MetaEntry>* meta,
                    std::string* error) {
  for (uint32_t i = 0; i < m.metadata_count; ++i) {
    const MetaView v = model_meta(m, i);
    const std::string key(reinterpret_cast<const char*>(v.key), v.key_bytes);
    if (reserved_key(key) || (key.rfind("dodont.train.", 0) == 0 && !kept_training_key(key))) {
      continue;
    }
    MetaEntry e{v.type, std::vector<uint8_t>(v.raw, v.raw + v.raw_bytes), name};
    const auto [it, fresh] = meta->emplace(key, e);
    if (!fresh && must_agree(key) && (it->second.type != e.type || it->second.raw != e.raw)) {
      *error = name + " and " + it->second.source + " disagree on " + key;
      return false;
    }
  }
  return true;
}

// 1. Loads every checkpoint (dodont.kind = "checkpoint"), collecting its float graphs, metadata
// and CRC.
bool load_checkpoints(const std::vector<Checkpoint>& checkpoints, Sources* src,
                      std::string* error) {
  if (checkpoints.empty()) {
    *error = "no checkpoint given";
    return false;
  }
  src->ckpts.resize(checkpoints.size());
  for (size_t c = 0; c < checkpoints.size(); ++c) {
    const std::string& name = checkpoints[c].name;
    if (!src->ckpts[c].load(checkpoints[c].bytes, error, name)) return false;
    const Model& m = src->ckpts[c].model;
    const char* kind = nullptr;
    uint32_t kind_bytes = 0;
    if (!model_meta_string(m, "dodont.kind", &kind, &kind_bytes) ||
        std::string(kind, kind_bytes) != "checkpoint") {
      *error = name + ": dodont.kind is not \"checkpoint\" (already exported, or not a checkpoint)";
      return false;
    }
    if (!add_float_graphs(checkpoints, c, src, error) ||
        !carry_metadata(m, name, &src->meta, error)) {
      return false;
    }
    src->crcs.push_back(hex32(load_u32(m.file + header::kCrc32c)));
  }
  if (src->graphs.empty()) {
    *error = checkpoints[0].name + ": no float graph to export";
    return false;
  }
  return true;
}

// A carried f32 key's value; false when the key is missing or of another type.
bool meta_f32(const std::map<std::string, MetaEntry>& meta, const std::string& key, float* f) {
  const auto it = meta.find(key);
  if (it == meta.end() || it->second.type != static_cast<uint32_t>(MetaType::kF32)) return false;
  std::memcpy(f, it->second.raw.data(), 4);
  return true;
}

// The decision threshold: the user's, else the checkpoints' (runner.safety_threshold, or the
// scorer's own dodont.safety_threshold), else the runner's default.
double decision_threshold(const std::map<std::string, MetaEntry>& meta,
                          const ExportOptions& options) {
  double threshold = 0.5;
  float f;
  if (meta_f32(meta, runner_keys::kSafetyThreshold.name, &f) ||
      meta_f32(meta, "dodont.safety_threshold", &f)) {
    threshold = f;
  }
  if (options.safety_threshold >= 0) threshold = options.safety_threshold;
  return threshold;
}

// 2. The deployable's metadata: the carried keys, the container's own, the named skills, and the
// host's settings. The threshold is written whenever a decision graph is exported, so the host
// and this report use the same number.
void write_metadata(const Sources& src, const ExportOptions& options, double threshold,
                    ModelWriter& w) {
  for (const auto& [key, e] : src.meta) w.set_raw(key, e.type, e.raw.data(), e.raw.size());
  w.set_string("dodont.kind", "deployable");
  w.set_string("dodont.producer", kExporterVersion);
  w.set_string("dodont.exporter", kExporterVersion);
  w.set_array_string("dodont.source_checkpoint_crc32c", src.crcs);
  if (!options.skills.names.empty()) {
    w.set_array_string(runner_keys::kSkillNames.name, options.skills.names);
    w.set_array_f32(runner_keys::kSkills.name, options.skills.values);
  }
  bool has_decision_graph = false;
  for (const auto& [c, g] : src.graphs) {
    const std::string gname = model_graph(src.ckpts[c].model, g).name;
    has_decision_graph = has_decision_graph || gname == "safety" || gname == "instruction";
  }
  if (has_decision_graph || options.safety_threshold >= 0) {
    w.set_f32(runner_keys::kSafetyThreshold.name, static_cast<float>(threshold));
  }
  if (options.frame_max_age_ms > 0) {
    w.set_f32(runner_keys::kFrameMaxAgeMs.name, static_cast<float>(options.frame_max_age_ms));
  }
}

// 3. Every --precision layer must be a fully connected layer of a 16x8 graph.
bool check_precision_layers(const Sources& src, const ExportOptions& options, std::string* error) {
  for (const auto& [layer, precision] : options.precision) {
    bool found = false;
    for (const auto& [c, g] : src.graphs) {
      FloatGraph fg;
      if (!fg.init(src.ckpts[c].model, g, error)) return false;
      const std::vector<std::string> names = fc_layer_names(fg);
      found = found || std::find(names.begin(), names.end(), layer) != names.end();
    }
    if (!found || (precision != "16x8" && precision != "16x16")) {
      *error = "--precision " + layer + "=" + precision +
               ": not a fully connected layer of a 16x8 graph, or not 16x8 / 16x16";
      return false;
    }
  }
  return true;
}

// One float graph through the exporter: its held-out rows, the precision chosen for it and its
// quantisation, kept for the report.
struct GraphExport {
  FloatGraph fg;
  QuantizedGraph q;
  InputRows held;
  std::vector<double> held_labels;  // decision graphs' Do / Don't
  std::vector<LayerPrecision> precision;
  double all_16x8 = -1;
  double headroom = 0;
  std::vector<std::pair<double, double>> tried;  // (headroom, best error)
};

// Every k-th row is held out (k = 1 / fraction), so both sets span the whole recording: a
// trainer's rows run oldest to newest, and a tail would hold out exactly the states the
// learned policy reached last, outside the ranges calibrated on the rest.
void hold_out_rows(const InputRows& rows, const std::vector<double>* labels, double fraction,
                   InputRows* cal, GraphExport* ge) {
  const size_t k =
      std::max<size_t>(2, static_cast<size_t>(std::llround(1.0 / std::max(fraction, 1e-6))));
  for (size_t r = 0; r < rows.size(); ++r) {
    const bool held_row = r % k == k - 1;
    (held_row ? ge->held : *cal).push_back(rows[r]);
    if (held_row && labels) ge->held_labels.push_back((*labels)[r]);
  }
  if (ge->held.empty()) {  // fewer than k rows: check on the last
    ge->held.push_back(rows.back());
    if (labels) ge->held_labels.push_back(labels->back());
  }
  if (cal->empty()) *cal = rows;
}

// The quantisation options of graph `name`: the user's, with the --precision 16x16 layers.
QuantizeOptions graph_quantize_options(const std::string& name,
                                       const std::map<std::string, MetaEntry>& meta,
                                       const ExportOptions& options) {
  QuantizeOptions qo = options.quantize;
  for (const auto& [layer, p] : options.precision) {
    if (p == "16x16") qo.weights16.insert(layer);
  }
  // The instruction network's input is bytes times instruction.input_scale: its range is known
  // exactly, so it is not calibrated (every byte keeps its own code).
  float byte_scale;
  if (name == "instruction" && meta_f32(meta, "instruction.input_scale", &byte_scale) &&
      byte_scale > 0 && std::isfinite(byte_scale)) {
    qo.input_hi = 255.0 * byte_scale;
  }
  return qo;
}

// Policy/controller: the precision search at each headroom of headrooms_to_try until one meets
// the budget; the first that does, else the one with the lowest error, sets qo.
bool choose_precision(const InputRows& cal, const ExportOptions& options, QuantizeOptions* qo,
                      GraphExport* ge, std::string* error) {
  double best = 0;
  for (double h : headrooms_to_try(options.quantize.headroom)) {
    PrecisionSearch search(ge->fg, cal, ge->held, options, h);
    std::set<std::string> wide;
    std::vector<LayerPrecision> layers;
    double a16, err;
    if (!search.run(&wide, &layers, &a16, &err, error)) return false;
    ge->tried.push_back({h, err});
    if (ge->tried.size() == 1 || err < best) {
      best = err;
      qo->headroom = h;
      qo->weights16 = wide;
      ge->precision = layers;
      ge->all_16x8 = a16;
    }
    if (err <= options.max_action_error) break;
  }
  return true;
}

// Graphs without the search: their layers as quantised (forced or 16x8).
void precision_as_quantized(const ExportOptions& options, GraphExport* ge) {
  const QuantizedGraph& q = ge->q;
  for (uint32_t v = 0; v < q.precision.size(); ++v) {
    if (q.precision[v].empty() || q.precision[v] == "8x8") continue;
    const bool forced = options.precision.count(q.weighted_layer[v]) != 0;
    ge->precision.push_back({q.weighted_layer[v], q.precision[v], q.weight_count[v],
                             forced ? "forced" : "no action check", 0, 0});
  }
}

// 4. One float graph into `w`: its calibration rows split, its precision chosen, quantised with
// its self-tests, and its input/output quantisation records.
bool export_graph(const Sources& src, std::pair<size_t, uint32_t> graph,
                  const CalibrationSet& calib, const ExportOptions& options, ModelWriter& w,
                  GraphExport* ge, std::string* error) {
  if (!ge->fg.init(src.ckpts[graph.first].model, graph.second, error)) return false;
  const std::string name = ge->fg.graph().name;
  const auto it = calib.graphs.find(name);
  if (it == calib.graphs.end() || it->second.empty()) {
    *error = "calibration data has no rows for graph '" + name + "'";
    return false;
  }
  const auto labels = calib.labels.find(name);
  InputRows cal;
  hold_out_rows(it->second, labels != calib.labels.end() ? &labels->second : nullptr,
                options.held_out_fraction, &cal, ge);
  QuantizeOptions qo = graph_quantize_options(name, src.meta, options);
  if ((name == "policy" || name == "controller") && !fc_layer_names(ge->fg).empty() &&
      !choose_precision(cal, options, &qo, ge, error)) {
    return false;
  }
  ge->headroom = qo.headroom;
  if (!quantize_graph(ge->fg, cal, ge->held, qo, w, &ge->q, error)) return false;
  if (ge->precision.empty()) precision_as_quantized(options, ge);
  set_io_metadata(w, ge->q, ge->fg);
  return true;
}

// 5. The written model as the robot host loads it: runner.* keys checked against its graphs.
bool load_deployable(const std::vector<uint8_t>& bytes, RunningModel* dep, std::string* error) {
  if (!dep->file.load(bytes, error, "exported model")) return false;
  if (!check_runner_metadata(dep->file.model, error)) {
    *error = "runner metadata: " + *error;
    return false;
  }
  return dep->init_state(error);
}

// One graph's integer values against float on the held-out rows (measure_graph).
struct Comparison {
  uint32_t out_v = 0;  // the float graph's output 0
  bool is_action = false, is_decision = false;
  double threshold = 0;
  std::vector<LayerAccuracy> acc;  // per float value
  std::vector<double> sum_err, count;
  // output 0: its float span, the largest action error (real units), the decisions that agree
  double out_lo = 1e300, out_hi = -1e300, action_max_error = 0;
  uint64_t agree = 0, decisions = 0;
  // decision graphs: p per held-out row, float, integer, and float rounded to the integer
  // output's steps (what the output's resolution alone costs the ranking)
  std::vector<double> float_scores, int_scores, stepped_scores;
};

// Element e of output 0: its integer value `real` against the float `ref`, |difference| d.
void compare_output(const ValueQuant& vq, bool is16, size_t e, double ref, double real, double d,
                    Comparison* c) {
  c->out_lo = std::min(c->out_lo, ref);
  c->out_hi = std::max(c->out_hi, ref);
  if (c->is_action) c->action_max_error = std::max(c->action_max_error, d);
  if (!c->is_decision || e != 0) return;
  ++c->decisions;
  c->agree += (real >= c->threshold) == (ref >= c->threshold);
  c->float_scores.push_back(ref);
  c->int_scores.push_back(real);
  const int32_t qmax = is16 ? 32767 : 127;
  const double lo = (-qmax - 1 - vq.zero_point[e]) * vq.scale[e];
  const double hi = (qmax - vq.zero_point[e]) * vq.scale[e];
  c->stepped_scores.push_back(std::clamp(std::round(ref / vq.scale[e]) * vq.scale[e], lo, hi));
}

// Float value v's integer twin (its elements at `data`), dequantised, against the float value it
// stands for.
void compare_value(const QuantizedGraph& q, const FloatGraph& fg, uint32_t v, const void* data,
                   Comparison* c) {
  const ValueQuant& vq = q.quant[v];
  const std::vector<double>& ref = fg.value(q.compare_to[v]);
  for (size_t e = 0; e < ref.size(); ++e) {
    const int32_t qv =
        q.is16 ? static_cast<const int16_t*>(data)[e] : static_cast<const int8_t*>(data)[e];
    const double real = (qv - vq.zero_point[e]) * vq.scale[e];
    // a range stopped at a tanh's saturation is compared with the float value clamped to it
    const double want = q.clip[v] > 0 ? std::clamp(ref[e], -q.clip[v], q.clip[v]) : ref[e];
    const double d = std::fabs(real - want);
    c->acc[v].max_abs_error = std::max(c->acc[v].max_abs_error, d);
    c->acc[v].float_abs_max = std::max(c->acc[v].float_abs_max, std::fabs(ref[e]));
    c->sum_err[v] += d;
    c->count[v] += 1;
    if (v == c->out_v) compare_output(vq, q.is16, e, ref[e], real, d, c);
  }
}

// Runs the integer graph op by op on every held-out row next to the float graph, comparing each
// value an op writes.
void compare_on_held_out(RunningModel& dep, GraphExport& ge, Comparison* c) {
  FloatGraph& fg = ge.fg;
  const QuantizedGraph& q = ge.q;
  const Model& dm = dep.file.model;
  const GraphView fgv = fg.graph();
  const uint32_t ig = model_find_graph(dm, q.name.c_str());
  const GraphView igv = model_graph(dm, ig);
  std::map<uint32_t, uint32_t> float_of_int;  // int graph-local value -> float graph-local value
  for (uint32_t v = 0; v < fgv.value_count; ++v) float_of_int.emplace(q.int_value[v], v);
  for (const auto& row : ge.held) {
    fg.run(row);
    for (uint32_t in = 0; in < fgv.input_count; ++in) {
      const std::vector<uint8_t> b = quantize_inputs(q, fg, in, row[in]);
      std::memcpy(graph_input(dm, dep.s, ig, in), b.data(), b.size());
    }
    for (uint32_t k = 0; k < igv.op_count; ++k) {
      graph_run_op(dm, dep.s, ig, k);
      const uint32_t iv = model_op(dm, igv.first_op + k).output;
      const auto f = float_of_int.find(iv - igv.first_value);
      if (f == float_of_int.end()) continue;  // an inserted requantize
      compare_value(q, fg, f->second, value_data(dm, dep.s, iv), c);
    }
  }
}

// The report's layers: every value an op writes (but elided relus), in op order.
void report_layers(const QuantizedGraph& q, const Comparison& c, GraphReport* gr) {
  for (uint32_t v = 0; v < q.layer_name.size(); ++v) {
    if (q.layer_name[v] == "input" || q.layer_name[v] == "elided") continue;
    LayerAccuracy a = c.acc[v];
    a.layer = q.layer_name[v];
    a.mean_abs_error = c.count[v] ? c.sum_err[v] / c.count[v] : 0;
    gr->layers.push_back(a);
  }
  std::sort(gr->layers.begin(), gr->layers.end(),
            [](const LayerAccuracy& a, const LayerAccuracy& b) {
              return std::stoi(a.layer.substr(2)) < std::stoi(b.layer.substr(2));
            });
}

// The check that passes or fails the graph: the action error within its budget of the range
// (policy, controller), or the decisions' agreement and AUC (safety, instruction).
void judge(const FloatGraph& fg, const Comparison& c, const std::vector<double>& held_labels,
           const ExportOptions& options, GraphReport* gr) {
  if (c.is_action) {
    gr->check = "action";
    gr->action_range = action_range(fg, c.out_lo, c.out_hi);
    gr->pass = gr->action_max_error <= options.max_action_error * gr->action_range;
  } else if (c.is_decision) {
    gr->check = "decision";
    gr->agreement =
        c.decisions ? static_cast<double>(c.agree) / static_cast<double>(c.decisions) : 1.0;
    gr->pass = gr->agreement >= options.min_agreement;
    if (held_labels.size() == c.float_scores.size()) {
      gr->auc_float = roc_auc(c.float_scores, held_labels);
      gr->auc_int = roc_auc(c.int_scores, held_labels);
      gr->auc_output_steps = roc_auc(c.stepped_scores, held_labels);
      if (gr->auc_float >= 0 && gr->auc_int >= 0)
        gr->pass = gr->pass && gr->auc_float - gr->auc_int <= options.max_auc_drop;
    }
  }
}

// 6. One graph's report: what was chosen for it, every layer's error on the held-out rows, and
// its check.
GraphReport measure_graph(RunningModel& dep, GraphExport& ge, double threshold,
                          const ExportOptions& options) {
  const QuantizedGraph& q = ge.q;
  GraphReport gr;
  gr.graph = q.name;
  gr.mode = q.is16 ? "16x8" : "8x8";
  gr.precision = ge.precision;
  gr.action_error_all_16x8 = ge.all_16x8;
  gr.headroom = ge.headroom;
  gr.headroom_tried = ge.tried;
  for (const LayerPrecision& p : gr.precision) {
    if (p.precision == "16x16") gr.mode = "16x8+16x16";
  }
  gr.held_out_rows = static_cast<uint32_t>(ge.held.size());
  gr.threshold = threshold;
  const GraphView fgv = ge.fg.graph();
  Comparison c;
  c.out_v = fgv.outputs[0] - fgv.first_value;
  c.is_action = q.name == "policy" || q.name == "controller";
  c.is_decision = q.name == "safety" || q.name == "instruction";
  c.threshold = threshold;
  c.acc.resize(fgv.value_count);
  c.sum_err.assign(fgv.value_count, 0);
  c.count.assign(fgv.value_count, 0);
  compare_on_held_out(dep, ge, &c);
  gr.action_max_error = c.action_max_error;
  report_layers(q, c, &gr);
  judge(ge.fg, c, ge.held_labels, options, &gr);
  return gr;
}

}  // namespace

bool export_model(const std::vector<Checkpoint>& checkpoints, const CalibrationSet& calib,
                  const ExportOptions& options, std::vector<uint8_t>* model_bytes, Report* report,
                  std::string* error) {
  Sources src;
  if (!load_checkpoints(checkpoints, &src, error)) return false;
  ModelWriter w;
  const double threshold = decision_threshold(src.meta, options);
  write_metadata(src, options, threshold, w);
  if (!check_precision_layers(src, options, error)) return false;
  std::vector<GraphExport> graphs(src.graphs.size());
  for (size_t i = 0; i < graphs.size(); ++i) {
    if (!export_graph(src, src.graphs[i], calib, options, w, &graphs[i], error)) return false;
  }
  if (!w.finish(model_bytes, error)) return false;

  // accuracy on held-out rows: every layer, dequantised, against float
  RunningModel dep;
  if (!load_deployable(*model_bytes, &dep, error)) return false;
  *report = Report{};
  for (GraphExport& ge : graphs) {
    const GraphReport gr = measure_graph(dep, ge, threshold, options);
    report->pass = report->pass && gr.pass;
    report->graphs.push_back(gr);
  }
  return true;
}

std::string Report::to_json() const {
  nlohmann::ordered_json j;
  j["pass"] = pass;
  j["graphs"] = nlohmann::ordered_json::array();
  for (const GraphReport& g : graphs) {
    nlohmann::ordered_json jg;
    jg["graph"] = g.graph;
    jg["mode"] = g.mode;
    jg["held_out_rows"] = g.held_out_rows;
    if (!g.precision.empty()) {
      jg["precision"] = nlohmann::ordered_json::array();
      for (const LayerPrecision& p : g.precision) {
        nlohmann::ordered_json jp = {{"layer", p.layer},
                                     {"precision", p.precision},
                                     {"weights", p.weights},
                                     {"reason", p.reason}};
        if (p.reason == "promoted") {
          jp["action_error_before"] = p.error_before;
          jp["action_error_after"] = p.error_after;
        }
        jg["precision"].push_back(jp);
      }
    }
    jg["layers"] = nlohmann::ordered_json::array();
    for (const LayerAccuracy& l : g.layers) {
      jg["layers"].push_back({{"layer", l.layer},
                              {"max_abs_error", l.max_abs_error},
                              {"mean_abs_error", l.mean_abs_error},
                              {"float_abs_max", l.float_abs_max}});
    }
    if (g.check == "action") {
      jg["action"] = {{"range", g.action_range},
                      {"max_abs_error", g.action_max_error},
                      {"max_error_fraction", g.action_max_error / g.action_range}};
      if (g.action_error_all_16x8 >= 0) {
        jg["action"]["max_error_fraction_all_16x8"] = g.action_error_all_16x8;
        jg["action"]["headroom"] = g.headroom;
        jg["action"]["headroom_tried"] = nlohmann::ordered_json::array();
        for (const auto& [h, e] : g.headroom_tried) {
          jg["action"]["headroom_tried"].push_back({{"headroom", h}, {"max_error_fraction", e}});
        }
      }
    } else if (g.check == "decision") {
      jg["decision"] = {{"threshold", g.threshold}, {"agreement", g.agreement}};
      if (g.auc_float >= 0 && g.auc_int >= 0) {
        jg["decision"]["auc_float"] = g.auc_float;
        jg["decision"]["auc_int"] = g.auc_int;
        jg["decision"]["auc_drop"] = g.auc_float - g.auc_int;
        jg["decision"]["auc_float_at_output_steps"] = g.auc_output_steps;
      }
    }
    jg["pass"] = g.pass;
    j["graphs"].push_back(jg);
  }
  return j.dump(2) + "\n";
}

std::string Report::to_table() const {
  std::ostringstream o;
  o << std::setprecision(4);
  for (const GraphReport& g : graphs) {
    o << "graph '" << g.graph << "' (" << g.mode << ", " << g.held_out_rows << " held-out rows)\n";
    o << "  " << std::left << std::setw(24) << "layer" << std::right << std::setw(12) << "max|err|"
      << std::setw(12) << "mean|err|" << std::setw(12) << "max|float|"
      << "\n";
    for (const LayerAccuracy& l : g.layers) {
      o << "  " << std::left << std::setw(24) << l.layer << std::right << std::setw(12)
        << l.max_abs_error << std::setw(12) << l.mean_abs_error << std::setw(12) << l.float_abs_max
        << "\n";
    }
    for (const LayerPrecision& p : g.precision) {
      o << "  " << std::left << std::setw(24) << p.layer << std::right << " " << p.precision << " ("
        << p.weights << " weights): " << p.reason;
      if (p.reason == "promoted") {
        o << ", action error " << 100.0 * p.error_before << " % -> " << 100.0 * p.error_after
          << " %";
      }
      o << "\n";
    }
    if (g.check == "action" && g.action_error_all_16x8 >= 0) {
      o << "  action error with every layer 16x8: " << 100.0 * g.action_error_all_16x8 << " %\n";
      if (g.headroom_tried.size() > 1) {
        o << "  activation headroom " << g.headroom << " (best action error at headroom";
        for (const auto& [h, e] : g.headroom_tried) o << " " << h << ": " << 100.0 * e << " %";
        o << ")\n";
      }
    }
    if (g.check == "action") {
      o << "  action error: max " << g.action_max_error << " of range " << g.action_range << " = "
        << 100.0 * g.action_max_error / g.action_range << " % -> " << (g.pass ? "pass" : "FAIL")
        << "\n";
    } else if (g.check == "decision") {
      o << "  decisions at threshold " << g.threshold << ": " << 100.0 * g.agreement << " % agree";
      if (g.auc_float >= 0 && g.auc_int >= 0) {
        o << "; AUC on the labelled rows " << std::setprecision(6) << g.auc_int << " (float "
          << g.auc_float << ", float at the output's steps " << g.auc_output_steps << ")"
          << std::setprecision(4);
      }
      o << " -> " << (g.pass ? "pass" : "FAIL") << "\n";
    }
  }
  o << "accuracy: " << (pass ? "pass" : "FAIL") << "\n";
  return o.str();
}

}  // namespace dodont::exporter
