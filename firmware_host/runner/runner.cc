// Onboard skill runner: the stages composed at configure time (graphs, arena, policy inputs, then
// each stage in the order its refusals have always come) and the integer step through them.
#include "runner/runner.h"

#include <cstring>
#include <filesystem>

#include "dodont/file_io.h"
#include "dodont/metadata.h"

namespace dodont::runner {

using format::DType;

bool load_model_file(const std::string& path, FileStorage* storage, Model* model,
                     std::string* error) {
  // A directory or a FIFO is refused before reading: one line instead of a read error or a hang.
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    *error = path + ": " + (ec ? ec.message() : std::string("not a regular file"));
    return false;
  }
  size_t size = 0;
  if (!read_file_aligned(path, storage, &size, error)) return false;
  if (size == 0) {
    *error = path + ": empty file";
    return false;
  }
  Error err{};
  if (model_load(reinterpret_cast<const uint8_t*>(storage->data()), size, model, &err) !=
      Status::kOk) {
    *error = path + ": " + err.message;
    return false;
  }
  return true;
}

bool Runner::configure(const Model& model, const profile::RobotProfile& profile,
                       const RunnerOptions& options, std::string* error) {
  error->clear();
  model_ = &model;
  profile_ = &profile;
  if (!configure_graphs(options.kernels, options.camera, error)) return false;
  if (!metadata::check_runner_keys(model, error)) return false;
  int64_t period = profile.timing.period_ns;
  metadata::read_int(model, runner_keys::kPeriodNs, &period, error);
  if (!error->empty()) return false;
  if (!runner_keys::kPeriodNs.in_range(period)) {
    *error = std::string(runner_keys::kPeriodNs.name) + " " + std::to_string(period) +
             " outside [100 us, 1 s]";
    return false;
  }
  period_ns_ = period;

  // The action spec first: in servo mode runner.action names the servos, whose activations the
  // observation may hold ("act:NAME").
  ActionSpec spec;
  if (!read_action_spec(model, profile, &spec, error)) return false;
  const bool servo = spec.mode == ActionMode::kServo;
  if (!obs_map_.configure(model, profile, servo ? &spec.names : nullptr, error)) return false;
  SkillInput z;
  if (!configure_policy(&z, error)) return false;
  // The stages, each binding the observation to its own graph inputs (the policy's first: an
  // input with one scale for all elements is checked against what the policy's need).
  NamedSkills named;
  if (!skills_.configure(model, z, options, &named, error)) return false;
  if (!actions_.configure(model, profile, spec, policy_g_, period_ns_, error)) return false;
  if (options.camera) {
    if (!safety_.configure_pixels(model, instruction_g_, named, z, period_ns_, error)) return false;
  } else if (!safety_.configure(model, safety_g_, obs_map_, named, z, error)) {
    return false;
  }
  if (!skills_.configure_mode(model, obs_map_, phi_g_, controller_g_, z, options, error)) {
    return false;
  }
  counters_ = {};
  return true;
}

