// Safety stage: the (s, s') inputs and the monitor's levels at configure time; the score of the
// last transition, the monitor and its decisions at step time.
#include "runner/safety_stage.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dodont/metadata.h"

namespace dodont::runner {

void SafetyStage::reset() {
  fallback_damp_ = true;
  score_ = 0;
  have_prev_ = have_prev_frame_ = pixels_ = false;
  stale_steps_ = 0;
  prev_act_.fill(0);
  decision_count_ = decision_head_ = 0;
  monitor_.configure({});
}

bool SafetyStage::configure(const Model& model, uint32_t graph, ObservationMap& obs,
                            const NamedSkills& named, const SkillInput& z, std::string* error) {
  error->clear();
  reset();
  graph_ = graph;
  if (graph_ == format::kNone) return true;
  return configure_inputs(model, obs, error) && configure_monitor(model, "safety", error) &&
         configure_fallback(model, named, z, error);
}

bool SafetyStage::configure_pixels(const Model& model, uint32_t graph, const NamedSkills& named,
                                   const SkillInput& z, int64_t period_ns, std::string* error) {
  error->clear();
  reset();
  graph_ = graph;
  pixels_ = true;
  if (!pixel_in_.configure(model, graph, error) ||
      !configure_monitor(model, "instruction", error) ||
      !configure_fallback(model, named, z, error)) {
    return false;
  }
  double max_age_ms = 3e-6 * static_cast<double>(period_ns);
  metadata::read_real(model, runner_keys::kFrameMaxAgeMs.name, &max_age_ms, error);
  if (!error->empty()) return false;
  if (!runner_keys::kFrameMaxAgeMs.in_range(max_age_ms)) {
    *error = std::string(runner_keys::kFrameMaxAgeMs.name) + " must be in (0, 1000]";
    return false;
  }
  frame_max_age_ns_ = static_cast<int64_t>(std::llround(max_age_ms * 1e6));
  return true;
}

// runner.safety_fallback: "damp" (the default) or a named skill.
bool SafetyStage::configure_fallback(const Model& model, const NamedSkills& named,
                                     const SkillInput& z, std::string* error) {
  std::vector<std::string> fb;
  if (metadata::read_strings(model, runner_keys::kSafetyFallback.name, &fb, error) && !fb.empty() &&
      fb[0] != "damp") {
    std::vector<double> zf;
    if (!named.find(fb[0], &zf)) {
      *error = std::string(runner_keys::kSafetyFallback.name) + " '" + fb[0] +
               "' is neither 'damp' nor a named skill";
      return false;
    }
    z.quantize(zf, z_fallback_.data());
    fallback_damp_ = false;
  }
  return error->empty();
}

// (s, s') as two inputs of the observation's size, or one input holding s then s'.
bool SafetyStage::configure_inputs(const Model& model, ObservationMap& obs, std::string* error) {
  const int obs_n = obs.size();
  const GraphView sg = model_graph(model, graph_);
  if (sg.input_count == 2) {
    concat_ = false;
    for (uint32_t i = 0; i < 2; ++i) {
      if (model_value(model, sg.inputs[i]).elements != static_cast<uint64_t>(obs_n)) {
        // (std::string first: GCC 12's -Wrestrict misfires on "literal" + std::string&& here)
        *error = std::string("safety.input") + std::to_string(i) + " has " +
                 std::to_string(model_value(model, sg.inputs[i]).elements) +
                 " elements, the observation " + std::to_string(obs_n);
        return false;
      }
    }
    return obs.bind(model, graph_, 0, 0, &s_, error) && obs.bind(model, graph_, 1, 0, &s2_, error);
  }
  if (sg.input_count == 1 &&
      model_value(model, sg.inputs[0]).elements == 2 * static_cast<uint64_t>(obs_n)) {
    concat_ = true;
    return obs.bind(model, graph_, 0, 0, &s_, error) &&
           obs.bind(model, graph_, 0, static_cast<uint32_t>(obs_n), &s2_, error);
  }
  *error = "safety graph must take (s, s') as two inputs of " + std::to_string(obs_n) +
           " elements or one of " + std::to_string(2 * obs_n);
  return false;
}

// runner.safety_threshold / _recover / _window, quantised to the score's units.
bool SafetyStage::configure_monitor(const Model& model, const char* graph_name,
                                    std::string* error) {
  const GraphView sg = model_graph(model, graph_);
  Quant sq;
  if (!get_quant(model, graph_name, "output", 0, model_value(model, sg.outputs[0]).elements, &sq,
                 error))
    return false;
  score_scale_ = sq.scale[0];
  score_zp_ = sq.zero_point[0];
  trip_real_ = 0.5;
  metadata::read_real(model, runner_keys::kSafetyThreshold.name, &trip_real_, error);
  recover_real_ = trip_real_ + 0.1;
  metadata::read_real(model, runner_keys::kSafetyRecover.name, &recover_real_, error);
  int64_t window = 10;
  metadata::read_int(model, runner_keys::kSafetyWindow.name, &window, error);
  if (!error->empty()) return false;
  static_assert(runner_keys::kSafetyWindow.hi == SafetyMonitor::kMaxWindow);
  if (!runner_keys::kSafetyWindow.in_range(window)) {
    *error = std::string(runner_keys::kSafetyWindow.name) + " must be 1..256";
    return false;
  }
  if (!(recover_real_ >= trip_real_)) {
    *error = std::string(runner_keys::kSafetyRecover.name) +
             " must be >= " + runner_keys::kSafetyThreshold.name;
    return false;
  }
  // A threshold at or below the lowest score the output can represent (-inf, say) would
  // switch the monitor off without a word. One above the highest is fail-safe (the fallback
  // from the first full window on) and stays allowed; so does a recover level never reached.
  const bool s8 =
      model_value(model, sg.outputs[0]).dtype == static_cast<uint32_t>(format::DType::kS8);
  const double lo = ((s8 ? INT8_MIN : INT16_MIN) - score_zp_) * score_scale_;
  if (!(trip_real_ > lo) || !std::isfinite(trip_real_) || !std::isfinite(recover_real_)) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "%s %g (recover %g) is not a finite level above the "
                  "lowest score the output represents (%g): the monitor could never trip",
                  runner_keys::kSafetyThreshold.name, trip_real_, recover_real_, lo);
    *error = buf;
    return false;
  }
  MonitorConfig mc;
  mc.window = static_cast<int>(window);
  mc.trip_q = static_cast<int32_t>(
      std::clamp(std::ceil(trip_real_ / score_scale_ + score_zp_), -65536.0, 65536.0));
  mc.recover_q = static_cast<int32_t>(
      std::clamp(std::ceil(recover_real_ / score_scale_ + score_zp_), -65536.0, 65536.0));
  monitor_.configure(mc);
  return true;
}

