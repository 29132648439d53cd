// Small deployable runner models for tests: a 16x8 policy (obs 12 = cheetah q, qd; skill 2;
// 6 actions) and a state safety scorer on (s, s'), with the quantisation metadata the exporter
// writes and the runner's own keys (firmware_host/DESIGN.md). Optional linear phi and controller
// graphs (obs -> skill) whose real-valued maps tests can recompute in double.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "dodont/model_writer.h"

namespace dodont::testing {

// safety: include the safety graph; threshold: runner.safety_threshold (real score units);
// period_ns: runner.period_ns. extra runs last and may add or override metadata.
std::vector<uint8_t> runner_test_model(bool safety, float threshold, uint32_t obs = 12,
                                       uint32_t actions = 6, uint32_t period_ns = 10000000,
                                       const std::function<void(ModelWriter&)>& extra = {});

// One linear s16 graph `name`: input0 (obs elements, scale obs_scale, zero point 0) -> output0
// (weights.size() / obs elements, scale out_scale[k]), out_q = round(sum_j w_kj x_j / 16).
// Its real map is y_k = sum_j w_kj / 16 * out_scale[k] / obs_scale[j] * x_j (before rounding).
void add_linear_graph(ModelWriter& w, const char* name, const std::vector<int8_t>& weights,
                      const std::vector<float>& obs_scale, const std::vector<float>& out_scale);

// The observation scales runner_test_model uses: q at 2^-13 (first half), qd at 2^-9.
std::vector<float> runner_obs_scale(uint32_t obs);

}  // namespace dodont::testing
