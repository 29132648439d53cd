// The exporter: quantise -> run in the runtime -> compare with a float forward pass, over random
// architectures; self-tests pass; re-exports are byte-identical; bad inputs get one clear error.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>

#include "dodont/metadata.h"
#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "export/calibration.h"
#include "export/export.h"
#include "export/float_graph.h"
#include "export/synth.h"

namespace dodont::exporter {
namespace {

using namespace format;

constexpr float kFirstLayerPeak = 8.0f;  // PromotesExactlyTheLayerThatNeeds16x16

struct Loaded {
  explicit Loaded(const std::vector<uint8_t>& b) : words(b.size() / 8 + 1) {
    std::memcpy(words.data(), b.data(), b.size());
    Error err;
    status = model_load(reinterpret_cast<uint8_t*>(words.data()), b.size(), &model, &err);
    arena_words.resize(model.arena_bytes / 8 + 16);
    arena = reinterpret_cast<uint8_t*>((reinterpret_cast<uintptr_t>(arena_words.data()) + 63) / 64 *
                                       64);
  }
  std::vector<uint64_t> words, arena_words;
  uint8_t* arena = nullptr;
  Model model{};
  Status status;
};

struct Exported {
  std::vector<uint8_t> checkpoint, model;
  CalibrationSet calib;
  Report report;
};

Exported synth_and_export(const SynthSpec& spec, const ExportOptions& options = ExportOptions{}) {
  Exported e;
  std::string error;
  EXPECT_TRUE(synth_checkpoint(spec, &e.checkpoint, &e.calib, &error)) << error;
  EXPECT_TRUE(export_model({{"ckpt", e.checkpoint}}, e.calib, options, &e.model, &e.report, &error))
      << error;
  return e;
}

// The checkpoint rebuilt with its graphs, tensors and metadata, plus what add() writes; edit(),
// when given, may change the f32 data of each tensor (by name) on the way.
using TensorEdit = std::function<void(const std::string& name, std::vector<float>& data)>;
std::vector<uint8_t> with_metadata(const std::vector<uint8_t>& checkpoint,
                                   const std::function<void(ModelWriter&)>& add,
                                   const TensorEdit& edit = nullptr) {
  Loaded ck(checkpoint);
  EXPECT_EQ(ck.status, Status::kOk);
  ModelWriter w;
  for (uint32_t i = 0; i < ck.model.metadata_count; ++i) {
    const MetaView v = model_meta(ck.model, i);
    w.set_raw(std::string(reinterpret_cast<const char*>(v.key), v.key_bytes), v.type, v.raw,
              v.raw_bytes);
  }
  std::vector<uint32_t> handle(ck.model.tensor_count);
  for (uint32_t t = 0; t < ck.model.tensor_count; ++t) {
    const TensorView tv = model_tensor(ck.model, t);
    std::vector<float> data;
    if (edit && tv.dtype == static_cast<uint32_t>(DType::kF32)) {
      data.assign(static_cast<const float*>(tv.data),
                  static_cast<const float*>(tv.data) + tv.elements);
      edit(tv.name, data);
    }
    handle[t] = w.add_tensor(tv.name, static_cast<DType>(tv.dtype),
                             std::vector<uint32_t>(tv.dims, tv.dims + tv.rank),
                             data.empty() ? tv.data : data.data());
  }
  for (uint32_t gi = 0; gi < ck.model.graph_count; ++gi) {
    const GraphView g = model_graph(ck.model, gi);
    const uint32_t graph = w.add_graph(g.name, true);
    for (uint32_t v = 0; v < g.value_count; ++v) {
      const ValueView vv = model_value(ck.model, g.first_value + v);
      w.add_value(graph, DType::kF32, {vv.dims[0], vv.dims[1], vv.dims[2]});
    }
    for (uint32_t k = 0; k < g.op_count; ++k) {
      const OpView o = model_op(ck.model, g.first_op + k);
      OpSpec op{static_cast<OpType>(o.op), {}, o.output - g.first_value};
      for (uint32_t i = 0; i < o.input_count; ++i) op.inputs.push_back(o.inputs[i] - g.first_value);
      for (uint32_t t = 0; t < kOpTensorSlots; ++t) {
        op.tensors[t] = o.tensors[t] == kNone ? kNone : handle[o.tensors[t]];
      }
      w.add_op(graph, op);
    }
    std::vector<uint32_t> in, out;
    for (uint32_t i = 0; i < g.input_count; ++i) in.push_back(g.inputs[i] - g.first_value);
    for (uint32_t i = 0; i < g.output_count; ++i) out.push_back(g.outputs[i] - g.first_value);
    w.set_graph_io(graph, in, out);
  }
  add(w);
  std::vector<uint8_t> bytes;
  std::string error;
  EXPECT_TRUE(w.finish(&bytes, &error)) << error;
  return bytes;
}

std::vector<std::string> names(const char* prefix, int n) {
  std::vector<std::string> v;
  for (int i = 0; i < n; ++i) v.push_back(std::string(prefix) + std::to_string(i));
  return v;
}

// A policy over 27 observation elements and a 3-D skill, 5 actions, with the runner metadata
// the trainer writes for a torque-controlled robot.
void add_torque_runner_metadata(ModelWriter& w) {
  w.set_array_string("runner.observation", names("q:j", 27));
  w.set_array_string("runner.observation_unit", std::vector<std::string>(27, "rad"));
  w.set_array_string("runner.action", names("j", 5));
  w.set_string("runner.action_mode", "torque");
  w.set_array_f32("runner.action_offset_nm", std::vector<float>(5, 0.0f));
  w.set_array_f32("runner.action_scale_nm", {120, 90, 60, 90, 60});
  w.set_i64("runner.period_ns", 20'000'000);
  w.set_u32("runner.skill_dim", 3);
}

SynthSpec policy_27_3_5() {
  SynthSpec spec;
  spec.arch = "mlp:30-48-5";
  spec.skill_dim = 3;
  spec.calib_rows = 50;
  return spec;
}

// Float forward of the checkpoint vs the runtime on the deployable, on the calibration rows,
// computed here independently of the exporter's own report.
double max_output_error(const Exported& e, const std::string& graph) {
  Loaded ck(e.checkpoint), dep(e.model);
  EXPECT_EQ(ck.status, Status::kOk);
  EXPECT_EQ(dep.status, Status::kOk);
  FloatGraph fg;
  std::string error;
  EXPECT_TRUE(fg.init(ck.model, model_find_graph(ck.model, graph.c_str()), &error));
  const uint32_t g = model_find_graph(dep.model, graph.c_str());
  State s;
  Error err;
  EXPECT_EQ(state_init(dep.model, dep.arena, dep.model.arena_bytes, KernelChoice::kAuto, &s, &err),
            Status::kOk);
  const GraphView gv = model_graph(dep.model, g);
  // input and output quantisation from the published metadata
  const auto meta_array = [&](const std::string& key, std::vector<double>* out) {
    const uint32_t i = model_find_meta(dep.model, key.c_str());
    ASSERT_NE(i, kNone) << key;
    const MetaView v = model_meta(dep.model, i);
    out->clear();
    for (uint32_t k = 0; k < v.count; ++k) {
      const uint32_t bits = load_u32(v.value + 4 * k);
      if (v.array_type == static_cast<uint32_t>(MetaType::kF32)) {
        float f;
        std::memcpy(&f, &bits, 4);
        out->push_back(f);
      } else {
        out->push_back(static_cast<int32_t>(bits));
      }
    }
  };
  double worst = 0;
  const auto& rows = e.calib.graphs.at(graph);
  for (size_t r = 0; r < rows.size(); r += 7) {
    fg.run(rows[r]);
    for (uint32_t i = 0; i < gv.input_count; ++i) {
      std::vector<double> scale, zp;
      meta_array(graph + ".input" + std::to_string(i) + ".scale", &scale);
      meta_array(graph + ".input" + std::to_string(i) + ".zero_point", &zp);
      const ValueView v = model_value(dep.model, gv.inputs[i]);
      void* dst = graph_input(dep.model, s, g, i);
      for (uint64_t k = 0; k < v.elements; ++k) {
        const double q = std::round(rows[r][i][k] / scale[k]) + zp[k];
        if (v.dtype == static_cast<uint32_t>(DType::kS16)) {
          static_cast<int16_t*>(dst)[k] = static_cast<int16_t>(std::clamp(q, -32768.0, 32767.0));
        } else {
          static_cast<int8_t*>(dst)[k] = static_cast<int8_t>(std::clamp(q, -128.0, 127.0));
        }
      }
    }
    EXPECT_EQ(graph_run(dep.model, s, g), Status::kOk);
    std::vector<double> scale, zp;
    meta_array(graph + ".output0.scale", &scale);
    meta_array(graph + ".output0.zero_point", &zp);
    const ValueView v = model_value(dep.model, gv.outputs[0]);
    const void* y = graph_output(dep.model, s, g, 0);
    const std::vector<double>& ref = fg.value(fg.graph().outputs[0] - fg.graph().first_value);
    for (uint64_t k = 0; k < v.elements; ++k) {
      const double q = v.dtype == static_cast<uint32_t>(DType::kS16)
                           ? static_cast<const int16_t*>(y)[k]
                           : static_cast<const int8_t*>(y)[k];
      worst = std::max(worst, std::fabs((q - zp[k]) * scale[k] - ref[k]));
    }
  }
  return worst;
}

TEST(Export, MlpsOfRandomShapesMatchFloat) {
  struct Case {
    const char* graph;
    const char* arch;
    uint32_t skill;
    double tolerance;  // real units
  } cases[] = {
      {"policy", "mlp:24-64-64-6", 4, 0.03},        {"policy", "mlp:85-256-256-12", 2, 0.03},
      {"phi", "mlp:18-128-128-2", 0, 0.1},          {"safety", "mlp:36-64-1", 0, 0.01},
      {"controller", "mlp:20-32-32-32-8", 0, 0.03}, {"policy", "mlp:7-9-3", 0, 0.02},
  };
  uint64_t seed = 10;
  for (const Case& c : cases) {
    SynthSpec spec;
    spec.graph = c.graph;
    spec.arch = c.arch;
    spec.skill_dim = c.skill;
    spec.seed = seed++;
    // decisions need enough held-out rows that one borderline row is not a 1 % miss
    spec.calib_rows = std::string(c.graph) == "safety" ? 2000 : 200;
    const Exported e = synth_and_export(spec);
    EXPECT_TRUE(e.report.pass) << c.arch << "\n" << e.report.to_table();
    EXPECT_LT(max_output_error(e, c.graph), c.tolerance) << c.graph << " " << c.arch;
  }
}

TEST(Export, CnnScorerMatchesFloat) {
  SynthSpec spec;
  spec.graph = "instruction";
  spec.arch = "cnn:24x24x6:8-16:32-1";
  spec.seed = 3;
  spec.calib_rows = 40;
  const Exported e = synth_and_export(spec);
  EXPECT_TRUE(e.report.pass) << e.report.to_table();
  EXPECT_LT(max_output_error(e, "instruction"), 0.02);
  ASSERT_EQ(e.report.graphs.size(), 1u);
  EXPECT_EQ(e.report.graphs[0].mode, "8x8");
  EXPECT_EQ(e.report.graphs[0].check, "decision");
  // The relu after each weighted op is left out: the op's clamp at its zero point is the relu.
  Loaded dep(e.model);
  const GraphView g = model_graph(dep.model, model_find_graph(dep.model, "instruction"));
  uint32_t relus = 0;
  for (uint32_t k = 0; k < g.op_count; ++k)
    relus += model_op(dep.model, g.first_op + k).op == static_cast<uint32_t>(OpType::kRelu);
  EXPECT_EQ(relus, 0u);
  EXPECT_EQ(g.op_count, 5u);  // conv, conv, fc, fc, sigmoid
}

// The pixels (byte * instruction.input_scale, synth's frames span less than [0, 1]) are not
// calibrated: the input takes [0, 1], so every byte keeps its own code, b - 128, and the host reads
// instruction.input_scale to map its camera bytes.
TEST(Export, TheInstructionNetworksPixelsKeepEveryByte) {
  SynthSpec spec;
  spec.graph = "instruction";
  spec.arch = "cnn:24x24x6:8-16:32-1";
  spec.seed = 3;
  spec.calib_rows = 40;
  const Exported e = synth_and_export(spec);
  Loaded dep(e.model);
  std::vector<double> scale, zp, byte_scale;
  std::string error;
  ASSERT_TRUE(metadata::read_numbers(dep.model, "instruction.input0.scale", &scale, &error));
  ASSERT_TRUE(metadata::read_numbers(dep.model, "instruction.input0.zero_point", &zp, &error));
  ASSERT_EQ(scale.size(), 24u * 24 * 6);
  for (size_t i = 0; i < scale.size(); ++i) {
    ASSERT_NEAR(scale[i], 1.0 / 255, 1e-9) << i;
    ASSERT_EQ(zp[i], -128) << i;
  }
  double s = 0;
  EXPECT_TRUE(metadata::read_real(dep.model, "instruction.input_scale", &s, &error)) << error;
  EXPECT_NEAR(s, 1.0 / 255, 1e-9);
}

// A labelled decision graph's report gives the ROC AUC of the float and integer outputs on the
// held-out rows, and the AUC drop decides pass or fail with the agreement.
TEST(Export, LabelledDecisionRowsReportTheAucOfBothNetworks) {
  SynthSpec spec;
  spec.graph = "instruction";
  spec.arch = "cnn:24x24x6:8-16:32-1";
  spec.seed = 3;
  spec.calib_rows = 100;
  Exported e = synth_and_export(spec);
  EXPECT_LT(e.report.graphs[0].auc_float, 0);  // no labels: no AUC
  EXPECT_EQ(e.report.to_json().find("auc"), std::string::npos);
  // Labels by the float output against its median: the float network ranks them perfectly.
  Loaded ck(e.checkpoint);
  FloatGraph fg;
  std::string error;
  ASSERT_TRUE(fg.init(ck.model, model_find_graph(ck.model, "instruction"), &error)) << error;
  const uint32_t out = fg.graph().outputs[0] - fg.graph().first_value;
  std::vector<double> p;
  for (const auto& row : e.calib.graphs["instruction"]) {
    fg.run(row);
    p.push_back(fg.value(out)[0]);
  }
  std::vector<double> sorted = p;
  std::sort(sorted.begin(), sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (double x : p) e.calib.labels["instruction"].push_back(x >= median ? 1.0 : 0.0);
  Report report;
  std::vector<uint8_t> model;
  ASSERT_TRUE(
      export_model({{"ckpt", e.checkpoint}}, e.calib, ExportOptions{}, &model, &report, &error))
      << error;
  const GraphReport& g = report.graphs[0];
  EXPECT_DOUBLE_EQ(g.auc_float, 1.0);
  EXPECT_GT(g.auc_int, 0.9);
  EXPECT_LE(g.auc_int, 1.0);
  EXPECT_GT(g.auc_output_steps, 0.9);  // the float outputs at the int8 output's 1/256 steps
  EXPECT_LE(g.auc_output_steps, 1.0);
  EXPECT_TRUE(report.pass) << report.to_table();
  EXPECT_NE(report.to_json().find("\"auc_int\""), std::string::npos);
  EXPECT_NE(report.to_table().find("AUC on the labelled rows"), std::string::npos);
  // The drop decides: a budget below the measured drop fails the same export.
  ExportOptions strict;
  strict.max_auc_drop = g.auc_float - g.auc_int - 1e-9;
  ASSERT_TRUE(export_model({{"ckpt", e.checkpoint}}, e.calib, strict, &model, &report, &error));
  EXPECT_FALSE(report.pass);
  EXPECT_FALSE(report.graphs[0].pass);
}

// Labels travel with the rows through a calibration file; a label that is not 0 or 1, or a label
// tensor whose rows differ from the inputs', is refused with one line.
TEST(Export, CalibrationLabelsRoundTripAndBadOnesAreRefused) {
  CalibrationSet set;
  set.graphs["safety"] = {{{0.5, 1.0}}, {{-0.5, 2.0}}, {{1.5, 0.0}}};
  set.labels["safety"] = {1, 0, 1};
  const std::string path = ::testing::TempDir() + "labels.calib";
  std::string error;
  ASSERT_TRUE(write_calibration(path, set, &error)) << error;
  CalibrationSet back;
  ASSERT_TRUE(read_calibration(path, &back, &error)) << error;
  EXPECT_EQ(back.graphs, set.graphs);
  EXPECT_EQ(back.labels, set.labels);
  set.labels["safety"] = {1, 0};
  EXPECT_FALSE(write_calibration(path, set, &error));
  EXPECT_NE(error.find("do not match its rows"), std::string::npos) << error;
  const auto write_raw = [&](const std::vector<float>& labels, uint32_t label_rows) {
    ModelWriter w;
    w.set_string("dodont.kind", "calibration");
    const float in[3] = {1, 2, 3};
    w.add_tensor("calib/safety/in0", DType::kF32, {3, 1}, in);
    w.add_tensor("calib/safety/label", DType::kF32, {label_rows, 1}, labels.data());
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(w.finish(&bytes, &error)) << error;
    ASSERT_TRUE(write_file_atomic(path, bytes, &error)) << error;
  };
  write_raw({1, 0.5f, 0}, 3);
  EXPECT_FALSE(read_calibration(path, &back, &error));
  EXPECT_NE(error.find("a label is 0 (Don't) or 1 (Do)"), std::string::npos) << error;
  write_raw({1, 0}, 2);
  EXPECT_FALSE(read_calibration(path, &back, &error));
  EXPECT_NE(error.find("must be [rows, 1]"), std::string::npos) << error;
}

TEST(Export, ExportedModelPassesItsSelfTestOnEveryKernelSet) {
  SynthSpec spec;
  spec.arch = "mlp:30-48-5";
  spec.skill_dim = 3;
  spec.calib_rows = 50;
  const Exported e = synth_and_export(spec);
  Loaded dep(e.model);
  ASSERT_EQ(dep.status, Status::kOk);
  EXPECT_EQ(dep.model.selftest_count, 1u);
  for (KernelChoice k : {KernelChoice::kReference, KernelChoice::kAuto}) {
    State s;
    Error err;
    ASSERT_EQ(state_init(dep.model, dep.arena, dep.model.arena_bytes, k, &s, &err), Status::kOk);
    EXPECT_EQ(model_selftest(dep.model, s, &err), Status::kOk) << err.message;
  }
  const char* kind;
  uint32_t n;
  ASSERT_TRUE(model_meta_string(dep.model, "dodont.kind", &kind, &n));
  EXPECT_EQ(std::string(kind, n), "deployable");
  std::vector<std::string> crcs;
  std::string error;
  ASSERT_TRUE(metadata::read_strings(dep.model, "dodont.source_checkpoint_crc32c", &crcs, &error));
  ASSERT_EQ(crcs.size(), 1u);
  EXPECT_EQ(std::stoul(crcs[0], nullptr, 16), load_u32(e.checkpoint.data() + header::kCrc32c));
}

TEST(Export, ReExportIsByteIdentical) {
  SynthSpec spec;
  spec.arch = "mlp:16-32-4";
  spec.calib_rows = 60;
  const Exported a = synth_and_export(spec);
  const Exported b = synth_and_export(spec);
  EXPECT_EQ(a.checkpoint, b.checkpoint);
  EXPECT_EQ(a.model, b.model);
}

TEST(Export, CarriesTheCheckpointsMetadata) {
  SynthSpec spec;
  spec.arch = "mlp:4-8-2";
  spec.calib_rows = 20;
  Exported e;
  std::string error;
  ASSERT_TRUE(synth_checkpoint(spec, &e.checkpoint, &e.calib, &error)) << error;
  e.checkpoint = with_metadata(e.checkpoint, [](ModelWriter& w) {
    w.set_array_string("policy.action_names", {"hip", "knee"});
    w.set_string("dodont.train.env", "cheetah");
    w.set_string("dodont.train.config", "width 1024 ...");  // trainer-only: not carried
    w.set_i64("dodont.train.adam.policy", 4000);
  });
  ASSERT_TRUE(
      export_model({{"ckpt", e.checkpoint}}, e.calib, ExportOptions{}, &e.model, &e.report, &error))
      << error;
  Loaded dep(e.model);
  ASSERT_EQ(dep.status, Status::kOk);
  EXPECT_NE(model_find_meta(dep.model, "dodont.train.env"), kNone);
  EXPECT_EQ(model_find_meta(dep.model, "dodont.train.config"), kNone);
  EXPECT_EQ(model_find_meta(dep.model, "dodont.train.adam.policy"), kNone);
  const uint32_t i = model_find_meta(dep.model, "policy.action_names");
  ASSERT_NE(i, kNone);
  EXPECT_EQ(model_meta(dep.model, i).count, 2u);
  EXPECT_NE(model_find_meta(dep.model, "policy.input0.scale"), kNone);
  EXPECT_NE(model_find_meta(dep.model, "policy.output0.zero_point"), kNone);
}

TEST(Export, RejectsBadInputsWithOneClearError) {
  SynthSpec spec;
  spec.arch = "mlp:6-8-2";
  spec.calib_rows = 20;
  Exported e;
  std::string error;
  ASSERT_TRUE(synth_checkpoint(spec, &e.checkpoint, &e.calib, &error));
  std::vector<uint8_t> model;
  Report report;
  // a deployable is not a checkpoint
  ASSERT_TRUE(
      export_model({{"ckpt", e.checkpoint}}, e.calib, ExportOptions{}, &model, &report, &error));
  EXPECT_FALSE(export_model({{"ckpt", model}}, e.calib, ExportOptions{}, &model, &report, &error));
  EXPECT_NE(error.find("not \"checkpoint\""), std::string::npos) << error;
  // calibration for another graph
  CalibrationSet other;
  other.graphs["phi"] = e.calib.graphs["policy"];
  EXPECT_FALSE(
      export_model({{"ckpt", e.checkpoint}}, other, ExportOptions{}, &model, &report, &error));
  EXPECT_NE(error.find("no rows for graph 'policy'"), std::string::npos) << error;
  // rows of the wrong width
  CalibrationSet narrow = e.calib;
  narrow.graphs["policy"][0][0].pop_back();
  EXPECT_FALSE(
      export_model({{"ckpt", e.checkpoint}}, narrow, ExportOptions{}, &model, &report, &error));
  EXPECT_NE(error.find("elements"), std::string::npos) << error;
  // NaN in the data
  CalibrationSet nan = e.calib;
  nan.graphs["policy"][0][0][0] = std::nan("");
  EXPECT_FALSE(
      export_model({{"ckpt", e.checkpoint}}, nan, ExportOptions{}, &model, &report, &error));
  EXPECT_NE(error.find("not finite"), std::string::npos) << error;
  // a corrupt checkpoint
  std::vector<uint8_t> corrupt = e.checkpoint;
  corrupt[corrupt.size() - 3] ^= 0x40;
  EXPECT_FALSE(
      export_model({{"ckpt", corrupt}}, e.calib, ExportOptions{}, &model, &report, &error));
  EXPECT_NE(error.find("CRC"), std::string::npos) << error;
  // bad architectures
  spec.arch = "mlp:6";
  EXPECT_FALSE(synth_checkpoint(spec, &e.checkpoint, &e.calib, &error));
  spec.arch = "cnn:8x8x3:4-4:2";
  EXPECT_FALSE(synth_checkpoint(spec, &e.checkpoint, &e.calib, &error));  // 3x3 after one conv
  EXPECT_NE(error.find("smaller than the 4x4 kernel"), std::string::npos) << error;
}

TEST(Export, ThresholdsDecidePassOrFail) {
  SynthSpec spec;
  spec.arch = "mlp:12-32-3";
  spec.calib_rows = 100;
  ExportOptions strict;
  strict.max_action_error = 1e-7;
  const Exported e = synth_and_export(spec, strict);
  EXPECT_FALSE(e.report.pass);
  EXPECT_NE(e.report.to_table().find("FAIL"), std::string::npos);
  EXPECT_NE(e.report.to_json().find("\"pass\": false"), std::string::npos);
}

TEST(Export, RunnerMetadataIsCarriedWhenItFitsTheGraphs) {
  Exported e;
  std::string error;
  ASSERT_TRUE(synth_checkpoint(policy_27_3_5(), &e.checkpoint, &e.calib, &error)) << error;
  e.checkpoint = with_metadata(e.checkpoint, add_torque_runner_metadata);
  ExportOptions options;
  options.skills = {{"run", "stand"}, {1, 0, 0, 0, 0, 0}, 3};
  ASSERT_TRUE(export_model({{"ckpt", e.checkpoint}}, e.calib, options, &e.model, &e.report, &error))
      << error;
  Loaded dep(e.model);
  ASSERT_EQ(dep.status, Status::kOk);
  std::vector<std::string> obs, skills;
  std::vector<double> scale, table;
  ASSERT_TRUE(metadata::read_strings(dep.model, "runner.observation", &obs, &error));
  EXPECT_EQ(obs.size(), 27u);
  ASSERT_TRUE(metadata::read_numbers(dep.model, "runner.action_scale_nm", &scale, &error));
  EXPECT_EQ(scale, (std::vector<double>{120, 90, 60, 90, 60}));
  ASSERT_TRUE(metadata::read_strings(dep.model, "runner.skill_names", &skills, &error));
  EXPECT_EQ(skills, (std::vector<std::string>{"run", "stand"}));
  ASSERT_TRUE(metadata::read_numbers(dep.model, "runner.skills", &table, &error));
  EXPECT_EQ(table.size(), 6u);
}

// Each case damages one key of an otherwise valid layout; the export fails naming that key.
TEST(Export, RunnerMetadataThatDoesNotFitIsRefused) {
  struct Case {
    const char* what;
    std::function<void(ModelWriter&)> damage;
    const char* message;
  } cases[] = {
      {"short observation",
       [](ModelWriter& w) {
         w.set_array_string("runner.observation", names("q:j", 26));
         w.set_array_string("runner.observation_unit", std::vector<std::string>(26, "rad"));
       },
       "runner.observation names 26 elements, policy.input0 has 27"},
      {"unnamed element",
       [](ModelWriter& w) {
         auto v = names("q:j", 27);
         v[4] = "bthigh";
         w.set_array_string("runner.observation", v);
       },
       "runner.observation[4] 'bthigh': expected KIND:NAME"},
      {"units", [](ModelWriter& w) { w.set_array_string("runner.observation_unit", {"rad"}); },
       "runner.observation_unit has 1 entries"},
      {"actions", [](ModelWriter& w) { w.set_array_string("runner.action", names("j", 4)); },
       "runner.action names 4 joints, policy.output0 has 5"},
      {"mode", [](ModelWriter& w) { w.set_string("runner.action_mode", "velocity"); },
       "runner.action_mode 'velocity'"},
      {"scale length",
       [](ModelWriter& w) {
         w.set_array_f32("runner.action_scale_nm", {1, 2});
       },
       "runner.action_scale_nm has 2 entries for 5 actions"},
      {"zero scale",
       [](ModelWriter& w) {
         w.set_array_f32("runner.action_scale_nm", {1, 2, 0, 4, 5});
       },
       "runner.action_scale_nm has a zero entry"},
      {"units of the other mode",
       [](ModelWriter& w) {
         w.set_array_f32("runner.action_scale_rad", {1, 1, 1, 1, 1});
       },
       "runner.action_scale_rad given, but runner.action_mode is torque"},
      {"period", [](ModelWriter& w) { w.set_i64("runner.period_ns", 10); },
       "runner.period_ns 10 outside"},
      {"skill dim", [](ModelWriter& w) { w.set_u32("runner.skill_dim", 4); },
       "runner.skill_dim is 4, the policy's skill input has 3 elements"},
      {"names without values",
       [](ModelWriter& w) { w.set_array_string("runner.skill_names", {"run"}); },
       "runner.skill_names and runner.skills come together"},
      {"skill table",
       [](ModelWriter& w) {
         w.set_array_string("runner.skill_names", {"run"});
         w.set_array_f32("runner.skills", {1, 0});
       },
       "runner.skills has 2 values, 1 skills x 3 expected"},
      {"fallback", [](ModelWriter& w) { w.set_string("runner.safety_fallback", "stand"); },
       "runner.safety_fallback 'stand' is neither damp nor a named skill"},
      {"threshold", [](ModelWriter& w) { w.set_f32("runner.safety_threshold", 1.5f); },
       "runner.safety_threshold 1.5"},
      {"goal",
       [](ModelWriter& w) {
         w.set_array_i32("runner.goal_indices", {0, 27});
       },
       "runner.goal_indices: 27"},
      {"wrong type", [](ModelWriter& w) { w.set_f32("runner.period_ns", 0.02f); },
       "metadata runner.period_ns: expected an integer"},
  };
  Exported e;
  std::string error;
  ASSERT_TRUE(synth_checkpoint(policy_27_3_5(), &e.checkpoint, &e.calib, &error)) << error;
  for (const Case& c : cases) {
    const auto ckpt = with_metadata(e.checkpoint, [&](ModelWriter& w) {
      add_torque_runner_metadata(w);
      c.damage(w);
    });
    std::vector<uint8_t> model;
    Report report;
    EXPECT_FALSE(export_model({{"ckpt", ckpt}}, e.calib, ExportOptions{}, &model, &report, &error))
        << c.what;
    EXPECT_NE(error.find(c.message), std::string::npos) << c.what << ": " << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << c.what;
  }
  // named skills of the wrong dimension from the options
  ExportOptions options;
  options.skills = {{"run"}, {1, 0}, 2};
  const auto ckpt = with_metadata(e.checkpoint, add_torque_runner_metadata);
  std::vector<uint8_t> model;
  Report report;
  EXPECT_FALSE(export_model({{"ckpt", ckpt}}, e.calib, options, &model, &report, &error));
  EXPECT_NE(error.find("runner.skills has 2 values"), std::string::npos) << error;
}

// A skills checkpoint and a separately trained safety scorer make one deployable.
TEST(Export, CheckpointsAreMergedIntoOneDeployable) {
  Exported pol, saf;
  std::string error;
  ASSERT_TRUE(synth_checkpoint(policy_27_3_5(), &pol.checkpoint, &pol.calib, &error)) << error;
  SynthSpec s;
  s.graph = "safety";
  s.arch = "mlp:54-32-1";
  s.calib_rows = 400;
  ASSERT_TRUE(synth_checkpoint(s, &saf.checkpoint, &saf.calib, &error)) << error;
  pol.checkpoint = with_metadata(pol.checkpoint, [](ModelWriter& w) {
    add_torque_runner_metadata(w);
    w.set_string("dodont.train.env", "cheetah");
  });
  saf.checkpoint = with_metadata(saf.checkpoint, [](ModelWriter& w) {
    w.set_f32("dodont.safety_threshold", 0.4f);
    w.set_string("dodont.train.env", "cheetah");
  });
  CalibrationSet calib = pol.calib;
  calib.graphs["safety"] = saf.calib.graphs["safety"];
  std::vector<uint8_t> model;
  Report report;
  ASSERT_TRUE(export_model({{"skills", pol.checkpoint}, {"safety", saf.checkpoint}}, calib,
                           ExportOptions{}, &model, &report, &error))
      << error;
  Loaded dep(model);
  ASSERT_EQ(dep.status, Status::kOk);
  EXPECT_NE(model_find_graph(dep.model, "policy"), kNone);
  EXPECT_NE(model_find_graph(dep.model, "safety"), kNone);
  double threshold = 0;
  ASSERT_TRUE(metadata::read_real(dep.model, "runner.safety_threshold", &threshold, &error));
  EXPECT_NEAR(threshold, 0.4, 1e-6);  // the scorer's own
  ASSERT_EQ(report.graphs.size(), 2u);
  EXPECT_NEAR(report.graphs[1].threshold, 0.4, 1e-6);
  std::vector<std::string> crcs;
  ASSERT_TRUE(metadata::read_strings(dep.model, "dodont.source_checkpoint_crc32c", &crcs, &error));
  EXPECT_EQ(crcs.size(), 2u);

  ExportOptions user;
  user.safety_threshold = 0.7;
  ASSERT_TRUE(export_model({{"skills", pol.checkpoint}, {"safety", saf.checkpoint}}, calib, user,
                           &model, &report, &error));
  EXPECT_NEAR(report.graphs[1].threshold, 0.7, 1e-6);

  // the same graph twice
  EXPECT_FALSE(export_model({{"a", pol.checkpoint}, {"b", pol.checkpoint}}, calib, ExportOptions{},
                            &model, &report, &error));
  EXPECT_NE(error.find("b: graph 'policy' is also in a"), std::string::npos) << error;
  // trained on different robots
  const auto other = with_metadata(
      saf.checkpoint, [](ModelWriter& w) { w.set_string("dodont.train.env", "point"); });
  EXPECT_FALSE(export_model({{"skills", pol.checkpoint}, {"safety", other}}, calib, ExportOptions{},
                            &model, &report, &error));
  EXPECT_NE(error.find("disagree on dodont.train.env"), std::string::npos) << error;
  // a scorer over another observation
  EXPECT_FALSE(export_model({{"skills", with_metadata(pol.checkpoint, add_torque_runner_metadata)},
                             {"safety", with_metadata(saf.checkpoint,
                                                      [](ModelWriter& w) {
                                                        w.set_string("dodont.train.env", "cheetah");
                                                        w.set_array_string("runner.observation",
                                                                           names("q:k", 27));
                                                      })}},
                            calib, ExportOptions{}, &model, &report, &error));
  EXPECT_NE(error.find("disagree on runner.observation"), std::string::npos) << error;
}

// A trainer's calibration rows run oldest to newest and the states a learned policy reaches grow
// with time: the held-out rows must come from the whole recording, not from its tail, or the
// newest states fall outside the calibrated ranges.
TEST(Export, HeldOutRowsSpanTheRecording) {
  SynthSpec spec;
  spec.arch = "mlp:12-32-3";
  spec.calib_rows = 400;
  Exported e;
  std::string error;
  ASSERT_TRUE(synth_checkpoint(spec, &e.checkpoint, &e.calib, &error)) << error;
  auto& rows = e.calib.graphs["policy"];
  for (size_t r = 0; r < rows.size(); ++r) {  // |x| grows steadily, sign alternating
    const double grow = std::exp(2.5 * static_cast<double>(r) / static_cast<double>(rows.size()));
    for (double& x : rows[r][0]) x = (r % 2 ? 0.5 : -0.5) * grow;
  }
  ASSERT_TRUE(
      export_model({{"ckpt", e.checkpoint}}, e.calib, ExportOptions{}, &e.model, &e.report, &error))
      << error;
  EXPECT_EQ(e.report.graphs[0].held_out_rows, 80u);
  // the calibrated ranges cover the newest (largest) states too
  Loaded dep(e.model);
  ASSERT_EQ(dep.status, Status::kOk);
  std::vector<double> scale;
  ASSERT_TRUE(metadata::read_numbers(dep.model, "policy.input0.scale", &scale, &error));
  for (size_t k = 0; k < scale.size(); ++k) {
    double most = 0;
    for (const auto& row : rows) most = std::max(most, std::fabs(row[0][k]));
    EXPECT_GE(scale[k] * 32767, most) << "input element " << k;
  }
}

}  // namespace
}  // namespace dodont::exporter

namespace dodont::exporter {
namespace {

// A policy whose first layer has, in every row, one weight far larger than the rest (as after a
// normaliser folded into a layer): int8 per-row scales leave the small weights a level or two, so
// 16x8 misses a 1 % budget; int16 weights give them ~250 times more. Exactly that layer must be
// promoted, and the export must then meet the budget, measured independently of the report.
TEST(Export, PromotesExactlyTheLayerThatNeeds16x16) {
  SynthSpec spec;
  spec.arch = "mlp:30-64-64-5";
  spec.skill_dim = 3;
  spec.calib_rows = 400;
  spec.seed = 4;
  Exported base;
  std::string error;
  ASSERT_TRUE(synth_checkpoint(spec, &base.checkpoint, &base.calib, &error)) << error;
  Exported e;
  e.calib = base.calib;
  e.checkpoint = with_metadata(
      base.checkpoint, [](ModelWriter&) {},
      [](const std::string& name, std::vector<float>& w) {
        if (name != "policy/fc0.weight") return;
        for (size_t r = 0; r < w.size() / 30; ++r) w[r * 30 + r % 27] *= kFirstLayerPeak;
      });
  ExportOptions options;
  options.max_action_error = 0.01;
  ASSERT_TRUE(export_model({{"ckpt", e.checkpoint}}, e.calib, options, &e.model, &e.report, &error))
      << error;
  ASSERT_EQ(e.report.graphs.size(), 1u);
  const GraphReport& g = e.report.graphs[0];
  EXPECT_GT(g.action_error_all_16x8, 0.01) << e.report.to_table();
  ASSERT_EQ(g.precision.size(), 3u);
  EXPECT_EQ(g.precision[0].layer, "policy/fc0");
  EXPECT_EQ(g.precision[0].precision, "16x16") << e.report.to_table();
  EXPECT_EQ(g.precision[0].reason, "promoted");
  EXPECT_NEAR(g.precision[0].error_before, g.action_error_all_16x8, 1e-12);
  EXPECT_LE(g.precision[0].error_after, 0.01);
  EXPECT_EQ(g.precision[1].precision, "16x8") << e.report.to_table();
  EXPECT_EQ(g.precision[2].precision, "16x8") << e.report.to_table();
  EXPECT_TRUE(g.pass);
  EXPECT_EQ(g.mode, "16x8+16x16");
  // the file: fc0's weights are s16, the other (16x8) layers s8_blocked, and it says 1.2
  Loaded dep(e.model);
  ASSERT_EQ(dep.status, Status::kOk);
  EXPECT_EQ(dep.model.version_minor, 2);
  EXPECT_EQ(model_tensor(dep.model, model_find_tensor(dep.model, "policy/fc0.weight")).dtype,
            static_cast<uint32_t>(DType::kS16));
  EXPECT_EQ(model_tensor(dep.model, model_find_tensor(dep.model, "policy/fc1.weight")).dtype,
            static_cast<uint32_t>(DType::kS8Blocked));
  // independently of the report: within 1 % of the action range [-1, 1] on the calibration rows
  // (the budget is checked on the held-out ones; allow the others a little more)
  EXPECT_LE(max_output_error(e, "policy"), 0.015 * 2.0);
  EXPECT_NE(e.report.to_table().find("policy/fc0               16x16"), std::string::npos)
      << e.report.to_table();
  EXPECT_NE(e.report.to_json().find("\"action_error_before\""), std::string::npos);

  // forcing: the user's precision stands, and the search works around it
  options.precision["policy/fc0"] = "16x8";
  Report forced;
  std::vector<uint8_t> model;
  ASSERT_TRUE(export_model({{"ckpt", e.checkpoint}}, e.calib, options, &model, &forced, &error));
  EXPECT_EQ(forced.graphs[0].precision[0].precision, "16x8");
  EXPECT_EQ(forced.graphs[0].precision[0].reason, "forced");
  options.precision = {{"policy/fc9", "16x16"}};
  EXPECT_FALSE(export_model({{"ckpt", e.checkpoint}}, e.calib, options, &model, &forced, &error));
  EXPECT_NE(error.find("policy/fc9"), std::string::npos) << error;
}

// Held-out states beyond the calibrated range clip at the default headroom whatever the weights;
// the search then tries larger headrooms and keeps the first that meets the budget.
TEST(Export, TriesALargerHeadroomWhenHeldOutStatesClip) {
  SynthSpec spec = policy_27_3_5();
  spec.calib_rows = 400;
  Exported e;
  std::string error;
  ASSERT_TRUE(synth_checkpoint(spec, &e.checkpoint, &e.calib, &error)) << error;
  InputRows& rows = e.calib.graphs.at("policy");
  for (size_t r = 4; r < rows.size(); r += 5) {  // the held-out rows: observations 3 times larger
    for (double& x : rows[r][0]) x *= 3.0;
  }
  ExportOptions options;
  options.max_action_error = 0.01;
  ASSERT_TRUE(export_model({{"ckpt", e.checkpoint}}, e.calib, options, &e.model, &e.report, &error))
      << error;
  const GraphReport& g = e.report.graphs[0];
  // 1.5 and 2 clip the held-out observations (3 times the calibrated range), 3 does not
  ASSERT_EQ(g.headroom_tried.size(), 3u) << e.report.to_table();
  EXPECT_EQ(g.headroom_tried[0].first, 1.5);
  EXPECT_EQ(g.headroom_tried[1].first, 2.0);
  EXPECT_GT(g.headroom_tried[0].second, 0.01);
  EXPECT_GT(g.headroom_tried[1].second, 0.01);
  EXPECT_EQ(g.headroom, 3.0);
  EXPECT_LE(g.headroom_tried[2].second, 0.01);
  EXPECT_TRUE(g.pass) << e.report.to_table();
  EXPECT_NE(e.report.to_table().find("activation headroom 3"), std::string::npos);
  EXPECT_NE(e.report.to_json().find("\"headroom_tried\""), std::string::npos);
}

// A graph input read only by a diagonal layer (the trainer's observation normaliser) gets one scale
// per element, from that element's calibrated magnitude; other inputs keep one scale.
TEST(Export, InputOfADiagonalLayerHasOneScalePerElement) {
  SynthSpec spec;
  spec.arch = "mlp:30-30-16-5";
  spec.skill_dim = 3;
  spec.calib_rows = 200;
  Exported base;
  std::string error;
  ASSERT_TRUE(synth_checkpoint(spec, &base.checkpoint, &base.calib, &error)) << error;
  const auto input_scales = [](const Exported& e) {
    Loaded dep(e.model);
    std::vector<double> v;
    std::string err;
    EXPECT_TRUE(metadata::read_numbers(dep.model, "policy.input0.scale", &v, &err)) << err;
    return v;
  };
  const Exported plain = [&] {
    Exported e = base;
    EXPECT_TRUE(export_model({{"ckpt", e.checkpoint}}, e.calib, {}, &e.model, &e.report, &error));
    return e;
  }();
  // synth makes the policy's input concat(obs, z); its concat reads the graph inputs
  const std::vector<double> one = input_scales(plain);
  ASSERT_EQ(one.size(), 27u);
  EXPECT_EQ(*std::min_element(one.begin(), one.end()), *std::max_element(one.begin(), one.end()));
  // the same network behind a diagonal layer on one 30-element input (no concat)
  ModelWriter w;
  const uint32_t g = w.add_graph("policy", true);
  const uint32_t x = w.add_value(g, DType::kF32, {1, 1, 30});
  const uint32_t y = w.add_value(g, DType::kF32, {1, 1, 30});
  const uint32_t h = w.add_value(g, DType::kF32, {1, 1, 5});
  const uint32_t a = w.add_value(g, DType::kF32, {1, 1, 5});
  std::vector<float> diag(900, 0.0f), zero(30, 0.0f), wo(150), bo(5, 0.0f);
  for (int i = 0; i < 30; ++i)
    diag[static_cast<size_t>(i) * 31] = 1.0f / (0.1f + 0.3f * static_cast<float>(i));
  for (size_t i = 0; i < wo.size(); ++i) wo[i] = 0.05f * static_cast<float>(i % 7) - 0.15f;
  OpSpec n{OpType::kFullyConnected, {x}, y};
  n.tensors[kSlotWeights] = w.add_tensor("policy/fc0.weight", DType::kF32, {30, 30}, diag.data());
  n.tensors[kSlotBias] = w.add_tensor("policy/fc0.bias", DType::kF32, {30}, zero.data());
  w.add_op(g, n);
  OpSpec o{OpType::kFullyConnected, {y}, h};
  o.tensors[kSlotWeights] = w.add_tensor("policy/fc1.weight", DType::kF32, {5, 30}, wo.data());
  o.tensors[kSlotBias] = w.add_tensor("policy/fc1.bias", DType::kF32, {5}, bo.data());
  w.add_op(g, o);
  w.add_op(g, OpSpec{OpType::kTanh, {h}, a});
  w.set_graph_io(g, {x}, {a});
  w.set_string("dodont.kind", "checkpoint");
  Exported e;
  ASSERT_TRUE(w.finish(&e.checkpoint, &error)) << error;
  InputRows rows;
  for (int r = 0; r < 200; ++r) {
    std::vector<double> row(30);
    for (int i = 0; i < 30; ++i) row[i] = (0.1 + 0.3 * i) * std::sin(0.7 * r + i);
    rows.push_back({row});
  }
  e.calib.graphs["policy"] = rows;
  ASSERT_TRUE(export_model({{"ckpt", e.checkpoint}}, e.calib, {}, &e.model, &e.report, &error))
      << error;
  const std::vector<double> per = input_scales(e);
  ASSERT_EQ(per.size(), 30u);
  EXPECT_GT(per[29] / per[0], 30.0);  // element magnitudes 0.1 ... 8.8
  EXPECT_TRUE(e.report.pass) << e.report.to_table();
  EXPECT_LT(max_output_error(e, "policy"), 0.001);
}

// The normaliser's output feeding a 16x16 layer: one scale per element, which that layer folds into
// its 16-bit weight columns. A trained cheetah's normaliser puts the torso's x (after long runs)
// at ~80 next to joint angles of ~1; one common output scale gave those steps of 0.005 and
// limited trained policies to ~1.8 % action error with every layer at 16x16.
TEST(Export, NormaliserFeedingA16x16LayerHasOneOutputScalePerElement) {
  ModelWriter w;
  const uint32_t g = w.add_graph("policy", true);
  const uint32_t x = w.add_value(g, DType::kF32, {1, 1, 30});
  const uint32_t y = w.add_value(g, DType::kF32, {1, 1, 30});
  const uint32_t h = w.add_value(g, DType::kF32, {1, 1, 16});
  const uint32_t t = w.add_value(g, DType::kF32, {1, 1, 16});
  const uint32_t o = w.add_value(g, DType::kF32, {1, 1, 4});
  const uint32_t a = w.add_value(g, DType::kF32, {1, 1, 4});
  std::vector<float> diag(900, 0.0f), zero(30, 0.0f), w1(16 * 30), b1(16, 0.0f), w2(4 * 16),
      b2(4, 0.0f);
  for (int i = 0; i < 30; ++i) diag[static_cast<size_t>(i) * 31] = 1.0f;
  for (size_t i = 0; i < w1.size(); ++i) {
    // the large element weighs little, the small ones a lot (as a position next to joint angles)
    w1[i] = (i % 30 == 0 ? 0.002f : 0.25f) * (static_cast<float>((i * 7) % 11) - 5.0f) / 5.0f;
  }
  for (size_t i = 0; i < w2.size(); ++i) w2[i] = 0.1f * static_cast<float>(i % 5) - 0.2f;
  const auto fc = [&](uint32_t in, uint32_t out, const char* name, std::vector<uint32_t> dims,
                      const std::vector<float>& wt, const std::vector<float>& b) {
    OpSpec op{OpType::kFullyConnected, {in}, out};
    op.tensors[kSlotWeights] =
        w.add_tensor(std::string(name) + ".weight", DType::kF32, dims, wt.data());
    op.tensors[kSlotBias] =
        w.add_tensor(std::string(name) + ".bias", DType::kF32, {dims[0]}, b.data());
    w.add_op(g, op);
  };
  fc(x, y, "policy/fc0", {30, 30}, diag, zero);
  fc(y, h, "policy/fc1", {16, 30}, w1, b1);
  w.add_op(g, OpSpec{OpType::kTanh, {h}, t});
  fc(t, o, "policy/fc2", {4, 16}, w2, b2);
  w.add_op(g, OpSpec{OpType::kTanh, {o}, a});
  w.set_graph_io(g, {x}, {a});
  w.set_string("dodont.kind", "checkpoint");
  Exported e;
  std::string error;
  ASSERT_TRUE(w.finish(&e.checkpoint, &error)) << error;
  InputRows rows;
  for (int r = 0; r < 300; ++r) {
    std::vector<double> row(30);
    for (int i = 0; i < 30; ++i) row[i] = (i == 0 ? 80.0 : 0.5) * std::sin(0.37 * r + 1.3 * i);
    rows.push_back({row});
  }
  e.calib.graphs["policy"] = rows;
  ExportOptions options;
  options.precision = {{"policy/fc1", "16x16"}, {"policy/fc2", "16x16"}};
  ASSERT_TRUE(export_model({{"ckpt", e.checkpoint}}, e.calib, options, &e.model, &e.report, &error))
      << error;
  EXPECT_TRUE(e.report.pass) << e.report.to_table();
  // measured 3.3e-5; with one common scale for the normaliser's output 1.3e-3
  EXPECT_LT(max_output_error(e, "policy"), 2e-4) << e.report.to_table();
}

// Pre-activations far beyond tanh's saturation: the range stops at +-6, so the s16 table's
// segments stay narrow (without that, +-1.5 x 120 over 512 segments leaves an interpolation error
// of ~0.05 in tanh's output); the report compares that layer with the float value clamped to +-6.
TEST(Export, TanhInputRangeStopsAtSaturation) {
  SynthSpec spec;
  spec.arch = "mlp:12-32-4";
  spec.calib_rows = 200;
  Exported base;
  std::string error;
  ASSERT_TRUE(synth_checkpoint(spec, &base.checkpoint, &base.calib, &error)) << error;
  Exported e;
  e.calib = base.calib;
  e.checkpoint = with_metadata(
      base.checkpoint, [](ModelWriter&) {},
      [](const std::string& name, std::vector<float>& w) {
        if (name == "policy/fc0.weight") {
          for (float& x : w) x *= 40.0f;
        }
      });
  ASSERT_TRUE(export_model({{"ckpt", e.checkpoint}}, e.calib, {}, &e.model, &e.report, &error))
      << error;
  const GraphReport& g = e.report.graphs[0];
  ASSERT_GE(g.layers.size(), 2u);
  EXPECT_EQ(g.layers[0].layer, "op0 fully_connected");
  EXPECT_GT(g.layers[0].float_abs_max, 30.0) << e.report.to_table();
  EXPECT_LT(g.layers[0].max_abs_error, 0.05) << e.report.to_table();  // against clamp(x, +-6)
  // tanh is 1-Lipschitz: its error is its input's plus the table's, which stays small
  EXPECT_EQ(g.layers[1].layer, "op1 tanh");
  EXPECT_LT(g.layers[1].max_abs_error, g.layers[0].max_abs_error + 1e-3) << e.report.to_table();
}

// Without a need, nothing is promoted.
TEST(Export, AllLayersStay16x8WithinTheBudget) {
  SynthSpec spec = policy_27_3_5();
  const Exported e = synth_and_export(spec);
  const GraphReport& g = e.report.graphs[0];
  ASSERT_TRUE(g.pass);
  for (const LayerPrecision& p : g.precision) {
    EXPECT_EQ(p.precision, "16x8") << p.layer;
    EXPECT_EQ(p.reason, "not needed") << p.layer;
  }
  EXPECT_EQ(g.mode, "16x8");
  // every fully connected layer of 16 outputs or more is written s8_blocked (so the file says
  // 1.2), the narrower action layer row-major
  Loaded dep(e.model);
  EXPECT_EQ(dep.model.version_minor, 2);
  int blocked = 0, row_major = 0;
  for (uint32_t t = 0; t < dep.model.tensor_count; ++t) {
    const TensorView v = model_tensor(dep.model, t);
    if (std::string(v.name).find(".weight") == std::string::npos) continue;
    const bool wide = v.dims[0] >= 16;
    EXPECT_EQ(v.dtype, static_cast<uint32_t>(wide ? DType::kS8Blocked : DType::kS8)) << v.name;
    ++(wide ? blocked : row_major);
  }
  EXPECT_GT(blocked, 0);
  EXPECT_GT(row_major, 0);
}

}  // namespace
}  // namespace dodont::exporter
