// ONNX in and out against PyTorch itself. In: tests/tools/onnx_models.py exports models with
// torch.onnx.export and saves PyTorch's outputs; the imported float graph must compute the same
// numbers (NCHW -> HWC permutations included), the quantised deployable must pass its report, and
// what the import cannot take is one error naming the node or input. Out: what `dodont-export
// onnx` writes passes onnx's full check, PyTorch evaluating it (tests/tools/onnx_eval.py) gets the
// checkpoint's float outputs, and importing it back gives the same graph.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "export/export.h"
#include "export/float_graph.h"
#include "export/onnx_export.h"
#include "export/onnx_import.h"
#include "export/synth.h"

namespace dodont::exporter {
namespace {

std::string g_dir;  // the generated models

class Onnx : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const char* src = std::getenv("DODONT_SOURCE_DIR");
    ASSERT_NE(src, nullptr) << "DODONT_SOURCE_DIR is not set";
    g_dir = ::testing::TempDir() + "onnx_models";
    const std::string cmd = "/usr/bin/python3 " + std::string(src) +
                            "/tests/tools/onnx_models.py " + g_dir + " > " + g_dir + ".log 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << "onnx_models.py failed, see " << g_dir << ".log";
  }
  static std::string path(const std::string& name) { return g_dir + "/" + name; }
};

struct Imported {
  std::vector<uint8_t> bytes;
  OnnxInputs inputs;
  CalibrationSet calib;
};

Imported import(const std::string& model, const std::string& graph,
                const std::vector<std::string>& npys) {
  Imported m;
  std::string error;
  EXPECT_TRUE(import_onnx(model, graph, &m.bytes, &m.inputs, &error)) << error;
  for (size_t i = 0; i < npys.size(); ++i) {
    EXPECT_TRUE(read_npy_rows(npys[i], graph, static_cast<uint32_t>(i), m.inputs, &m.calib, &error))
        << error;
  }
  return m;
}

// PyTorch's outputs (rows x n) as rows of one vector each.
std::vector<std::vector<double>> torch_outputs(const std::string& npy, uint32_t n) {
  OnnxInputs shape;
  shape.dims = {{1, 1, n}};
  shape.image = {false};
  CalibrationSet set;
  std::string error;
  EXPECT_TRUE(read_npy_rows(npy, "out", 0, shape, &set, &error)) << error;
  std::vector<std::vector<double>> rows;
  for (auto& r : set.graphs["out"]) rows.push_back(r[0]);
  return rows;
}

// Largest |ours - PyTorch| of the imported float graph over every calibration row.
double max_float_error(const Imported& m, const std::string& graph, const std::string& out_npy) {
  std::vector<uint64_t> words(m.bytes.size() / 8 + 1);
  std::memcpy(words.data(), m.bytes.data(), m.bytes.size());
  Model model{};
  Error err;
  EXPECT_EQ(
      model_load(reinterpret_cast<const uint8_t*>(words.data()), m.bytes.size(), &model, &err),
      Status::kOk)
      << err.message;
  FloatGraph fg;
  std::string error;
  EXPECT_TRUE(fg.init(model, model_find_graph(model, graph.c_str()), &error)) << error;
  const uint32_t out = fg.graph().outputs[0] - fg.graph().first_value;
  const InputRows& rows = m.calib.graphs.at(graph);
  fg.run(rows[0]);
  const auto want = torch_outputs(out_npy, static_cast<uint32_t>(fg.value(out).size()));
  EXPECT_EQ(want.size(), rows.size());
  double worst = 0;
  for (size_t r = 0; r < rows.size() && r < want.size(); ++r) {
    fg.run(rows[r]);
    for (size_t e = 0; e < want[r].size(); ++e) {
      worst = std::max(worst, std::fabs(fg.value(out)[e] - want[r][e]));
    }
  }
  return worst;
}

Report quantize(const Imported& m, const std::string& name) {
  std::vector<uint8_t> model;
  Report report;
  std::string error;
  EXPECT_TRUE(export_model({{name, m.bytes}}, m.calib, ExportOptions{}, &model, &report, &error))
      << error;
  return report;
}

