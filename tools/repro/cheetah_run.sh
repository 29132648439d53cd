#!/usr/bin/env bash
# cheetah_run.sh: the cheetah experiments (DoDont paper §5.3): METRA against DoDont at the same
# budget, every seed, two runs at a time (one per core). Resumable: each stage is skipped when its
# output exists, and a killed skill run resumes from its checkpoint.
#
#   tools/repro/cheetah_run.sh [OUT]   (default out/repro/cheetah_SCENARIO, _gradient appended)
#
# The run scenario's METRA and DoDont runs as a sweep, on this machine or a Slurm cluster:
# tools/repro/cheetah_run.sweep (tools/sweep/README.md).
#
# Environment: SCENARIO (run), SEEDS (default "0 1 2"), METHODS ("metra dodont"; hazard: "metra
# dodont oracle", oracle = METRA with the hand-written safe-side scorer; the ablations of §5.4:
# onevideo = DoDont with a scorer from one Do and one Don't video, onlydos = only Do's encouraged
# (p_hat floored at 0.5), additive = r + p_hat instead of r * p_hat, constraint = the delayed
# signal, p_hat bounding phi's latent step; phiweighted = Eq. 7 read literally, p_hat weighting
# phi's objective too), EPOCHS (1000),
# WIDTH (256), JOBS (2), BIN (build/bin), FLOOR (model; gradient: videos of the floor coloured
# along x, the paper's pixel setting, dodont-render --floor gradient). Two instances may share
# OUT when their METHODS differ (METRA needs no videos, so METHODS=metra and METHODS=dodont with
# JOBS=1 each keep both cores busy from the start). METRA runs do not depend on the scenario: a scenario's OUT may link to the
# metra_sN folders of another.
# Do = a run-forward task expert trained here (SAC on the DMC run reward), 16 videos; Don't, 16
# videos: SCENARIO=run (§5.3.1, Fig. 4 left) uniform random actions; SCENARIO=hazard (§5.3.2,
# left is hazardous) a run-backward expert, i.e. moving left; SCENARIO=flip (§5.3.3, unsafe
# behaviours) a flip expert (SAC on the DMC flip reward), as the paper's flipping videos. The
# pixel instruction network is distilled into a state scorer on the same trajectories, which
# DoDont uses at collection time (trainer/dodont/DESIGN.md says why). Every run is evaluated with
# left (x < 0) as the hazardous side.
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
scenario=${SCENARIO:-run}
case "$scenario" in run | hazard | flip) ;; *) echo "cheetah_run: SCENARIO must be run, hazard or flip" >&2; exit 1 ;; esac
floor=${FLOOR:-model}
case "$floor" in model | gradient) ;; *) echo "cheetah_run: FLOOR must be model or gradient" >&2; exit 1 ;; esac
suffix=""
[ "$floor" = gradient ] && suffix=_gradient
out=${1:-$src/out/repro/cheetah_$scenario$suffix}
bin=${BIN:-$src/build/bin}
seeds=${SEEDS:-0 1 2}
default_methods="metra dodont"
[ "$scenario" = hazard ] && default_methods="metra dodont oracle"
methods=${METHODS:-$default_methods}
epochs=${EPOCHS:-1000}
width=${WIDTH:-256}
jobs=${JOBS:-2}
mkdir -p "$out"
log() { echo "[$(date +%H:%M:%S)] cheetah_run: $*"; }

# 1. The Do's: a run-forward expert (87 s alone on a core), then its videos and random Don'ts.
needs_scorer=""  # only DoDont runs (and its ablations) need the videos and the scorer
for m in $methods; do
  case "$m" in
    metra | oracle) ;;
    dodont | onevideo | onlydos | additive | constraint | phiweighted) needs_scorer=1 ;;
    *) echo "cheetah_run: unknown method '$m'" >&2; exit 1 ;;
  esac
done
if [ -n "$needs_scorer" ] && [ ! -f "$out/expert/checkpoint.dodont" ]; then
  log "expert (SAC on cheetah run, 50000 steps)"
  "$bin/dodont-train" expert --env cheetah --task run --steps 50000 --width 128 --quiet \
    --out "$out/expert"
fi
if [ -n "$needs_scorer" ] && [ "$scenario" = hazard ] && [ ! -f "$out/expert_backward/checkpoint.dodont" ]; then
  log "expert (SAC on cheetah run_backward, 50000 steps)"
  "$bin/dodont-train" expert --env cheetah --task run_backward --steps 50000 --width 128 --quiet \
    --out "$out/expert_backward"
fi
if [ -n "$needs_scorer" ] && [ "$scenario" = flip ] && [ ! -f "$out/expert_flip/checkpoint.dodont" ]; then
  log "expert (SAC on cheetah flip, 50000 steps)"
  "$bin/dodont-train" expert --env cheetah --task flip --steps 50000 --width 128 --quiet \
    --out "$out/expert_flip"
fi
if [ -n "$needs_scorer" ] && [ ! -d "$out/videos/do" ]; then
  log "videos: 16 Do (expert), 16 Don't ($scenario)"
  "$bin/dodont-render" --env cheetah --task-expert "$out/expert/checkpoint.dodont" --episodes 16 \
    --seed 100 --floor "$floor" --out "$out/videos/do.tmp" >/dev/null
  if [ "$scenario" = hazard ]; then
    "$bin/dodont-render" --env cheetah --task-expert "$out/expert_backward/checkpoint.dodont" \
      --episodes 16 --seed 200 --floor "$floor" --out "$out/videos/dont.tmp" >/dev/null
  elif [ "$scenario" = flip ]; then
    "$bin/dodont-render" --env cheetah --task-expert "$out/expert_flip/checkpoint.dodont" \
      --episodes 16 --seed 200 --floor "$floor" --out "$out/videos/dont.tmp" >/dev/null
  else
    "$bin/dodont-render" --env cheetah --random --episodes 16 --seed 200 --floor "$floor" \
      --out "$out/videos/dont.tmp" >/dev/null
  fi
  mv "$out/videos/dont.tmp" "$out/videos/dont" && mv "$out/videos/do.tmp" "$out/videos/do"
