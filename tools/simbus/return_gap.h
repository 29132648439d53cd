// The return gap between the bus and the trainer: one synthetic policy, evaluated (a) in the
// trainer's cheetah environment as the trainer would run it (float policy, exact PD law on the
// env's torque actuators) and (b) as deployed: exported to integers, run by dodont-run's live loop
// (runner::run_live through the command bridge) against the simbus in lockstep over the
// in-process bus. Both episodes start from the same trainer reset and sum the same task reward
// over the same number of env steps. compare_trained does the same for a trained skill: a
// checkpoint's float policy against the deployable exported from it (below).
//
// Semantics shared by both sides (position action mode, the runner's default layout):
//   observation  q of every profile motor's joint, then qd (rad, rad/s), plus a fixed skill z;
//   action       a in [-1, 1] per motor; q_des = limit centre + half range * a (runner defaults);
//   torque       tau = kp (q_des - q) - kd qd with the profile's default gains, clamped to the
//                motor's +-t_max, at every physics step; the env applies it as ctrl = tau / gear
//                (clipped to the ctrlrange), the simbus as the firmware does (qfrc_applied);
//   period       one env step (physics dt x substeps x action repeat = 20 ms for the cheetah);
//   reward       the task reward after every control step (10 ms), summed over the episode.
// The env runs the trainer's own model (its actuators, legacy mj_step2/mj_step1 stepping, reset
// distribution and reward code) with the timestep set to the simbus's physics step, so that the
// PD law runs at the same rate on both sides; the return at the env's native 10 ms step is
// reported as well (a discretisation difference, not a bus effect).
//
// What only the bus side has: MIT field quantisation (16-bit p, 12-bit v, kp, kd), the integer
// policy (16x8), one profile period (2 ms) between a reply and the command computed from it,
// and the firmware's torque clamp on quantised gains.
#pragma once

#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "camera/frame_source.h"
#include "can/candump_log.h"
#include "runner/frame_log.h"

