// The exporter: quantise -> run in the runtime -> compare with a float forward pass, over random
// architectures; self-tests pass; re-exports are byte-identical; bad inputs get one clear error.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "export/export.h"
#include "export/synth.h"

namespace dodont::exporter {
namespace {

using namespace format;

struct Loaded {
  explicit Loaded(const std::vector<uint8_t>& b) : words(b.size() / 8 + 1) {
    std::memcpy(words.data(), b.data(), b.size());
    Error err;
    status = model_load(reinterpret_cast<uint8_t*>(words.data()), b.size(), &model, &err);
    arena_words.resize(model.arena_bytes / 8 + 16);
    arena = reinterpret_cast<uint8_t*>((reinterpret_cast<uintptr_t>(arena_words.data()) + 63) / 64 * 64);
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
  EXPECT_TRUE(export_model(e.checkpoint, e.calib, options, &e.model, &e.report, &error)) << error;
  return e;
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
  EXPECT_EQ(state_init(dep.model, dep.arena, dep.model.arena_bytes, KernelChoice::kAuto, &s, &err), Status::kOk);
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
      const double q = v.dtype == static_cast<uint32_t>(DType::kS16) ? static_cast<const int16_t*>(y)[k]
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
      {"policy", "mlp:24-64-64-6", 4, 0.03},     {"policy", "mlp:85-256-256-12", 2, 0.03},
      {"phi", "mlp:18-128-128-2", 0, 0.1},       {"safety", "mlp:36-64-1", 0, 0.01},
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
  uint32_t crc;
  EXPECT_TRUE(model_meta_u32(dep.model, "dodont.source_checkpoint_crc32c", &crc));
  EXPECT_EQ(crc, load_u32(e.checkpoint.data() + header::kCrc32c));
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
  // add a metadata key to the checkpoint by rebuilding it with a writer
  Loaded ck(e.checkpoint);
  ASSERT_EQ(ck.status, Status::kOk);
  ModelWriter w;
  w.set_array_string("policy.action_names", {"hip", "knee"});
  w.set_string("dodont.kind", "checkpoint");
  const GraphView g = model_graph(ck.model, 0);
  const uint32_t graph = w.add_graph("policy", true);
  std::vector<uint32_t> handle(ck.model.tensor_count);
  for (uint32_t t = 0; t < ck.model.tensor_count; ++t) {
    const TensorView tv = model_tensor(ck.model, t);
    handle[t] = w.add_tensor(tv.name, static_cast<DType>(tv.dtype), std::vector<uint32_t>(tv.dims, tv.dims + tv.rank), tv.data);
  }
  for (uint32_t v = 0; v < g.value_count; ++v) {
    const ValueView vv = model_value(ck.model, g.first_value + v);
    w.add_value(graph, DType::kF32, {vv.dims[0], vv.dims[1], vv.dims[2]});
  }
  for (uint32_t k = 0; k < g.op_count; ++k) {
    const OpView o = model_op(ck.model, g.first_op + k);
    OpSpec op{static_cast<OpType>(o.op), {}, o.output - g.first_value};
    for (uint32_t i = 0; i < o.input_count; ++i) op.inputs.push_back(o.inputs[i] - g.first_value);
    for (uint32_t s = 0; s < kOpTensorSlots; ++s) op.tensors[s] = o.tensors[s] == kNone ? kNone : handle[o.tensors[s]];
    w.add_op(graph, op);
  }
  w.set_graph_io(graph, {g.inputs[0] - g.first_value}, {g.outputs[0] - g.first_value});
  ASSERT_TRUE(w.finish(&e.checkpoint, &error)) << error;
  ASSERT_TRUE(export_model(e.checkpoint, e.calib, ExportOptions{}, &e.model, &e.report, &error)) << error;
  Loaded dep(e.model);
  ASSERT_EQ(dep.status, Status::kOk);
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
  ASSERT_TRUE(export_model(e.checkpoint, e.calib, ExportOptions{}, &model, &report, &error));
  EXPECT_FALSE(export_model(model, e.calib, ExportOptions{}, &model, &report, &error));
  EXPECT_NE(error.find("not \"checkpoint\""), std::string::npos) << error;
  // calibration for another graph
  CalibrationSet other;
  other.graphs["phi"] = e.calib.graphs["policy"];
  EXPECT_FALSE(export_model(e.checkpoint, other, ExportOptions{}, &model, &report, &error));
  EXPECT_NE(error.find("no rows for graph 'policy'"), std::string::npos) << error;
  // rows of the wrong width
  CalibrationSet narrow = e.calib;
  narrow.graphs["policy"][0][0].pop_back();
  EXPECT_FALSE(export_model(e.checkpoint, narrow, ExportOptions{}, &model, &report, &error));
  EXPECT_NE(error.find("elements"), std::string::npos) << error;
  // NaN in the data
  CalibrationSet nan = e.calib;
  nan.graphs["policy"][0][0][0] = std::nan("");
  EXPECT_FALSE(export_model(e.checkpoint, nan, ExportOptions{}, &model, &report, &error));
  EXPECT_NE(error.find("not finite"), std::string::npos) << error;
  // a corrupt checkpoint
  std::vector<uint8_t> corrupt = e.checkpoint;
  corrupt[corrupt.size() - 3] ^= 0x40;
  EXPECT_FALSE(export_model(corrupt, e.calib, ExportOptions{}, &model, &report, &error));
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

}  // namespace
}  // namespace dodont::exporter
