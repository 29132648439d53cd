// Small deployable runner models for tests: a 16x8 policy (obs 12 = cheetah q, qd; skill 2;
// 6 actions) and a state safety scorer on (s, s'), with the quantisation metadata the exporter
// writes and the runner's own keys (firmware_host/DESIGN.md). Optional linear phi and controller
// graphs (obs -> skill) whose real-valued maps tests can recompute in double.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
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

// A cheetah policy that observes what the trainer writes (trainer/envs/host_layout.cc): q and qd
// of every joint, root joints first (q:rootx, q:rootz, q:rooty, the six motors, then the same for
// qd), with units; the root joints come from the body-state node. Input scales (real per code):
// rootx 100/32768 m, rootz 4/32768 m, rooty 32/32768 rad, motor q 2^-13 rad, qd:rootx 32/32768
// m/s, qd:rootz 16/32768 m/s, qd:rooty 64/32768 rad/s, motor qd 2^-9 rad/s.
std::vector<uint8_t> runner_body_model(bool safety, float threshold,
                                       const std::function<void(ModelWriter&)>& extra = {});
std::vector<float> runner_body_obs_scale();
std::vector<std::string> runner_body_observation();

// A servo-mode model (runner.action_mode servo) on the cheetah's six motors: four servos, one a
// tendon of two joints and one a sum: length_a = sum_j T_aj q_j, force = kp (act - length),
// act' = (ctrl - act) / tau, ctrl = off + scale * a. Observation: q, qd of the motors, then act of
// the four servos (16); 4 actions; runner period 10 ms.
extern const std::vector<std::string> kServoJoints;
extern const std::vector<float> kServoT, kServoKp, kServoTau, kServoOff, kServoScale;
std::vector<uint8_t> runner_servo_model(const std::function<void(ModelWriter&)>& extra = {});

// The observation scales runner_test_model uses: q at 2^-13 (first half), qd at 2^-9.
std::vector<float> runner_obs_scale(uint32_t obs);

}  // namespace dodont::testing