namespace dodont::simbus {

struct ReturnGapOptions {
  std::string profile_path;  // the cheetah robot profile
  uint64_t policy_seed = 1;  // weights of the synthetic policy
  double policy_gain = 1.5;  // weights ~ N(0, (gain / sqrt(fan_in))^2); larger: livelier
  // Torque action mode (runner.action_mode torque): t = gear * a, kp = kd = 0, clamped to the
  // profile's torque_limit_nm on both sides; needs a runner that honours the mode.
  bool torque = false;
  uint64_t reset_seed = 1;                  // the trainer env reset both episodes start from
  std::vector<double> skill = {0.6, -0.8};  // the fixed skill z
  double physics_dt_s = 0.0005;             // simbus physics step, also used by the env side
  int64_t gain_ramp_ns = 0;                 // bridge gain ramp after enable (the trainer has none)
  int calibration_episodes = 4;  // env episodes (other reset seeds) calibrating the export
  int episode_steps = 0;         // 0: the env's episode length (200)
  // Empty: the in-process bus. Otherwise one SocketCAN interface per profile bus (vcan): the
  // runner and the simbus each open their own socket on it, in the same lockstep.
  std::vector<std::string> can_interfaces;
  FILE* diag = nullptr;  // run_live's event lines; nullptr: quiet
  // A trained skill (compare_trained): the deployable dodont-export made from the float
  // checkpoint, both files; the skill is skill_name (one of the model's runner.skill_names) or,
  // when that is empty, `skill` (a z of the policy's skill dimension).
  std::string model_path, checkpoint_path, skill_name;
  bool env_only = false;    // trained: stop after the env side (choosing skills that move)
  bool body_ideal = false;  // the body-state node without the profile's noise, bias and latency
  // trained: widen every body_state field range that is narrower than the deployable's graph
  // input range for it (the runner refuses those), on both the node and the host, and list them
  // in result.widened. The exporter quantises each graph input with one scale, so a field like
  // q:rootz (+-5 m) must then hold the widest element's range (qd: +-20 rad/s).
  bool widen_body_ranges = false;
  // Simbus fault lines (faults.h grammar, times from the bus start), e.g. "1000 torn body": the
  // bus episode then may end early or damp; the result says when the motors were damped.
  std::vector<std::string> faults;
  double start_x =
      NAN;  // trained: torso x at the start (m); NaN: where the trainer's reset puts it
  // trained: the task whose reward is summed (cheetah: run, run_backward, flip; quadruped: walk,
  // run, upright)
  std::string task = "run";
  // Pixel safety (a deployable whose scorer is the 'instruction' graph): camera_offer is called
  // after every simbus service with the physics state and bus time (a SimCamera sending into the
  // socket `camera` reads); camera is the runner's side, frame_log its record of every step.
  // Without camera_offer but with keep_offer, the state is offered all the same (a camera that
  // records frames for calibration while another scorer runs).
  std::function<bool(const mjData*, int64_t, std::string*)> camera_offer;
  camera::FrameSource* camera = nullptr;
  runner::FrameLogWriter* frame_log = nullptr;
  // The bus episode's candump log (interfaces inproc0, inproc1, ...), for a replay.
  can::CandumpWriter* bus_log = nullptr;
};

struct ReturnGapResult {
  double env_return = 0;          // trainer env at the simbus physics step, float policy
  double env_native_return = 0;   // trainer env at its own physics step (10 ms)
  double env_delayed_return = 0;  // as env_return, observing one profile period (2 ms) late
  double bus_return = 0;          // dodont-run live loop over the simbus, integer policy
  int episode_steps = 0;
  int rewards = 0;  // control-step rewards summed per side
  uint64_t runner_steps = 0;
  uint64_t violations = 0;  // commands the simbus saw outside the profile's limits
  uint64_t fallback_steps = 0;
  uint64_t frames = 0;             // frames the two sides exchanged on the bus
  double max_abs_action = 0;       // over the env episode: how hard the policy drives
  std::string robot = "cheetah";   // the trainer env both sides ran
  bool servo = false;              // runner.action_mode servo (host-side position servos)
  double native_dt_ms = 10;        // the env's own physics step
  double servo_t_max = 0;          // servo mode: the profile's smallest motor t_max (N m)
  double max_servo_torque = 0;     // servo mode: the env's largest |hinge torque| (N m), vs t_max
  double export_action_error = 0;  // exporter's held-out max |a_int - a_float|
  double distance_env = 0, distance_bus = 0;  // torso x travelled, m
  double env_unclamped_return = 0;   // torque mode: the env without the profile's torque limits
  std::vector<double> skill;         // the z both sides ran
  bool has_safety = false;           // the deployable has a safety scorer (the monitor runs)
  std::vector<std::string> widened;  // "q:rootz +-5 -> +-20.9 m" (widen_body_ranges)
  // The bridge's body-state trips; with faults, the bus time from the first fault's start to
  // the first cycle in which every motor held a damping command (-1: never); the live loop's
  // exit and final bridge state, and its event lines (when no diag stream was given).
  uint64_t body_trips = 0;
  // Bus torso x (m): at the start, at the end, the least over the episode, and at the first
  // control step the safety monitor ran in fallback (trip_step: its runner step, -1: never).
  double x_start_bus = 0, x_end_bus = 0, x_min_bus = 0, x_at_trip = 0;
  int64_t trip_step = -1;
  int64_t damped_after_ns = -1;
  int live_rc = 0;
  std::string final_state;
  std::string events;
  int64_t step_live_mean_ns = 0, step_live_max_ns = 0;  // runner.step inside run_live, CPU time
  int64_t step_live_p50_us = 0;  // its median, upper edge of the 1 us histogram bin
  int64_t step_b2b_mean_ns = 0;  // runner.step back to back (best of 5 batches of 2000)
  uint64_t camera_frames = 0, stale_frame_steps = 0;  // pixel safety: frames scored, stale steps
  double gap() const { return bus_return - env_return; }
};

// Runs both episodes. False with one line in *error (profile, model, export, enable failure or
// a bus episode that ended early). With model_path or checkpoint_path set: compare_trained.
bool compare_returns(const ReturnGapOptions& options, ReturnGapResult* result, std::string* error);

// A trained skill: the checkpoint's float policy on the trainer's observation (root joints
// included) in the env, against the deployable under dodont-run's live loop on the simbus (the
// body-state node supplies what no motor measures). Torque actions (t = gear * a), clamped to the
// profile's torque limits on both sides; the env return without the clamp is reported too.
bool compare_trained(const ReturnGapOptions& options, ReturnGapResult* result, std::string* error);

}  // namespace dodont::simbus
