// dodont-simbus-compare: the episode return of one synthetic policy in the trainer's cheetah env
// and on the simulated bus under dodont-run's live loop, and the gap (tools/simbus/return_gap.h).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "return_gap.h"

int main(int argc, char** argv) {
  CLI::App app{
      "dodont-simbus-compare: one synthetic policy's cheetah-run return in the trainer env and "
      "through dodont-run's live loop on the lockstep simbus"};
  app.footer(
      "Both sides: observation q then qd of the profile's motors plus a fixed skill, position\n"
      "actions (q_des = limit centre + half range * a, the profile's default gains, clamped to\n"
      "t_max), 20 ms env steps, the cheetah run reward after every 10 ms control step. The env\n"
      "side uses the trainer's model at the simbus physics step (and, for reference, at its own\n"
      "10 ms step); the bus side exports the policy to 16x8 integers and runs the runner, the\n"
      "bridge and the emulated MIT firmware. Exit 0 after printing, 1 on bad input or a failed "
      "run.");
  dodont::simbus::ReturnGapOptions o;
  double physics_dt_us = 500, gain_ramp_ms = 0;
  bool verbose = false;
  std::string can_list;
  app.add_option("--profile", o.profile_path,
                 "cheetah robot profile (models/profiles/cheetah.json)")
      ->required();
  app.add_option("--policy-seed", o.policy_seed, "seed of the random policy weights (default 1)");
  app.add_option("--policy-gain", o.policy_gain, "weight scale of the random policy (default 1.5)")
      ->check(CLI::Range(0.01, 100.0));
  app.add_option("--reset-seed", o.reset_seed, "trainer env reset seed of the episode (default 1)");
  app.add_option("--skill", o.skill, "the fixed skill z (default 0.6 -0.8)")->expected(1, 64);
  app.add_option("--physics-dt-us", physics_dt_us, "physics step, divides 2 ms (default 500)")
      ->check(CLI::Range(50.0, 2000.0));
  app.add_option("--gain-ramp-ms", gain_ramp_ms, "bridge gain ramp after enable (default 0)")
      ->check(CLI::Range(0.0, 5000.0));
  app.add_option("--steps", o.episode_steps, "env steps per episode (default 200)")
      ->check(CLI::Range(1, 100000));
  app.add_flag("--torque", o.torque,
               "torque action mode: t = gear * a, kp = kd = 0, clamped to torque_limit_nm");
  app.add_option("--can", can_list,
                 "run the bus side over SocketCAN: one interface per profile bus (vcan0,vcan1); "
                 "the runner and the simbus each open a socket on it (default: in-process bus)");
  app.add_flag("--verbose", verbose, "print the live loop's bridge events");
  CLI11_PARSE(app, argc, argv);
  o.physics_dt_s = physics_dt_us * 1e-6;
  o.gain_ramp_ns = static_cast<int64_t>(std::llround(gain_ramp_ms * 1e6));
  if (verbose) o.diag = stderr;
  for (size_t start = 0; !can_list.empty();) {
    const size_t comma = can_list.find(',', start);
    o.can_interfaces.push_back(can_list.substr(start, comma - start));
    if (o.can_interfaces.back().empty()) {
      std::fprintf(stderr, "dodont-simbus-compare: --can '%s': empty interface name\n",
                   can_list.c_str());
      return 1;
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }

  dodont::simbus::ReturnGapResult r;
  std::string error;
  if (!dodont::simbus::compare_returns(o, &r, &error)) {
    std::fprintf(stderr, "dodont-simbus-compare: %s\n", error.c_str());
    return 1;
  }
  std::printf(
      "episode: %d env steps, %d control-step rewards (cheetah run), %s actions, policy seed "
      "%llu, reset seed %llu, physics %.0f us\n",
      r.episode_steps, r.rewards, o.torque ? "torque" : "position",
      static_cast<unsigned long long>(o.policy_seed), static_cast<unsigned long long>(o.reset_seed),
      physics_dt_us);
  std::printf("trainer env (float policy, %.0f us physics): return %.4f, torso x %+.3f m\n",
              physics_dt_us, r.env_return, r.distance_env);
  std::printf(
      "trainer env (float policy, %.0f us physics, observation 2 ms late as on the bus): "
      "return %.4f\n",
      physics_dt_us, r.env_delayed_return);
  std::printf("trainer env (float policy, native 10 ms physics): return %.4f\n",
              r.env_native_return);
  std::printf(
      "bus (16x8 policy, dodont-run live loop, lockstep simbus, %s %s): return %.4f, torso x "
      "%+.3f m, %llu runner steps, %llu frames, %llu limit violations, %llu fallback steps\n",
      can_list.empty() ? "in-process" : "SocketCAN", can_list.empty() ? "bus" : can_list.c_str(),
      r.bus_return, r.distance_bus, static_cast<unsigned long long>(r.runner_steps),
      static_cast<unsigned long long>(r.frames), static_cast<unsigned long long>(r.violations),
      static_cast<unsigned long long>(r.fallback_steps));
  std::printf(
      "gap bus - env: %+.4f (%+.2f%% of the env return); max |a| %.3f; exporter "
      "held-out max |da| %.5f\n",
      r.gap(), r.env_return != 0 ? 100.0 * r.gap() / r.env_return : 0.0, r.max_abs_action,
      r.export_action_error);
  return 0;
}
