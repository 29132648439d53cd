// dodont-simbus-compare: the episode return of one policy (a synthetic one, or a trained skill of
// a deployable and its float checkpoint) in the trainer's cheetah env and on the simulated bus
// under dodont-run's live loop, and the gap (tools/simbus/return_gap.h).
#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "return_gap.h"

namespace {

// Half width of the 95 % confidence interval of the mean of v (Student's t, n - 1 degrees of
// freedom; two-sided 0.975 quantiles for 1..30, then the normal's).
double half_width_95(const std::vector<double>& v) {
  static constexpr double kT[30] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306,
                                    2.262,  2.228, 2.201, 2.179, 2.160, 2.145, 2.131, 2.120,
                                    2.110,  2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
                                    2.060,  2.056, 2.052, 2.048, 2.045, 2.042};
  const size_t n = v.size();
  if (n < 2) return INFINITY;
  double mean = 0, ss = 0;
  for (double x : v) mean += x / static_cast<double>(n);
  for (double x : v) ss += (x - mean) * (x - mean);
  const double sd = std::sqrt(ss / static_cast<double>(n - 1));
  const double t = n - 1 <= 30 ? kT[n - 2] : 1.96;
  return t * sd / std::sqrt(static_cast<double>(n));
}

// 3 (with one line) when |rel| exceeds max_gap (< 0: no limit), else 0.
int gap_exit_code(double rel, double max_gap) {
  if (max_gap >= 0 && !(std::fabs(rel) <= max_gap)) {
    std::fprintf(stderr,
                 "dodont-simbus-compare: |gap| %.2f%% of the env return exceeds --max-gap %.2f%%\n",
                 100.0 * std::fabs(rel), 100.0 * max_gap);
    return 3;
  }
  return 0;
}

