// The float semantics of FORMAT.md §7 are computed in two places on purpose: the trainer's
// networks (nn::read_sequential, float32 Eigen layers it trains and resumes) and the exporter's
// FloatGraph (double, every intermediate value kept, any graph shape, for calibration and the
// accuracy report). This test holds them to one function: on trained checkpoints (an MLP policy
// and phi, the distilled state scorer, the pixel instruction CNN) both give the same outputs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "checkpoint/checkpoint_io.h"
#include "export/float_graph.h"
#include "nn/checkpoint.h"
#include "nn/rng.h"

namespace dodont {
namespace {

std::string testdata(const std::string& name) {
  const char* src = std::getenv("DODONT_SOURCE_DIR");
  return std::string(src ? src : ".") + "/tests/simbus/testdata/" + name;
}

// Largest |float - double| over `rows` random inputs, relative to the outputs' largest magnitude.
double max_relative_gap(const Model& m, const std::string& graph, int rows, uint64_t seed) {
  nn::Sequential net;
  std::string error;
  EXPECT_TRUE(nn::read_sequential(m, graph, &net, &error)) << error;
  exporter::FloatGraph fg;
  EXPECT_TRUE(fg.init(m, model_find_graph(m, graph.c_str()), &error)) << error;
  const GraphView g = model_graph(m, model_find_graph(m, graph.c_str()));
  EXPECT_EQ(g.input_count, 1u) << graph;
  const uint64_t in_n = model_value(m, g.inputs[0]).elements;
  const uint64_t out_n = model_value(m, g.outputs[0]).elements;
  nn::Rng rng(seed);
  double gap = 0, scale = 0;
  for (int r = 0; r < rows; ++r) {
    std::vector<std::vector<double>> in(1, std::vector<double>(in_n));
    nn::Matrix x(static_cast<Eigen::Index>(in_n), 1);
    for (uint64_t k = 0; k < in_n; ++k) {
      const float v = rng.uniform(-2.0f, 2.0f);
      in[0][k] = v;
      x(static_cast<Eigen::Index>(k), 0) = v;
    }
    const nn::ConstView y = net.forward(x);
    fg.run(in);
    const std::vector<double>& want = fg.value(g.outputs[0] - g.first_value);
    EXPECT_EQ(static_cast<uint64_t>(y.rows()), out_n);
    for (uint64_t k = 0; k < out_n; ++k) {
      gap = std::max(gap, std::fabs(y(static_cast<Eigen::Index>(k), 0) - want[k]));
      scale = std::max(scale, std::fabs(want[k]));
    }
  }
  return gap / std::max(scale, 1e-6);
}

TEST(FloatSemantics, TrainerNetworksAndExporterGraphsAgree) {
  struct Case {
    const char* file;
    const char* graph;
  };
  for (const Case& c :
       {Case{"cheetah_dodont_w256.dodont", "policy"}, Case{"cheetah_dodont_w256.dodont", "phi"},
        Case{"cheetah_scorer.dodont", "safety"},
        Case{"cheetah_instruction.dodont", "instruction"}}) {
    checkpoint::LoadedFile f;
    checkpoint::load_file(testdata(c.file), &f);
    const int rows = std::string(c.graph) == "instruction" ? 4 : 64;
    EXPECT_LT(max_relative_gap(f.model, c.graph, rows, 7), 1e-5) << c.file << " " << c.graph;
  }
}

}  // namespace
}  // namespace dodont
