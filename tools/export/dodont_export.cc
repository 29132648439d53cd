// dodont-export: float checkpoints to fixed-point model files (quantize), and random checkpoints of
// a given architecture with calibration data (synth).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "dodont/file_io.h"
#include "dodont/model_writer.h"
#include "export/export.h"
#include "export/onnx_export.h"
#include "export/onnx_import.h"
#include "export/synth.h"

namespace {

using namespace dodont;
using namespace dodont::exporter;

int fail(const std::string& message) {
  std::fprintf(stderr, "dodont-export: %s\n", message.c_str());
  return 1;
}

// dodont-export synth: a random checkpoint of --arch, with matching calibration rows.
int run_synth(const exporter::SynthSpec& spec, const std::string& out,
              const std::string& calib_out) {
  std::string error;
  std::vector<uint8_t> bytes;
  CalibrationSet calib;
  if (!synth_checkpoint(spec, &bytes, calib_out.empty() ? nullptr : &calib, &error))
    return fail(error);
  if (!write_file_atomic(out, bytes, &error)) return fail(error);
  if (!calib_out.empty() && !write_calibration(calib_out, calib, &error)) return fail(error);
  std::printf("wrote %s (%zu bytes)%s\n", out.c_str(), bytes.size(),
              calib_out.empty() ? "" : (" and " + calib_out).c_str());
  return 0;
}

// dodont-export onnx: a float checkpoint's graph out as an ONNX model.
int run_onnx_out(const std::string& onnx_ckpt, std::string onnx_out_graph, const std::string& out) {
  std::string error;
  FileStorage storage;
  size_t size = 0;
  Model m{};
  Error err;
  if (!read_file_aligned(onnx_ckpt, &storage, &size, &error)) return fail(error);
  if (model_load(reinterpret_cast<const uint8_t*>(storage.data()), size, &m, &err) != Status::kOk)
    return fail(onnx_ckpt + ": " + err.message);
  if (onnx_out_graph.empty()) {
    if (m.graph_count == 0) return fail(onnx_ckpt + ": the file has no graphs");
    onnx_out_graph =
        model_find_graph(m, "policy") != format::kNone ? "policy" : model_graph(m, 0).name;
  }
  if (!export_onnx(m, onnx_out_graph, out, &error)) return fail(onnx_ckpt + ": " + error);
  std::printf("wrote %s (graph '%s')\n", out.c_str(), onnx_out_graph.c_str());
  return 0;
}

// dodont-export import: an ONNX model into a float checkpoint (with --with's layout metadata).
int run_import(const std::string& import_path, const std::string& import_graph,
               const std::string& with_path, const std::string& out) {
  std::string error;
  FileStorage storage;
  size_t size = 0;
  Model with{};
  if (!with_path.empty()) {
    Error err;
    if (!read_file_aligned(with_path, &storage, &size, &error)) return fail(error);
    if (model_load(reinterpret_cast<const uint8_t*>(storage.data()), size, &with, &err) !=
        Status::kOk) {
      return fail(with_path + ": " + err.message);
    }
  }
  std::vector<uint8_t> bytes;
  OnnxInputs onnx_inputs;
  if (!import_onnx(import_path, import_graph, &bytes, &onnx_inputs, &error,
                   with_path.empty() ? nullptr : &with)) {
    return fail(error);
  }
  if (!write_file_atomic(out, bytes, &error)) return fail(error);
  std::printf("wrote %s (graph '%s', %zu input(s), %zu bytes)\n", out.c_str(), import_graph.c_str(),
              onnx_inputs.dims.size(), bytes.size());
  return 0;
}

// --precision LAYER=16x8|16x16 into options.
bool parse_precision(const std::vector<std::string>& precision, exporter::ExportOptions* options,
                     std::string* error) {
  for (const std::string& p : precision) {
    const size_t eq = p.find('=');
    const std::string layer = p.substr(0, eq),
                      value = eq == std::string::npos ? "" : p.substr(eq + 1);
    if (eq == std::string::npos || layer.empty() || (value != "16x8" && value != "16x16")) {
      *error = "--precision " + p + ": expected LAYER=16x8 or LAYER=16x16";
      return false;
    }
    options->precision[layer] = value;
  }
  return true;
}

// The checkpoints (or one ONNX model, imported as graph --graph); for .npy calibration of a
// checkpoint's graph (--graph without an ONNX model) the inputs' dims from the graph itself, in
// its own element order.
bool read_inputs(const std::vector<std::string>& checkpoints, const std::string& onnx_graph,
                 std::vector<exporter::Checkpoint>* inputs, exporter::OnnxInputs* onnx_inputs,
                 std::string* onnx_path, std::string* error) {
  const auto is_onnx = [](const std::string& p) {
    return p.size() > 5 && p.compare(p.size() - 5, 5, ".onnx") == 0;
  };
  for (const std::string& path : checkpoints) {
    if (is_onnx(path)) {
      if (!onnx_path->empty()) {
        *error = path + ": one ONNX model per export (" + *onnx_path + " too)";
        return false;
      }
      if (onnx_graph.empty()) {
        *error = path + ": an ONNX model needs --graph NAME";
        return false;
      }
      std::vector<uint8_t> bytes;
      if (!import_onnx(path, onnx_graph, &bytes, onnx_inputs, error)) return false;
      *onnx_path = path;
      inputs->push_back({path, std::move(bytes)});
      continue;
    }
    FileStorage storage;
    size_t size = 0;
    if (!read_file_aligned(path, &storage, &size, error)) return false;
    const uint8_t* p = reinterpret_cast<const uint8_t*>(storage.data());
    inputs->push_back({path, std::vector<uint8_t>(p, p + size)});
  }
  // .npy rows for a checkpoint's graph (--graph without an ONNX model): the inputs' dims from the
  // graph itself, in its own element order.
  if (onnx_path->empty() && !onnx_graph.empty()) {
    for (const Checkpoint& c : *inputs) {
      std::vector<uint64_t> words(c.bytes.size() / 8 + 1);
      std::memcpy(words.data(), c.bytes.data(), c.bytes.size());
      Model m{};
      Error err;
      if (model_load(reinterpret_cast<const uint8_t*>(words.data()), c.bytes.size(), &m, &err) !=
          Status::kOk) {
        continue;  // export_model names the bad file below
      }
      const uint32_t g = model_find_graph(m, onnx_graph.c_str());
      if (g == format::kNone) continue;
      const GraphView gv = model_graph(m, g);
      for (uint32_t k = 0; k < gv.input_count; ++k) {
        const ValueView v = model_value(m, gv.inputs[k]);
        onnx_inputs->dims.push_back({v.dims[0], v.dims[1], v.dims[2]});
        onnx_inputs->image.push_back(false);
      }
    }
    if (onnx_inputs->dims.empty()) {
      *error = "--graph " + onnx_graph + ": no checkpoint has that graph";
      return false;
    }
  }
  return true;
}

// Every --calib file into one set: calibration containers (one graph once), or one .npy array
// per input of graph --graph.
bool read_calibrations(const std::vector<std::string>& calib_paths, const std::string& onnx_graph,
                       const std::string& onnx_path, const exporter::OnnxInputs& onnx_inputs,
                       exporter::CalibrationSet* calib, std::string* error) {
  uint32_t npy_inputs = 0;
  for (const std::string& path : calib_paths) {
    if (path.size() > 4 && path.compare(path.size() - 4, 4, ".npy") == 0) {
      if (onnx_graph.empty()) {
        *error = path + ": .npy calibration needs --graph NAME (the graph it feeds)";
        return false;
      }
      if (!read_npy_rows(path, onnx_graph, npy_inputs++, onnx_inputs, calib, error)) return false;
      continue;
    }
    CalibrationSet one;
    if (!read_calibration(path, &one, error)) return false;
    for (auto& [graph, rows] : one.graphs) {
      if (!calib->graphs.emplace(graph, std::move(rows)).second) {
        *error = path + ": graph '" + graph + "' is calibrated by an earlier --calib file too";
        return false;
      }
    }
    calib->labels.merge(one.labels);
  }
  if (npy_inputs > 0 && npy_inputs != onnx_inputs.dims.size()) {
    *error = (onnx_path.empty() ? "--graph " + onnx_graph : onnx_path) + ": graph '" + onnx_graph +
             "' has " + std::to_string(onnx_inputs.dims.size()) + " inputs, " +
             std::to_string(npy_inputs) +
             " .npy calibration file(s) given (one per input, in order)";
    return false;
  }
  return true;
}

// The arguments of each subcommand, filled by CLI11.
struct QuantizeArgs {
  dodont::exporter::ExportOptions options;
  std::vector<std::string> checkpoints, calib_paths, precision;
  std::string out, report_path, skills_path, onnx_graph;
  bool force = false;
};
struct SynthArgs {
  dodont::exporter::SynthSpec spec;
  std::string out, calib_out;
};
struct ImportArgs {
  std::string model, graph, with, out;
};
struct OnnxOutArgs {
  std::string checkpoint, graph, out;
};

CLI::App* add_quantize_command(CLI::App& app, QuantizeArgs* a) {
  dodont::exporter::ExportOptions& options = a->options;
  CLI::App* quantize = app.add_subcommand(
      "quantize", "quantise every float graph of the checkpoints into one model file");
  quantize
      ->add_option("CHECKPOINT", a->checkpoints,
                   "f32 checkpoints (dodont.kind = checkpoint), e.g. skills and safety scorer; or "
                   "one ONNX model (.onnx, with --graph)")
      ->required();
  quantize
      ->add_option("--calib", a->calib_paths,
                   "calibration data (dodont.kind = calibration), one file or one per checkpoint; "
                   "for an ONNX model, one NumPy .npy array (rows x input) per graph input")
      ->required();
  quantize->add_option("--graph", a->onnx_graph,
                       "the graph an ONNX model becomes: policy, phi, safety, instruction or "
                       "controller");
  quantize->add_option("-o,--output", a->out, "deployable model file to write")->required();
  quantize->add_option("--report", a->report_path, "also write the accuracy report as JSON");
  quantize
      ->add_option("--percentile", options.quantize.percentile,
                   "calibration range: percentile of |x| (100 = min/max)")
      ->check(CLI::Range(50.0, 100.0));
  quantize
      ->add_option("--headroom", options.quantize.headroom,
                   "16x8: scales cover this multiple of the calibrated range (default 1.5)")
      ->check(CLI::Range(1.0, 16.0));
  quantize
      ->add_option(
          "--max-action-error", options.max_action_error,
          "policy/controller: max |action error| as a fraction of the range (default 0.02)")
      ->check(CLI::Range(0.0, 1.0));
  quantize
      ->add_option("--min-agreement", options.min_agreement,
                   "safety/instruction: minimum fraction of agreeing decisions (default 0.99)")
      ->check(CLI::Range(0.0, 1.0));
  quantize
      ->add_option("--max-auc-drop", options.max_auc_drop,
                   "safety/instruction with labelled calibration rows: the integer graph's AUC "
                   "at most this far below the float one's (default 0.005)")
      ->check(CLI::Range(0.0, 1.0));
  quantize->add_option("--skills", a->skills_path,
                       "named skills for the robot host: JSON {\"name\": [z1, ...], ...}");
  quantize
      ->add_option("--safety-threshold", options.safety_threshold,
                   "safety score below which the host's monitor falls back (default: the "
                   "checkpoint's, else 0.5)")
      ->check(CLI::Range(0.0, 1.0));
  quantize
      ->add_option("--frame-max-age-ms", options.frame_max_age_ms,
                   "pixel safety (graph 'instruction'): a camera frame older than this at a "
                   "runner step puts the robot in its fallback (default: three runner periods)")
      ->check(CLI::Range(0.1, 1000.0));
  quantize->add_option("--precision", a->precision,
                       "LAYER=16x8|16x16: fix a fully connected layer's weights (e.g. "
                       "policy/fc0=16x16); policy and controller layers not given are chosen to "
                       "meet --max-action-error with the fewest extra weight bytes");
  quantize->add_flag("--force", a->force, "write the model even when the accuracy check fails");
  return quantize;
}

CLI::App* add_synth_command(CLI::App& app, SynthArgs* a) {
  CLI::App* synth =
      app.add_subcommand("synth", "write a random f32 checkpoint of a given architecture");
  synth->add_option("--graph", a->spec.graph, "policy, phi, instruction, safety or controller");
  synth->add_option("--arch", a->spec.arch, "mlp:IN-H1-...-OUT or cnn:HxWxC:C1-...-Ck:F1-...-OUT")
      ->required();
  synth->add_option("--skill-dim", a->spec.skill_dim,
                    "mlp: the last D inputs form a second input (the skill)");
  synth->add_option("--seed", a->spec.seed, "random seed");
  synth->add_option("-o,--output", a->out, "checkpoint file to write")->required();
  synth->add_option("--calib-out", a->calib_out, "also write matching random calibration data");
  synth->add_option("--calib-rows", a->spec.calib_rows, "calibration rows (default 512)")
      ->check(CLI::Range(1u, 1u << 20));
  return synth;
}

CLI::App* add_import_command(CLI::App& app, ImportArgs* a) {
  CLI::App* import_cmd = app.add_subcommand(
      "import", "write an ONNX model as a float checkpoint (for dodont-simbus-compare, inspect)");
  import_cmd->add_option("MODEL", a->model, "the .onnx file")->required();
  import_cmd->add_option("--graph", a->graph, "policy, phi, safety, instruction or controller")
      ->required();
  import_cmd->add_option("--with", a->with,
                         "a checkpoint whose metadata to carry, e.g. dodont-train layout's "
                         "runner.* keys");
  import_cmd->add_option("-o,--output", a->out, "checkpoint file to write")->required();
  return import_cmd;
}

CLI::App* add_onnx_command(CLI::App& app, OnnxOutArgs* a) {
  CLI::App* onnx_cmd =
      app.add_subcommand("onnx", "write a float graph of a checkpoint as an ONNX model");
  onnx_cmd->add_option("CHECKPOINT", a->checkpoint, "f32 checkpoint")->required();
  onnx_cmd->add_option("--graph", a->graph, "the graph (default: policy, else the first)");
  onnx_cmd->add_option("-o,--output", a->out, "the .onnx file to write")->required();
  return onnx_cmd;
}

// dodont-export quantize: read the inputs, export, print the report, write the model if it
// passed (or --force). Exit 0 written and passed, 3 written with --force, 1 on error.
int run_quantize(QuantizeArgs& a) {
  using namespace dodont::exporter;
  std::string error;
  if (!parse_precision(a.precision, &a.options, &error)) return fail(error);
  std::vector<Checkpoint> inputs;
  OnnxInputs onnx_inputs;
  std::string onnx_path;
  if (!read_inputs(a.checkpoints, a.onnx_graph, &inputs, &onnx_inputs, &onnx_path, &error))
    return fail(error);
  CalibrationSet calib;
  if (!read_calibrations(a.calib_paths, a.onnx_graph, onnx_path, onnx_inputs, &calib, &error))
    return fail(error);
  if (!a.skills_path.empty() && !read_named_skills(a.skills_path, &a.options.skills, &error)) {
    return fail(error);
  }
  std::vector<uint8_t> model;
  Report report;
  if (!export_model(inputs, calib, a.options, &model, &report, &error)) return fail(error);
  std::fputs(report.to_table().c_str(), stdout);
  if (!a.report_path.empty()) {
    std::ofstream f(a.report_path);
    f << report.to_json();
    if (!f) return fail(a.report_path + ": cannot write the report");
  }
  if (!report.pass && !a.force) {
    return fail("accuracy check failed; " + a.out +
                " not written (use --force to write it anyway)");
  }
  if (!dodont::write_file_atomic(a.out, model, &error)) return fail(error);
  std::printf("wrote %s (%zu bytes)\n", a.out.c_str(), model.size());
  return report.pass ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "dodont-export: turn float checkpoints into fixed-point model files.\n\n"
      "Examples:\n"
      "  dodont-export synth --graph policy --arch mlp:85-1024-1024-12 --skill-dim 2 --seed 1 \\\n"
      "      -o policy.ckpt --calib-out policy.calib\n"
      "  dodont-export quantize policy.ckpt --calib policy.calib -o policy.ddnt --report "
      "report.json\n"
      "  dodont-export quantize run/checkpoint.dodont safety.ckpt --calib run/calibration.dodont "
      "\\\n"
      "      --calib safety.calib --skills skills.json -o robot.ddnt\n"
      "  dodont-export synth --graph instruction --arch cnn:64x64x6:32-64-128-256:256-256-1 \\\n"
      "      -o scorer.ckpt --calib-out scorer.calib --calib-rows 64\n"
      "  dodont-export quantize policy.onnx --graph policy --calib obs.npy --calib z.npy \\\n"
      "      -o policy.ddnt --report report.json"};
  app.require_subcommand(1);
  QuantizeArgs quantize_args;
  SynthArgs synth_args;
  ImportArgs import_args;
  OnnxOutArgs onnx_args;
  add_quantize_command(app, &quantize_args);
  CLI::App* synth = add_synth_command(app, &synth_args);
  CLI::App* import_cmd = add_import_command(app, &import_args);
  CLI::App* onnx_cmd = add_onnx_command(app, &onnx_args);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "dodont-export: %s (see --help)\n", e.what());
    return 2;
  }
  if (synth->parsed()) return run_synth(synth_args.spec, synth_args.out, synth_args.calib_out);
  if (onnx_cmd->parsed()) return run_onnx_out(onnx_args.checkpoint, onnx_args.graph, onnx_args.out);
  if (import_cmd->parsed()) {
    return run_import(import_args.model, import_args.graph, import_args.with, import_args.out);
  }
  return run_quantize(quantize_args);  // require_subcommand(1): the only one left
}