// A skill's return is an expectation over reset states; one episode of a lively skill is
// chaotic (the env alone moves by tens of % when it observes 2 ms late), so a gap is best
// judged on the mean over several. Prints a line per episode, the means and the gap line.
int mean_over_episodes(dodont::simbus::ReturnGapOptions o, int episodes, double max_gap) {
  double env = 0, delayed = 0, bus = 0;
  std::vector<double> d_env, d_late;  // per episode: bus - env, bus - env 2 ms late
  uint64_t violations = 0, fallback = 0;
  for (int done = 1; done <= episodes; ++done) {
    const uint64_t seed = o.reset_seed;
    dodont::simbus::ReturnGapResult r;
    std::string error;
    if (!dodont::simbus::compare_returns(o, &r, &error)) {
      std::fprintf(stderr, "dodont-simbus-compare: reset seed %llu: %s\n",
                   static_cast<unsigned long long>(seed), error.c_str());
      return 1;
    }
    ++o.reset_seed;
    env += r.env_return;
    d_env.push_back(r.bus_return - r.env_return);
    d_late.push_back(r.bus_return - r.env_delayed_return);
    delayed += r.env_delayed_return;
    bus += r.bus_return;
    violations += r.violations;
    fallback += r.fallback_steps;
    std::printf(
        "episode %d, reset seed %llu: env %.4f (2 ms late %.4f), bus %.4f, gap %+.2f%%, torso x "
        "env %+.3f bus %+.3f m\n",
        done, static_cast<unsigned long long>(seed), r.env_return, r.env_delayed_return,
        r.bus_return, r.env_return != 0 ? 100.0 * r.gap() / std::fabs(r.env_return) : 0.0,
        r.distance_env, r.distance_bus);
  }
  env /= episodes;
  delayed /= episodes;
  bus /= episodes;
  std::printf(
      "mean over %d episodes: trainer env %.4f, trainer env observing 2 ms late %.4f, bus %.4f; "
      "%llu limit violations, "
      "%llu fallback steps\n",
      episodes, env, delayed, bus, static_cast<unsigned long long>(violations),
      static_cast<unsigned long long>(fallback));
  const double rel = env != 0 ? (bus - env) / std::fabs(env) : INFINITY;
  // Paired by reset seed: the 95 % interval of the mean difference says whether the bus moves
  // the return beyond what the episodes' spread can tell.
  const double h_env = half_width_95(d_env), h_late = half_width_95(d_late);
  std::printf(
      "paired bus - env: %+.4f +- %.4f (95 %%, %+.2f%% +- %.2f%%); bus - env 2 ms late: %+.4f +- "
      "%.4f (%+.2f%% +- %.2f%%)\n",
      bus - env, h_env, 100.0 * (bus - env) / std::fabs(env), 100.0 * h_env / std::fabs(env),
      bus - delayed, h_late, 100.0 * (bus - delayed) / std::fabs(delayed),
      100.0 * h_late / std::fabs(delayed));
  std::printf("gap bus - env: %+.4f (%+.2f%% of the env return), mean of %d episodes\n", bus - env,
              100.0 * rel, episodes);
  return gap_exit_code(rel, max_gap);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "dodont-simbus-compare: one policy's return in the trainer env (cheetah; quadruped for a "
      "trained skill) and through "
      "dodont-run's live loop on the lockstep simbus (a synthetic policy, or a trained skill: "
      "--model ROBOT.ddnt --checkpoint CKPT --skill NAME|z1,z2,...)"};
  app.footer(
      "Both sides: observation q then qd of the profile's motors plus a fixed skill, position\n"
      "actions (q_des = limit centre + half range * a, the profile's default gains, clamped to\n"
      "t_max), 20 ms env steps, the cheetah run reward after every 10 ms control step. The env\n"
      "side uses the trainer's model at the simbus physics step (and, for reference, at its own\n"
      "10 ms step); the bus side exports the policy to 16x8 integers and runs the runner, the\n"
      "bridge and the emulated MIT firmware.\n"
      "Trained skill (--model and --checkpoint): the checkpoint's float policy on the trainer's\n"
      "observation (root joints included) and torque actions t = gear * a, clamped to the\n"
      "profile's torque limits, against the deployable on the bus, whose root state comes from\n"
      "the emulated body-state node. A quadruped checkpoint (runner.action_mode servo) runs the\n"
      "MJCF's filtered position servos in the env and computes them on the host on the bus\n"
      "(a torque to each of the 16 hinges every 2 ms); --task walk, run or upright.\n"
      "Exit 0 after printing, 1 on bad input or a failed run, 3\n"
      "when |gap| exceeds --max-gap.");
  dodont::simbus::ReturnGapOptions o;
  double physics_dt_us = 500, gain_ramp_ms = 0;
  bool verbose = false;
  std::string can_list, skill;
  double max_gap = -1;
  int episodes = 1;
  app.add_option("--profile", o.profile_path,
                 "robot profile (models/profiles/cheetah.json, quadruped.json)")
      ->required();
  app.add_option("--policy-seed", o.policy_seed, "seed of the random policy weights (default 1)");
  app.add_option("--policy-gain", o.policy_gain, "weight scale of the random policy (default 1.5)")
      ->check(CLI::Range(0.01, 100.0));
  app.add_option("--reset-seed", o.reset_seed, "trainer env reset seed of the episode (default 1)");
  app.add_option("--skill", skill,
                 "the skill: NAME (of the model's runner.skill_names) or z1,z2,... "
                 "(--skill=-0.6,0.8 for a leading minus; default 0.6,-0.8)");
  app.add_option("--model", o.model_path, "trained deployable (dodont-export quantize)");
  app.add_option("--checkpoint", o.checkpoint_path, "the float checkpoint it was exported from");
  app.add_option("--task", o.task, "trained: the reward summed, run | run_backward | flip (run)");
  app.add_option("--max-gap", max_gap,
                 "exit 3 when |bus - env| exceeds this fraction of |env return| (0.02 = 2 %)")
      ->check(CLI::Range(0.0, 100.0));
  app.add_option("--episodes", episodes,
                 "episodes from consecutive reset seeds (from --reset-seed); the gap is of the "
                 "mean returns, with its 95 % interval (default 1)")
      ->check(CLI::Range(1, 1000));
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
  app.add_flag("--body-ideal", o.body_ideal,
               "body-state node without the profile's noise, bias and latency");
  app.add_option("--start-x", o.start_x,
                 "trained: torso x at the start, m (default: where the trainer's reset puts it)");
  app.add_option("--fault", o.faults,
                 "a simbus fault line (dodont-simbus --help), e.g. '1000 torn body'; repeatable: "
                 "prints when the motors were damped instead of requiring a full episode");
  app.add_flag("--env-only", o.env_only, "trained: print the env side only (choosing skills)");
  app.add_flag("--widen-body-ranges", o.widen_body_ranges,
               "trained: widen body_state field ranges the runner finds narrower than the "
               "model's input range (node and host alike; the fields are printed)");
  CLI11_PARSE(app, argc, argv);
  const bool trained = !o.model_path.empty() || !o.checkpoint_path.empty();
  if (!skill.empty()) {
    // A z vector when it parses as numbers, else a skill name (trained mode only).
    std::vector<double> z;
    bool numbers = true;
    for (size_t start = 0; numbers;) {
      const size_t comma = skill.find(',', start);
      const std::string tok = skill.substr(start, comma - start);
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(tok.c_str(), &end);
      numbers = !tok.empty() && end == tok.c_str() + tok.size() && errno == 0 && std::isfinite(v);
      if (numbers) z.push_back(v);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (numbers) {
      o.skill = z;
    } else if (trained) {
      o.skill_name = skill;
    } else {
      std::fprintf(stderr,
                   "dodont-simbus-compare: --skill '%s': expected z1,z2,... (a named skill needs "
                   "--model)\n",
                   skill.c_str());
      return 1;
    }
  }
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

  if (episodes > 1) {
    if (o.env_only || !o.faults.empty()) {
      std::fprintf(stderr, "dodont-simbus-compare: --episodes takes no --env-only or --fault\n");
      return 1;
    }
    return mean_over_episodes(o, episodes, max_gap);
  }
  dodont::simbus::ReturnGapResult r;
  std::string error;
  if (!dodont::simbus::compare_returns(o, &r, &error)) {
    std::fprintf(stderr, "dodont-simbus-compare: %s\n", error.c_str());
    return 1;
  }
  std::string z_text;
  for (double v : r.skill) z_text += (z_text.empty() ? "" : ",") + std::to_string(v);
  if (trained) {
    std::printf(
        "episode: %d env steps, %d control-step rewards (%s %s), %s actions, trained "
        "skill %s (z %s), reset seed %llu, physics %.0f us%s\n",
        r.episode_steps, r.rewards, r.robot.c_str(), o.task.c_str(),
        r.servo ? "servo (the MJCF's position servos, computed on the host: a torque per hinge)"
                : "torque",
        o.skill_name.empty() ? "given" : o.skill_name.c_str(), z_text.c_str(),
        static_cast<unsigned long long>(o.reset_seed), physics_dt_us,
        r.has_safety ? ", safety scorer on the monitor" : "");
    for (const std::string& w : r.widened) {
      std::printf("body_state range widened for the model's input range: %s\n", w.c_str());
    }
    if (r.servo) {
      std::printf("trainer env: largest hinge torque of the servos %.1f N m (profile t_max %.0f)\n",
                  r.max_servo_torque, r.servo_t_max);
    } else {
      std::printf("trainer env without the profile's torque limits (as trained): return %.4f\n",
                  r.env_unclamped_return);
    }
  } else {
    std::printf(
        "episode: %d env steps, %d control-step rewards (cheetah run), %s actions, policy seed "
        "%llu, reset seed %llu, physics %.0f us\n",
        r.episode_steps, r.rewards, o.torque ? "torque" : "position",
        static_cast<unsigned long long>(o.policy_seed),
        static_cast<unsigned long long>(o.reset_seed), physics_dt_us);
  }
  std::printf("trainer env (float policy, %.0f us physics): return %.4f, torso x %+.3f m\n",
              physics_dt_us, r.env_return, r.distance_env);
  if (o.env_only) return 0;
  std::printf(
      "trainer env (float policy, %.0f us physics, observation 2 ms late as on the bus): "
      "return %.4f\n",
      physics_dt_us, r.env_delayed_return);
  std::printf("trainer env (float policy, native %g ms physics): return %.4f\n", r.native_dt_ms,
              r.env_native_return);
  std::printf(
      "bus (%s policy, dodont-run live loop, lockstep simbus, %s %s): return %.4f, torso x "
      "%+.3f m, %llu runner steps, %llu frames, %llu limit violations, %llu fallback steps\n",
      trained ? "deployable's" : "16x8", can_list.empty() ? "in-process" : "SocketCAN",
      can_list.empty() ? "bus" : can_list.c_str(), r.bus_return, r.distance_bus,
      static_cast<unsigned long long>(r.runner_steps), static_cast<unsigned long long>(r.frames),
      static_cast<unsigned long long>(r.violations),
      static_cast<unsigned long long>(r.fallback_steps));
  if (!o.faults.empty()) {
    std::fputs(r.events.c_str(), stdout);
    std::printf(
        "faults: live loop rc %d, final bridge state %s, body-state trips %llu, motors damped "
        "%s%.1f ms after the first fault's start\n",
        r.live_rc, r.final_state.c_str(), static_cast<unsigned long long>(r.body_trips),
        r.damped_after_ns < 0 ? "never (" : "", static_cast<double>(r.damped_after_ns) * 1e-6);
    return 0;
  }
  if (r.has_safety) {
    std::printf(
        "safety monitor: %llu fallback steps, first at runner step %lld (torso x %+.3f m); torso "
        "x start %+.3f, least %+.3f, end %+.3f m\n",
        static_cast<unsigned long long>(r.fallback_steps), static_cast<long long>(r.trip_step),
        r.x_at_trip, r.x_start_bus, r.x_min_bus, r.x_end_bus);
  }
  std::printf("runner step us: live mean %.1f median <= %lld max %.1f, back to back mean %.2f\n",
              static_cast<double>(r.step_live_mean_ns) * 1e-3,
              static_cast<long long>(r.step_live_p50_us),
              static_cast<double>(r.step_live_max_ns) * 1e-3,
              static_cast<double>(r.step_b2b_mean_ns) * 1e-3);
  const double rel = r.env_return != 0 ? r.gap() / std::fabs(r.env_return) : INFINITY;
  if (trained) {
    std::printf("gap bus - env: %+.4f (%+.2f%% of the env return); max |a| %.3f\n", r.gap(),
                100.0 * rel, r.max_abs_action);
  } else {
    std::printf(
        "gap bus - env: %+.4f (%+.2f%% of the env return); max |a| %.3f; exporter "
        "held-out max |da| %.5f\n",
        r.gap(), r.env_return != 0 ? 100.0 * r.gap() / r.env_return : 0.0, r.max_abs_action,
        r.export_action_error);
  }
  return gap_exit_code(rel, max_gap);
}
