// Builds the runner test models (see runner_models.h) with the test-support MLP builder.
#include "runner_models.h"

#include <cstdio>
#include <cstdlib>
#include <string>

#include "support/model_builders.h"

namespace dodont::testing {

std::vector<uint8_t> runner_test_model(bool safety, float threshold, uint32_t obs, uint32_t actions,
                                       uint32_t period_ns) {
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
  std::vector<float> obs_scale(obs);
  for (uint32_t k = 0; k < obs; ++k) obs_scale[k] = k < obs / 2 ? 1.0f / 8192 : 1.0f / 512;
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
  std::vector<uint8_t> out;
  std::string error;
  if (!w.finish(&out, &error)) {
    std::fprintf(stderr, "runner_test_model: %s\n", error.c_str());
    std::abort();
  }
  return out;
}

}  // namespace dodont::testing