TEST_F(Onnx, PolicyWithTwoInputsMatchesPyTorch) {
  const Imported m = import(path("policy.onnx"), "policy", {path("obs.npy"), path("z.npy")});
  ASSERT_EQ(m.inputs.dims.size(), 2u);  // obs, z; the symbolic batch is dropped
  EXPECT_EQ(m.inputs.dims[0][2], 17u);
  EXPECT_EQ(m.inputs.dims[1][2], 2u);
  EXPECT_LT(max_float_error(m, "policy", path("policy_out.npy")), 1e-5);
  const Report r = quantize(m, "policy.onnx");
  EXPECT_TRUE(r.pass) << r.to_table();
  EXPECT_EQ(r.graphs[0].check, "action");
}

TEST_F(Onnx, ConvScorerOnNchwFramesMatchesPyTorch) {
  const Imported m = import(path("scorer.onnx"), "instruction", {path("frames.npy")});
  ASSERT_EQ(m.inputs.dims.size(), 1u);
  EXPECT_TRUE(m.inputs.image[0]);
  EXPECT_EQ(m.inputs.dims[0], (std::array<uint32_t, 3>{32, 32, 6}));  // H, W, C
  // padded stride-2 conv, OIHW -> HWC weights, and the flatten's column permutation
  EXPECT_LT(max_float_error(m, "instruction", path("scorer_out.npy")), 1e-5);
  const Report r = quantize(m, "scorer.onnx");
  EXPECT_TRUE(r.pass) << r.to_table();
  EXPECT_EQ(r.graphs[0].mode, "8x8");
}

TEST_F(Onnx, OneDimensionalMatMulAddAndEluMatchPyTorch) {
  const Imported m = import(path("vector.onnx"), "phi", {path("x.npy")});  // float64 rows
  EXPECT_LT(max_float_error(m, "phi", path("vector_out.npy")), 1e-5);
  EXPECT_TRUE(quantize(m, "vector.onnx").pass);
}

TEST_F(Onnx, NormaliserOfConstantsBecomesOneDiagonalLayer) {
  const Imported m = import(path("cheetah.onnx"), "policy", {path("obs_z.npy")});
  EXPECT_LT(max_float_error(m, "policy", path("cheetah_out.npy")), 1e-5);
  // (x - mean) / std is one diagonal fully connected layer before the three of the MLP
  std::vector<uint64_t> words(m.bytes.size() / 8 + 1);
  std::memcpy(words.data(), m.bytes.data(), m.bytes.size());
  Model model{};
  Error err;
  ASSERT_EQ(
      model_load(reinterpret_cast<const uint8_t*>(words.data()), m.bytes.size(), &model, &err),
      Status::kOk);
  EXPECT_NE(model_find_tensor(model, "policy/fc3.weight"), format::kNone);
  EXPECT_EQ(model_find_tensor(model, "policy/fc4.weight"), format::kNone);
  const Report r = quantize(m, "cheetah.onnx");
  EXPECT_TRUE(r.pass) << r.to_table();
}

