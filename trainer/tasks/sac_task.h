// Plain SAC on an extrinsic reward, for the two jobs that are not skill discovery: the task
// expert (`dodont-train expert`: env actions, a task reward; makes Do videos) and the hierarchical
// goal controller (`dodont-train controller`: a skill z every K env steps, the goal reward).
// One loop serves both; a SacProblem says what an action and a reward are.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "dodont/model_writer.h"
#include "dodont/runtime.h"
#include "metra/replay_buffer.h"
#include "sac/sac.h"
#include "sac/sac_config.h"

namespace dodont::tasks {

// Episodes of observations, actions in [-1, 1]^A and rewards.
class SacProblem {
 public:
  virtual ~SacProblem() = default;
  virtual int obs_dim() const = 0;
  virtual int action_dim() const = 0;
  // Starts an episode; the observation stays valid until the next call.
  virtual std::span<const float> reset(uint64_t seed) = 0;
  // Applies one action. *terminal: the episode ended in a state with no future (no bootstrap);
  // *last: the episode is over (time limit or terminal).
  virtual std::span<const float> step(std::span<const float> action, double* reward, bool* terminal,
                                      bool* last) = 0;
  // Names and values of per-episode figures beyond the return (e.g. success, final distance),
  // valid after the last step of an episode.
  virtual std::vector<std::pair<std::string, double>> episode_figures() const { return {}; }
};

struct SacTaskConfig {
  int64_t steps = 200000;  // agent steps (env steps for the expert, skill choices for a controller)
  int64_t warmup = 5000;   // uniformly random actions before the first update
  int updates_per_step = 1;
  int batch_size = 256;
  int64_t buffer_capacity = 1000000;
  int64_t eval_every = 10000;  // agent steps between deterministic evaluations
  int eval_episodes = 4;
  int64_t checkpoint_every = 50000;
  int threads = 1;
  uint64_t seed = 0;
  sac::SacConfig sac;
};

// Applies `key=value` (the --set flag): steps, warmup, updates_per_step, batch_size,
// buffer_capacity, eval_every, eval_episodes, checkpoint_every, width, lr, gamma, tau, alpha0,
// target_entropy_per_action_dim. Throws std::runtime_error "key: ..." for a bad key or value.
void apply_sac_task_value(const std::string& key, const std::string& value, SacTaskConfig* c);
// The command-line knobs `expert` and `controller` share, in this order: --set key=value pairs,
// then --steps, --width and --threads when non-zero, the seed, and a warm-up no longer than the
// run. Throws std::runtime_error naming the flag.
void apply_sac_task_args(const std::vector<std::string>& sets, int64_t steps, int width,
                         int threads, uint64_t seed, SacTaskConfig* c);
std::string describe(const SacTaskConfig& c);

struct SacTaskRun {
  std::string out_dir;  // checkpoint.dodont, replay-<steps>.dodont and metrics.jsonl go here
  bool quiet = false;
  bool resume = false;  // continue from out_dir/checkpoint.dodont (bit-identical to no stop)
  const volatile int* stop_flag = nullptr;  // polled after each episode: save and return
  std::string label = "sac";                // progress-line prefix
  std::string producer;                     // "dodont.producer" of the checkpoint
  // Adds the job's graphs and metadata to the checkpoint (every checkpoint_every steps at the end
  // of an episode, at the end and on stop); run_sac_task adds the training state and writes it.
  // The buffer holds the observations seen so far (calibration rows for the exporter).
  std::function<void(ModelWriter& w, const sac::Sac& sac, const metra::ReplayBuffer& buffer,
                     int64_t steps)>
      fill_checkpoint;
  // On resume: throws std::runtime_error(reason) when the checkpoint is of another job (another
  // env, task or skills).
  std::function<void(const Model& checkpoint)> check_resume;
};

// Trains SAC on `train` (evaluating on `eval`, a separate instance so evaluation does not disturb
// the training episode) and returns the mean return of the last evaluation. Training ends at the
// first episode end at or after c.steps, so every checkpoint falls between episodes and a resumed
// run (run.resume, with the same or a larger c.steps) continues exactly where it stopped.
double run_sac_task(SacProblem& train, SacProblem& eval, const SacTaskConfig& c,
                    const SacTaskRun& run);

// Mean return (and mean figures) of deterministic episodes with the current policy.
struct SacEvaluation {
  double mean_return = 0;
  std::vector<std::pair<std::string, double>> figures;
};
SacEvaluation evaluate_sac(sac::Sac& sac, SacProblem& problem, int episodes, uint64_t seed);

}  // namespace dodont::tasks
