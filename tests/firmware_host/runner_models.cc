// Builds the runner test models (see runner_models.h) with the test-support MLP builder.
#include "runner_models.h"

#include <cstdio>
#include <cstdlib>
#include <string>

#include "dodont/quantization.h"
#include "support/model_builders.h"

namespace dodont::testing {

std::vector<float> runner_obs_scale(uint32_t obs) {
  std::vector<float> s(obs);
  for (uint32_t k = 0; k < obs; ++k) s[k] = k < obs / 2 ? 1.0f / 8192 : 1.0f / 512;
  return s;
}

void add_linear_graph(ModelWriter& w, const char* name, const std::vector<int8_t>& weights,
                      const std::vector<float>& obs_scale, const std::vector<float>& out_scale) {
  using format::DType;
  const auto k = static_cast<uint32_t>(obs_scale.size());
  const auto n = static_cast<uint32_t>(out_scale.size());
  if (weights.size() != uint64_t{n} * k) std::abort();
  const uint32_t g = w.add_graph(name, false);
  const uint32_t in = w.add_value(g, DType::kS16, {1, 1, k});
  const uint32_t out = w.add_value(g, DType::kS16, {1, 1, n});
  OpSpec op{format::OpType::kFullyConnected, {in}, out};
  const std::string prefix = std::string(name) + "/fc";
  op.tensors[format::kSlotWeights] =
      w.add_tensor(prefix + ".weight", DType::kS8, {n, k}, weights.data());
  const std::vector<int64_t> bias(n, 0);
  op.tensors[format::kSlotBias] = w.add_tensor(prefix + ".bias", DType::kS64, {n}, bias.data());
  std::vector<int32_t> mult(n), shift(n);
  for (uint32_t c = 0; c < n; ++c) {
    if (!quantize_multiplier(1.0 / 16, &mult[c], &shift[c])) std::abort();
  }
  op.tensors[format::kSlotMultiplier] =
      w.add_tensor(prefix + ".multiplier", DType::kS32, {n}, mult.data());
  op.tensors[format::kSlotShift] = w.add_tensor(prefix + ".shift", DType::kS32, {n}, shift.data());
  op.act_min = -32768;
  op.act_max = 32767;
  w.add_op(g, op);
  w.set_graph_io(g, {in}, {out});
  w.set_array_f32(std::string(name) + ".input0.scale", obs_scale);
  w.set_array_i32(std::string(name) + ".input0.zero_point", std::vector<int32_t>(k, 0));
  w.set_array_f32(std::string(name) + ".output0.scale", out_scale);
  w.set_array_i32(std::string(name) + ".output0.zero_point", std::vector<int32_t>(n, 0));
}

std::vector<uint8_t> runner_test_model(bool safety, float threshold, uint32_t obs, uint32_t actions,
                                       uint32_t period_ns,
                                       const std::function<void(ModelWriter&)>& extra) {
  ModelWriter w;
  w.set_string("dodont.kind", "deployable");
  w.set_string("dodont.producer", "tests/firmware_host/runner_models");
  w.set_string("dodont.model_name", "runner test model");
  MlpSpec p;
  p.obs = obs;
  p.skill = 2;
  p.hidden = {32, 32};
  p.out = actions;
  p.selftest_vectors = 2;
  add_mlp_policy(w, p, 11);
  // q in rad at 2^-13 (|q| < 4), qd in rad/s at 2^-9 (|qd| < 64)
  const std::vector<float> obs_scale = runner_obs_scale(obs);
  w.set_array_f32("policy.input0.scale", obs_scale);
  w.set_array_i32("policy.input0.zero_point", std::vector<int32_t>(obs, 0));
  w.set_array_f32("policy.input1.scale", {1.0f / 16384, 1.0f / 16384});
  w.set_array_i32("policy.input1.zero_point", {0, 0});
  w.set_array_f32("policy.output0.scale", std::vector<float>(actions, 1.0f / 32768));
  w.set_array_i32("policy.output0.zero_point", std::vector<int32_t>(actions, 0));
  if (safety) {
    MlpSpec s;
    s.obs = obs;
    s.skill = obs;  // (s, s')
    s.hidden = {16};
    s.out = 1;
    s.selftest_vectors = 2;
    s.graph = "safety";
    add_mlp_policy(w, s, 12);
    w.set_array_f32("safety.input0.scale", obs_scale);
    w.set_array_i32("safety.input0.zero_point", std::vector<int32_t>(obs, 0));
    w.set_array_f32("safety.input1.scale", obs_scale);
    w.set_array_i32("safety.input1.zero_point", std::vector<int32_t>(obs, 0));
    w.set_array_f32("safety.output0.scale", {1.0f / 32768});
    w.set_array_i32("safety.output0.zero_point", {0});
    w.set_f32("runner.safety_threshold", threshold);
    w.set_f32("runner.safety_recover", threshold + 0.05f);
    w.set_u32("runner.safety_window", 4);
    w.set_array_string("runner.safety_fallback", {"stand"});
  }
  w.set_u32("runner.period_ns", period_ns);
  w.set_array_string("runner.skill_names", {"forward", "stand"});
  w.set_array_f32("runner.skills", {0.7f, -0.7f, 0.0f, 0.0f});
  if (extra) extra(w);
  std::vector<uint8_t> out;
  std::string error;
  if (!w.finish(&out, &error)) {
    std::fprintf(stderr, "runner_test_model: %s\n", error.c_str());
    std::abort();
  }
  return out;
}

std::vector<float> runner_body_obs_scale() {
  std::vector<float> s(18);
  const float root_q[3] = {100, 4, 32}, root_qd[3] = {32, 16, 64};
  for (int k = 0; k < 3; ++k) {
    s[k] = root_q[k] / 32768;
    s[9 + k] = root_qd[k] / 32768;
  }
  for (int k = 3; k < 9; ++k) {
    s[k] = 1.0f / 8192;
    s[9 + k] = 1.0f / 512;
  }
  return s;
}

std::vector<std::string> runner_body_observation() {
  const char* joints[9] = {"rootx", "rootz",  "rooty", "bthigh", "bshin",
                           "bfoot", "fthigh", "fshin", "ffoot"};
  std::vector<std::string> names;
  for (const char* j : joints) names.push_back(std::string("q:") + j);
  for (const char* j : joints) names.push_back(std::string("qd:") + j);
  return names;
}

std::vector<uint8_t> runner_body_model(bool safety, float threshold,
                                       const std::function<void(ModelWriter&)>& extra) {
  return runner_test_model(safety, threshold, 18, 6, 10000000, [&](ModelWriter& w) {
    const std::vector<float> scale = runner_body_obs_scale();
    w.set_array_f32("policy.input0.scale", scale);
    if (safety) {
      w.set_array_f32("safety.input0.scale", scale);
      w.set_array_f32("safety.input1.scale", scale);
    }
    w.set_array_string("runner.observation", runner_body_observation());
    std::vector<std::string> units = {"m", "m", "rad"};
    for (int k = 0; k < 6; ++k) units.push_back("rad");
    for (const char* u : {"m/s", "m/s", "rad/s"}) units.push_back(u);
    for (int k = 0; k < 6; ++k) units.push_back("rad/s");
    w.set_array_string("runner.observation_unit", units);
    if (extra) extra(w);
  });
}

const std::vector<std::string> kServoJoints = {"bthigh", "bshin", "bfoot",
                                               "fthigh", "fshin", "ffoot"};
const std::vector<float> kServoT = {1, 0, 0, 0, 0, 0, 0, 0.5f, -0.5f, 0, 0, 0,
                                    0, 0, 0, 1, 1, 0, 0, 0,    0,     0, 0, 1};
const std::vector<float> kServoKp = {100, 200, 50, 80}, kServoTau = {0.1f, 0.05f, 0, 0.02f};
const std::vector<float> kServoOff = {0, 0.1f, 0, 0}, kServoScale = {0.5f, 0.4f, 0.3f, 0.2f};

std::vector<uint8_t> runner_servo_model(const std::function<void(ModelWriter&)>& extra) {
  std::vector<std::string> obs;
  for (const auto& j : kServoJoints) obs.push_back("q:" + j);
  for (const auto& j : kServoJoints) obs.push_back("qd:" + j);
  for (const char* a : {"act:s_bthigh", "act:s_back", "act:s_front", "act:s_ffoot"})
    obs.push_back(a);
  return runner_test_model(false, 0.0f, 16, 4, 10000000, [&](ModelWriter& w) {
    w.set_array_string("runner.observation", obs);
    w.set_string("runner.action_mode", "servo");
    w.set_array_string("runner.action", {"s_bthigh", "s_back", "s_front", "s_ffoot"});
    w.set_array_string("runner.servo_joints", kServoJoints);
    w.set_array_f32("runner.servo_transmission", kServoT);
    w.set_array_f32("runner.servo_kp", kServoKp);
    w.set_array_f32("runner.servo_tau_s", kServoTau);
    w.set_array_f32("runner.servo_ctrl_offset", kServoOff);
    w.set_array_f32("runner.servo_ctrl_scale", kServoScale);
    if (extra) extra(w);
  });
}

}  // namespace dodont::testing