bool Runner::configure_graphs(KernelChoice kernels, bool camera, std::string* error) {
  const Model& model = *model_;
  auto fail = [&](const std::string& msg) {
    *error = msg;
    return false;
  };
  policy_g_ = model_find_graph(model, "policy");
  if (policy_g_ == format::kNone) return fail("model has no 'policy' graph");
  safety_g_ = model_find_graph(model, "safety");
  phi_g_ = model_find_graph(model, "phi");
  controller_g_ = model_find_graph(model, "controller");
  instruction_g_ = model_find_graph(model, "instruction");
  // Never run without the scorer the model was deployed with: a pixel scorer needs frames.
  if (camera && instruction_g_ == format::kNone) {
    return fail("a camera was given but the model has no 'instruction' graph to score its frames");
  }
  if (!camera && instruction_g_ != format::kNone && safety_g_ == format::kNone) {
    return fail("the model scores safety from camera frames (graph 'instruction'): give a camera");
  }
  if (instruction_g_ != format::kNone) {
    const GraphView ig = model_graph(model, instruction_g_);
    if ((ig.flags & 1u) != 0) return fail("graph 'instruction' is float (a checkpoint)");
    const uint32_t od = model_value(model, ig.outputs[0]).dtype;
    if (model_value(model, ig.outputs[0]).elements != 1 ||
        (od != static_cast<uint32_t>(DType::kS16) && od != static_cast<uint32_t>(DType::kS8))) {
      return fail("graph 'instruction' must output one s8 or s16 score");
    }
  }
  for (uint32_t g : {policy_g_, safety_g_, phi_g_, controller_g_}) {
    if (g == format::kNone) continue;
    const GraphView gv = model_graph(model, g);
    if ((gv.flags & 1u) != 0)
      return fail(std::string("graph '") + gv.name + "' is float (a checkpoint, not a deployable)");
    for (uint32_t i = 0; i < gv.input_count; ++i) {
      if (model_value(model, gv.inputs[i]).dtype != static_cast<uint32_t>(DType::kS16)) {
        return fail(std::string("graph '") + gv.name + "' input " + std::to_string(i) +
                    " is not s16 (runner graphs are 16x8 MLPs)");
      }
    }
    const uint32_t od = model_value(model, gv.outputs[0]).dtype;
    if (od != static_cast<uint32_t>(DType::kS16) && od != static_cast<uint32_t>(DType::kS8)) {
      return fail(std::string("graph '") + gv.name + "' output 0 is neither s16 nor s8");
    }
    if (model_value(model, gv.outputs[0]).elements > kMaxOut) {
      return fail(std::string("graph '") + gv.name + "' output 0 has more than 256 elements");
    }
  }
  if (model.arena_bytes > kMaxArenaBytes) {
    return fail("model asks for an arena of " + std::to_string(model.arena_bytes) +
                " bytes, more than this host allows (" + std::to_string(kMaxArenaBytes) + ")");
  }
  arena_storage_.assign(static_cast<size_t>(model.arena_bytes / 8 + 16), 0);
  uint8_t* base = reinterpret_cast<uint8_t*>(arena_storage_.data());
  uint8_t* aligned = base + ((64 - reinterpret_cast<uintptr_t>(base) % 64) % 64);
  Error err{};
  if (state_init(model, aligned, static_cast<size_t>(model.arena_bytes), kernels, &state_, &err) !=
      Status::kOk) {
    return fail(std::string("arena: ") + err.message);
  }
  return true;
}

bool Runner::configure_policy(SkillInput* z, std::string* error) {
  const Model& model = *model_;
  const int obs_n = obs_map_.size();
  auto fail = [&](const std::string& msg) {
    *error = msg;
    return false;
  };
  const GraphView pg = model_graph(model, policy_g_);
  const uint64_t in0 = model_value(model, pg.inputs[0]).elements;
  int skill_n = 0;
  if (pg.input_count == 2) {
    policy_concat_ = false;
    if (in0 != static_cast<uint64_t>(obs_n)) {
      return fail("observation: policy.input0 has " + std::to_string(in0) +
                  " elements, the layout gives " + std::to_string(obs_n) + std::string(" (") +
                  runner_keys::kObservation.name + " or the profile's " +
                  std::to_string(profile_->motor_count) + " motors x q, qd)");
    }
    const uint64_t zn = model_value(model, pg.inputs[1]).elements;
    skill_n = static_cast<int>(zn);
    if (!get_quant(model, "policy", "input", 1, zn, &z->q, error)) return false;
    if (!obs_map_.bind(model, policy_g_, 0, 0, &policy_obs_, error)) return false;
  } else if (pg.input_count == 1) {
    policy_concat_ = true;
    if (in0 <= static_cast<uint64_t>(obs_n)) {
      return fail("observation: policy.input0 has " + std::to_string(in0) +
                  " elements, not more than the layout's " + std::to_string(obs_n));
    }
    skill_n = static_cast<int>(in0) - obs_n;
    Quant all;
    if (!get_quant(model, "policy", "input", 0, in0, &all, error)) return false;
    z->q.scale.assign(all.scale.begin() + obs_n, all.scale.end());
    z->q.zero_point.assign(all.zero_point.begin() + obs_n, all.zero_point.end());
    if (!obs_map_.bind(model, policy_g_, 0, 0, &policy_obs_, error)) return false;
  } else {
    return fail("policy graph has " + std::to_string(pg.input_count) +
                " inputs; expected (obs, z) or one obs+z input");
  }
  int64_t meta_d = 0;
  if (metadata::read_int(model, runner_keys::kSkillDim.name, &meta_d, error) && meta_d != skill_n) {
    return fail(std::string(runner_keys::kSkillDim.name) + " is " + std::to_string(meta_d) +
                " but the policy's skill input has " + std::to_string(skill_n) + " elements");
  }
  if (!error->empty()) return false;
  if (skill_n < 1 || skill_n > kMaxSkill) return fail("skill dimension must be 1..64");
  z->n = skill_n;
  return true;
}

