// Small deployable runner models for tests: a 16x8 policy (obs 12 = cheetah q, qd; skill 2;
// 6 actions) and a state safety scorer on (s, s'), with the quantisation metadata the exporter
// writes and the runner's own keys (firmware_host/DESIGN.md).
#pragma once

#include <cstdint>
#include <vector>

namespace dodont::testing {

// safety: include the safety graph; threshold: runner.safety_threshold (real score units);
// period_ns: runner.period_ns.
std::vector<uint8_t> runner_test_model(bool safety, float threshold, uint32_t obs = 12,
                                       uint32_t actions = 6, uint32_t period_ns = 10000000);

}  // namespace dodont::testing
