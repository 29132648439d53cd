// Observation map: the observation layout (runner.observation: motor reply fields, body-state
// fields, host-side servo activations) and, for every s16 graph input the observation feeds, one
// integer affine map per element from the raw source onto the input's codes.
//
// Configure time (doubles allowed): configure() sources each element, bind() builds one input's
// maps from the profile's ranges, direction and offset and the input's scale / zero point. Step
// time: map() is integers only and allocates nothing.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dodont/runtime.h"
#include "profile/profile.h"
#include "protocol/mit/codec.h"
#include "runner/affine.h"
#include "runner/graph_io.h"

namespace dodont::runner {

inline constexpr int kMaxObs = 256;  // observation elements

// Observation source of one element: a motor's reply field, a field of the body-state node, or
// the activation of a host-side servo (servo action mode).
enum class Field : uint8_t { kQ, kQd, kTau, kBody, kAct };

// The raw values one observation is made of, all borrowed: the latest reply of every motor
// (profile order), the body-state sample's fields (profile body_state field order; may be null
// when no element reads it) and the servos' activations (Q20, servo_model.h).
struct ObsSample {
  const mit::ReplyRaw* feedback = nullptr;
  const int16_t* body = nullptr;
  const int32_t* act = nullptr;
};

// One s16 graph input the observation feeds: elements offset .. offset + size() - 1 of input
// `input` of `graph`, one map per observation element.
struct ObsInput {
  uint32_t graph = format::kNone;
  uint32_t input = 0;
  uint32_t offset = 0;
  std::array<AffineMap, kMaxObs> map{};
};

class ObservationMap {
 public:
  // Reads runner.observation (default: q of every motor, then qd, profile order) and
  // runner.observation_unit. servos: the servo names of servo action mode (runner.action), whose
  // act:NAME elements the observation may hold; null in the other modes. The profile must
  // outlive the map (bind reads it). On failure *error is one line naming the element.
  bool configure(const Model& model, const profile::RobotProfile& profile,
                 const std::vector<std::string>* servos, std::string* error);

  // The maps of input `input` of `graph` (its scale / zero point per element), whose elements
  // from `offset` on take the observation. Binds of one configuration share what body fields
  // need: an input with one scale for all its elements is checked against the ranges an input
  // with one scale per element (the policy's, bound first) needs of each field.
  bool bind(const Model& model, uint32_t graph, uint32_t input, uint32_t offset, ObsInput* in,
            std::string* error);

  // The observation of x through in's maps: size() codes to out. Integers only.
  void map(const ObsSample& x, const ObsInput& in, int16_t* out) const;
  // map() into the graph's own input buffer; returns the start of that input (before offset).
  int16_t* write(const Model& m, State& s, const ObsSample& x, const ObsInput& in) const;

  int size() const { return n_; }
  // Elements sourced from the body-state node, and the node's fields a sample holds (0 when no
  // element reads the body state).
  int body_count() const { return body_n_; }
  int body_fields() const { return body_n_ > 0 ? profile_->body.field_count() : 0; }
  // Motor replies a sample holds (the profile's motors).
  int motor_count() const { return profile_->motor_count; }
  // Servo activations a sample holds (servo action mode's servos; 0 in the other modes).
  int servo_count() const { return servo_n_; }
  Field field(int k) const { return field_[static_cast<size_t>(k)]; }

 private:
  bool source(int k, const std::string& element, const std::string& unit,
              const std::vector<std::string>* servos, std::string* error);
  // The map of element k onto input element e of an input named `input` (error messages).
  bool bind_element(int k, const std::string& input, const Quant& q, size_t e, bool uniform,
                    AffineMap* out, std::string* error);

  const profile::RobotProfile* profile_ = nullptr;
  int n_ = 0;
  std::array<Field, kMaxObs> field_{};
  std::array<int8_t, kMaxObs> motor_{};  // kQ, kQd, kTau: the motor (profile order)
  std::array<int8_t, kMaxObs> body_{};   // kBody: index into the profile's body fields
  std::array<int8_t, kMaxObs> servo_{};  // kAct: index of the servo
  int body_n_ = 0;                       // elements sourced from the body state
  int servo_n_ = 0;
  // kBody: the range a graph input with one scale per element needs of the field (0: none yet);
  // a graph input with one scale for all its elements checks against this instead (bind)
  std::array<double, kMaxObs> body_need_{};
};

}  // namespace dodont::runner