TEST_F(Onnx, WhatItCannotTakeIsOneLineNamingIt) {
  std::vector<uint8_t> bytes;
  OnnxInputs inputs;
  std::string error;
  const auto refused = [&](const std::string& file, const std::string& graph) {
    error.clear();
    EXPECT_FALSE(import_onnx(path(file), graph, &bytes, &inputs, &error)) << file;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
    return error;
  };
  EXPECT_NE(refused("softplus.onnx", "phi").find("node '/1/Softplus' (Softplus): unsupported op"),
            std::string::npos)
      << error;
  EXPECT_NE(refused("dynamic.onnx", "phi").find("input 'x': dimension 1 is symbolic ('width')"),
            std::string::npos)
      << error;
  EXPECT_NE(refused("elu_alpha.onnx", "phi").find("(Elu): alpha 0.5"), std::string::npos) << error;
  EXPECT_NE(refused("policy.onnx", "critic").find("--graph must be one of"), std::string::npos);
  EXPECT_NE(refused("missing.onnx", "phi").find("cannot read"), std::string::npos);
  EXPECT_NE(refused("obs.npy", "phi").find("not an ONNX model"), std::string::npos) << error;

  // .npy rows that do not fit the graph's input, or a file cut short
  ASSERT_TRUE(import_onnx(path("policy.onnx"), "policy", &bytes, &inputs, &error)) << error;
  CalibrationSet set;
  EXPECT_FALSE(read_npy_rows(path("z.npy"), "policy", 0, inputs, &set, &error));
  EXPECT_NE(error.find("2 values per row, graph input 0 takes 17"), std::string::npos) << error;
  std::ifstream in(path("obs.npy"), std::ios::binary);
  std::string whole((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(path("cut.npy"), std::ios::binary) << whole.substr(0, whole.size() - 5);
  set = {};
  EXPECT_FALSE(read_npy_rows(path("cut.npy"), "policy", 0, inputs, &set, &error));
  EXPECT_NE(error.find("the shape needs"), std::string::npos) << error;
  std::ofstream(path("text.npy")) << "rows,of,text\n";
  EXPECT_FALSE(read_npy_rows(path("text.npy"), "policy", 0, inputs, &set, &error));
  EXPECT_NE(error.find("not a .npy file"), std::string::npos) << error;
}

// Rows as a float32 .npy of shape (rows, n), or (rows, C, H, W) for an HWC image input.
void write_npy(const std::string& file, const std::vector<std::vector<double>>& rows,
               const std::array<uint32_t, 3>& hwc, bool image) {
  std::string shape = "(" + std::to_string(rows.size()) + ", ";
  shape += image ? std::to_string(hwc[2]) + ", " + std::to_string(hwc[0]) + ", " +
                       std::to_string(hwc[1]) + ")"
                 : std::to_string(uint64_t{hwc[0]} * hwc[1] * hwc[2]) + ")";
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape + ", }";
  header.append(64 - (10 + header.size() + 1) % 64, ' ').append("\n");
  std::ofstream f(file, std::ios::binary);
  f.write("\x93NUMPY\x01\x00", 8);
  const uint16_t n = static_cast<uint16_t>(header.size());
  f.write(reinterpret_cast<const char*>(&n), 2);
  f << header;
  const uint64_t hw = uint64_t{hwc[0]} * hwc[1];
  for (const auto& r : rows) {
    for (uint64_t e = 0; e < r.size(); ++e) {
      // NCHW element (c, h, w) is HWC element (h, w, c)
      const float v = static_cast<float>(image ? r[(e % hw) * hwc[2] + e / hw] : r[e]);
      f.write(reinterpret_cast<const char*>(&v), 4);
    }
  }
}

// The float outputs of graph `graph` of a checkpoint on rows (each input's elements).
std::vector<std::vector<double>> float_outputs(const std::vector<uint8_t>& bytes,
                                               const std::string& graph, const InputRows& rows) {
  std::vector<uint64_t> words(bytes.size() / 8 + 1);
  std::memcpy(words.data(), bytes.data(), bytes.size());
  Model model{};
  Error err;
  EXPECT_EQ(model_load(reinterpret_cast<const uint8_t*>(words.data()), bytes.size(), &model, &err),
            Status::kOk);
  FloatGraph fg;
  std::string error;
  EXPECT_TRUE(fg.init(model, model_find_graph(model, graph.c_str()), &error)) << error;
  const uint32_t out = fg.graph().outputs[0] - fg.graph().first_value;
  std::vector<std::vector<double>> y;
  for (const auto& r : rows) {
    fg.run(r);
    y.push_back(fg.value(out));
  }
  return y;
}

double max_diff(const std::vector<std::vector<double>>& a,
                const std::vector<std::vector<double>>& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0;
  for (size_t r = 0; r < a.size() && r < b.size(); ++r) {
    EXPECT_EQ(a[r].size(), b[r].size());
    for (size_t e = 0; e < a[r].size() && e < b[r].size(); ++e)
      worst = std::max(worst, std::fabs(a[r][e] - b[r][e]));
  }
  return worst;
}

// ONNX out of a checkpoint: PyTorch on it agrees with the checkpoint's float graph, and the
// import of it computes the same graph again.
void check_onnx_out(const std::vector<uint8_t>& ckpt, const std::string& graph,
                    const InputRows& rows, const std::string& stem) {
  std::vector<uint64_t> words(ckpt.size() / 8 + 1);
  std::memcpy(words.data(), ckpt.data(), ckpt.size());
  Model model{};
  Error err;
  ASSERT_EQ(model_load(reinterpret_cast<const uint8_t*>(words.data()), ckpt.size(), &model, &err),
            Status::kOk);
  const std::string onnx_path = g_dir + "/" + stem + ".onnx";
  std::string error;
  ASSERT_TRUE(export_onnx(model, graph, onnx_path, &error)) << error;
  const GraphView gv = model_graph(model, model_find_graph(model, graph.c_str()));
  std::string cmd = "/usr/bin/python3 " + std::string(std::getenv("DODONT_SOURCE_DIR")) +
                    "/tests/tools/onnx_eval.py " + onnx_path + " " + g_dir + "/" + stem +
                    "_torch.npy";
  for (uint32_t k = 0; k < gv.input_count; ++k) {
    const ValueView v = model_value(model, gv.inputs[k]);
    InputRows one;
    std::vector<std::vector<double>> in_k;
    for (const auto& r : rows) in_k.push_back(r[k]);
    const std::string npy = g_dir + "/" + stem + "_in" + std::to_string(k) + ".npy";
    write_npy(npy, in_k, {v.dims[0], v.dims[1], v.dims[2]}, uint64_t{v.dims[0]} * v.dims[1] > 1);
    cmd += " " + npy;
  }
  cmd += " > " + g_dir + "/" + stem + "_eval.log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0)
      << "onnx_eval.py failed: " << g_dir << "/" << stem << "_eval.log";
  const std::vector<std::vector<double>> ours = float_outputs(ckpt, graph, rows);
  EXPECT_LT(max_diff(torch_outputs(g_dir + "/" + stem + "_torch.npy",
                                   static_cast<uint32_t>(ours[0].size())),
                     ours),
            1e-5)
      << stem;
  std::vector<uint8_t> back;
  OnnxInputs inputs;
  ASSERT_TRUE(import_onnx(onnx_path, graph, &back, &inputs, &error)) << error;
  EXPECT_LT(max_diff(float_outputs(back, graph, rows), ours), 1e-9) << stem;
}

TEST_F(Onnx, OnnxOutOfSynthCheckpointsRunsInPyTorch) {
  for (const auto& [graph, arch, skill] : {std::tuple{"instruction", "cnn:24x24x6:8-16:32-1", 0u},
                                           std::tuple{"policy", "mlp:20-32-32-6", 2u}}) {
    SynthSpec spec;
    spec.graph = graph;
    spec.arch = arch;
    spec.skill_dim = skill;
    spec.calib_rows = 8;
    std::vector<uint8_t> ckpt;
    CalibrationSet calib;
    std::string error;
    ASSERT_TRUE(synth_checkpoint(spec, &ckpt, &calib, &error)) << error;
    check_onnx_out(ckpt, graph, calib.graphs[graph], std::string("synth_") + graph);
  }
}

TEST_F(Onnx, OnnxOutOfAnImportedPaddedCnnRunsInPyTorch) {
  // padded convolutions and a flatten: the imported torch scorer, out again
  const Imported m = import(path("scorer.onnx"), "instruction", {path("frames.npy")});
  InputRows rows(m.calib.graphs.at("instruction").begin(),
                 m.calib.graphs.at("instruction").begin() + 8);
  check_onnx_out(m.bytes, "instruction", rows, "scorer_again");
}

}  // namespace
}  // namespace dodont::exporter