void Runner::run_policy(const int16_t* z) {
  const int obs_n = obs_map_.size(), skill_n = skills_.size();
  int16_t* in0 = input_s16(*model_, state_, policy_g_, 0);
  std::memcpy(in0, obs_.data(), sizeof(int16_t) * static_cast<size_t>(obs_n));
  int16_t* zin = policy_concat_ ? in0 + obs_n : input_s16(*model_, state_, policy_g_, 1);
  std::memcpy(zin, z, sizeof(int16_t) * static_cast<size_t>(skill_n));
  graph_run(*model_, state_, policy_g_);
  for (int k = 0; k < actions_.size(); ++k)
    action_[static_cast<size_t>(k)] =
        static_cast<int16_t>(read_output(*model_, state_, policy_g_, static_cast<uint32_t>(k)));
}

void Runner::step(const mit::ReplyRaw* feedback, const int16_t* body, const FrameInput* frame,
                  mit::CommandRaw* out) {
  if (needs_body() && body == nullptr) {
    // Callers wait for a sample; should one not be there, nothing is known about the base.
    actions_.damp(feedback, out);
    ++counters_.body_missing;
    ++counters_.steps;
    return;
  }
  const ObsSample now{feedback, body, actions_.servo_act()};
  // 1. feedback, body state and servo activations -> observation
  obs_map_.map(now, policy_obs_, obs_.data());

  // 2. safety score of the last transition (s, s') or of the last two frames, then the monitor
  if (safety_.pixels()) {
    safety_.update_frame(*model_, state_, frame, counters_.steps);
  } else {
    safety_.update(*model_, state_, obs_map_, now, counters_.steps);
  }

  // 3. skill selection (or the fallback)
  const bool fallback = safety_.fallback();
  if (fallback) {
    ++counters_.fallback_steps;
    if (safety_.fallback_damps()) {
      actions_.damp(feedback, out);
      ++counters_.steps;
      return;
    }
  } else if (!skills_.select(*model_, state_, obs_map_, now, counters_.steps)) {
    ++counters_.goal_reached;
  }

  // 4. policy, 5. actions -> limited command fields
  run_policy(fallback ? safety_.fallback_skill() : skills_.z());
  counters_.clamped += static_cast<uint64_t>(actions_.apply(action_.data(), feedback, out));
  ++counters_.steps;
}

void Runner::servo_tick(const mit::ReplyRaw* feedback, mit::CommandRaw* out) {
  counters_.clamped += static_cast<uint64_t>(actions_.servo_tick(feedback, out));
}

std::string Runner::describe() const {
  char buf[512];
  const SkillMode sm = skills_.mode();
  const char* mode =
      sm == SkillMode::kFixed ? "fixed" : (sm == SkillMode::kGoal ? "goal" : "controller");
  const ActionMode am = actions_.mode();
  char body[48] = "";
  if (obs_map_.body_count() > 0) {
    std::snprintf(body, sizeof body, " (%d from the body state)", obs_map_.body_count());
  }
  std::snprintf(
      buf, sizeof buf,
      "period %lld us, observation %d%s, skill %d (%s), actions %d (%s), safety %s",
      static_cast<long long>(period_ns_ / 1000), obs_map_.size(), body, skills_.size(), mode,
      actions_.size(),
      am == ActionMode::kTorque ? "torque" : (am == ActionMode::kServo ? "servo" : "position"),
      safety_.enabled() ? "" : "none");
  std::string s = buf;
  if (safety_.enabled()) {
    const MonitorConfig& mc = safety_.monitor().config();
    std::snprintf(buf, sizeof buf,
                  "window %d, trip < %.3f (q %d), recover >= %.3f (q %d), fallback %s", mc.window,
                  safety_.trip_real(), mc.trip_q, safety_.recover_real(), mc.recover_q,
                  safety_.fallback_damps() ? "damp" : "skill");
    s += buf;
    if (safety_.pixels()) {
      std::snprintf(buf, sizeof buf, ", from %dx%d camera frames (max age %.1f ms)",
                    safety_.pixel_input().width(), safety_.pixel_input().height(),
                    1e-6 * static_cast<double>(safety_.frame_max_age_ns()));
      s += buf;
    }
  }
  return s;
}

}  // namespace dodont::runner