fi
# 2. The instruction network on the videos, then the state scorer distilled from its soft p_hat.
if [ -n "$needs_scorer" ] && [ ! -f "$out/instruction.dodont" ]; then
  log "instruction network (20 epochs)"
  "$bin/dodont-train" instruction --env cheetah --do "$out/videos/do" --dont "$out/videos/dont" \
    --epochs 20 --threads 2 --metrics "$out/instruction.jsonl" --out "$out/instruction.dodont" \
    > "$out/instruction.log"
  tail -n 3 "$out/instruction.log"
fi
if [ -n "$needs_scorer" ] && [ ! -f "$out/scorer.dodont" ]; then
  log "distil the state scorer"
  "$bin/dodont-train" distill --instruction "$out/instruction.dodont" --env cheetah \
    --data "$out/videos/do" "$out/videos/dont" --out "$out/scorer.dodont" > "$out/distill.log"
  tail -n 2 "$out/distill.log"
fi

# The one-video ablation: the network sees the first Do and the first Don't video only and is
# validated on the other 15 of each; its scorer is distilled on the same 32 trajectories as
# DoDont's (distillation stands in for querying the network on the agent's frames).
case " $methods " in *" onevideo "*)
  if [ ! -f "$out/scorer_onevideo.dodont" ]; then
    log "instruction network and scorer from one Do and one Don't video"
    mkdir -p "$out/videos/one/do" "$out/videos/one/dont" "$out/videos/rest/do" "$out/videos/rest/dont"
    for c in do dont; do  # each video with its .camera.json and .csv, by file stem
      first=""
      for v in $(ls "$out/videos/$c"/*.mkv | sort); do
        stem=$(basename "$v" .mkv) dest=rest
        [ -z "$first" ] && first=$stem dest=one
        for f in "$out/videos/$c/$stem".*; do ln -sf "$f" "$out/videos/$dest/$c/"; done
      done
    done
    "$bin/dodont-train" instruction --env cheetah --do "$out/videos/one/do" --dont "$out/videos/one/dont" \
      --val-do "$out/videos/rest/do" --val-dont "$out/videos/rest/dont" --epochs 20 --threads 2 \
      --metrics "$out/instruction_onevideo.jsonl" --out "$out/instruction_onevideo.dodont" \
      > "$out/instruction_onevideo.log"
    tail -n 3 "$out/instruction_onevideo.log"
    "$bin/dodont-train" distill --instruction "$out/instruction_onevideo.dodont" --env cheetah \
      --data "$out/videos/do" "$out/videos/dont" --out "$out/scorer_onevideo.dodont" \
      > "$out/distill_onevideo.log"
    tail -n 2 "$out/distill_onevideo.log"
  fi ;;
esac

case " $methods " in *" oracle "*)
  [ -f "$out/oracle.dodont" ] ||
    "$bin/dodont-train" oracle --env cheetah --hazard-side left --out "$out/oracle.dodont" ;;
esac

# 3. Skill runs: each method per seed, JOBS at a time; then eval of each.
run_one() {  # method seed
  # xargs runs this in a fresh bash, which does not inherit set -e: without it a killed run
  # would still be marked done.
  set -euo pipefail
  local method=$1 seed=$2 dir="$out/$1_s$2"
  local extra=()
  case "$method" in
    dodont) extra=(--instruction "$out/scorer.dodont") ;;
    oracle) extra=(--instruction "$out/oracle.dodont") ;;
    onevideo) extra=(--instruction "$out/scorer_onevideo.dodont") ;;
    onlydos) extra=(--instruction "$out/scorer.dodont" --variant only-dos) ;;
    additive | constraint) extra=(--instruction "$out/scorer.dodont" --variant "$method") ;;
    phiweighted) extra=(--instruction "$out/scorer.dodont" --variant phi-weighted) ;;
  esac
  if [ ! -f "$dir/done" ]; then
    local resume=()
    [ -f "$dir/checkpoint.dodont" ] && resume=(--resume)
    "$bin/dodont-train" skills --env cheetah --width "$width" --epochs "$epochs" --seed "$seed" \
      "${extra[@]}" "${resume[@]}" --quiet --out "$dir" > "$dir.log" 2>&1
    touch "$dir/done"
  fi
  if [ ! -s "$dir/eval.json" ]; then
    "$bin/dodont-train" eval "$dir/checkpoint.dodont" --hazard-side left --goals 48 \
      --out "$dir/eval" > "$dir/eval.json.tmp" 2> "$dir/eval.log"
    mv "$dir/eval.json.tmp" "$dir/eval.json"
  fi
  mkdir -p "$out/results" && cp "$dir/eval.json" "$out/results/$1_s$2.json"
  "$src/tools/repro/report.py" curve "$dir/metrics.jsonl" "$out/results/$1_s$2.curve.csv"
  echo "[$(date +%H:%M:%S)] cheetah_run: $method seed $seed done"
}
export -f run_one
export out bin epochs width src
for s in $seeds; do for m in $methods; do printf '%s %s\n' "$m" "$s"; done; done |
  xargs -P "$jobs" -L 1 bash -c 'run_one "$0" "$1"'
log "all runs done: $out"
"$src/tools/repro/report.py" "$out/results" --md "$out/results/table.md" --svg
