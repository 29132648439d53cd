// ONNX import against PyTorch itself: tests/tools/onnx_models.py exports models with
// torch.onnx.export and saves PyTorch's outputs; the imported float graph must compute the same
// numbers (NCHW -> HWC permutations included), the quantised deployable must pass its report, and
// what the import cannot take is one error naming the node or input.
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
#include "export/onnx_import.h"

namespace dodont::exporter {
namespace {

std::string g_dir;  // the generated models

class OnnxImport : public ::testing::Test {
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

TEST_F(OnnxImport, PolicyWithTwoInputsMatchesPyTorch) {
  const Imported m = import(path("policy.onnx"), "policy", {path("obs.npy"), path("z.npy")});
  ASSERT_EQ(m.inputs.dims.size(), 2u);  // obs, z; the symbolic batch is dropped
  EXPECT_EQ(m.inputs.dims[0][2], 17u);
  EXPECT_EQ(m.inputs.dims[1][2], 2u);
  EXPECT_LT(max_float_error(m, "policy", path("policy_out.npy")), 1e-5);
  const Report r = quantize(m, "policy.onnx");
  EXPECT_TRUE(r.pass) << r.to_table();
  EXPECT_EQ(r.graphs[0].check, "action");
}

TEST_F(OnnxImport, ConvScorerOnNchwFramesMatchesPyTorch) {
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

TEST_F(OnnxImport, OneDimensionalMatMulAddAndEluMatchPyTorch) {
  const Imported m = import(path("vector.onnx"), "phi", {path("x.npy")});  // float64 rows
  EXPECT_LT(max_float_error(m, "phi", path("vector_out.npy")), 1e-5);
  EXPECT_TRUE(quantize(m, "vector.onnx").pass);
}

TEST_F(OnnxImport, NormaliserOfConstantsBecomesOneDiagonalLayer) {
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

TEST_F(OnnxImport, WhatItCannotTakeIsOneLineNamingIt) {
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

}  // namespace
}  // namespace dodont::exporter