void SafetyStage::update(const Model& m, State& s, const ObservationMap& obs, const ObsSample& now,
                         uint64_t step) {
  if (graph_ == format::kNone || pixels_) return;
  if (have_prev_) {
    const ObsSample prev{prev_.data(), prev_body_.data(), prev_act_.data()};
    obs.write(m, s, prev, s_);
    obs.write(m, s, now, s2_);
    graph_run(m, s, graph_);
    score_ = read_output(m, s, graph_, 0);
    if (monitor_.update(score_)) {
      push_decision(fallback() ? Decision::kTrip : Decision::kRecover, step);
    }
  }
  std::copy(now.feedback, now.feedback + obs.motor_count(), prev_.begin());
  if (obs.body_fields() > 0) std::copy(now.body, now.body + obs.body_fields(), prev_body_.begin());
  std::copy(now.act, now.act + obs.servo_count(), prev_act_.begin());
  have_prev_ = true;
}

void SafetyStage::update_frame(const Model& m, State& s, const FrameInput* frame, uint64_t step) {
  if (frame == nullptr || frame->age_ns > frame_max_age_ns_) {
    ++stale_steps_;
    have_prev_frame_ = false;  // the next pair starts at the next fresh frame
    if (monitor_.force_fallback()) push_decision(Decision::kStale, step);
    return;
  }
  if (frame->rgb == nullptr) return;  // no new frame: the same pair would score no motion
  if (!have_prev_frame_) {
    pixel_in_.keep(frame->rgb);
    have_prev_frame_ = true;
    return;
  }
  pixel_in_.write_pair(m, s, frame->rgb);
  graph_run(m, s, graph_);
  score_ = read_output(m, s, graph_, 0);
  if (monitor_.update(score_)) {
    push_decision(fallback() ? Decision::kTrip : Decision::kRecover, step);
  }
}

void SafetyStage::push_decision(Decision d, uint64_t step) {
  const int slot = (decision_head_ + decision_count_) % kDecisionCapacity;
  decisions_[static_cast<size_t>(slot)] = {step, d, monitor_.mean()};
  if (decision_count_ < kDecisionCapacity) {
    ++decision_count_;
  } else {
    decision_head_ = (decision_head_ + 1) % kDecisionCapacity;  // oldest lost
  }
}

bool SafetyStage::pop_decision(DecisionRecord* out) {
  if (decision_count_ == 0) return false;
  *out = decisions_[static_cast<size_t>(decision_head_)];
  decision_head_ = (decision_head_ + 1) % kDecisionCapacity;
  --decision_count_;
  return true;
}

}  // namespace dodont::runner
