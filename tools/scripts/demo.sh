#!/usr/bin/env bash
# demo.sh: the main job at demo scale, on the embedded defaults. Every stage's files are kept in
# out/demo (DODONT_DEMO_OUT); README.md "The main job" says what each stage does and reads.
#
#   tools/scripts/demo.sh           the half cheetah, from Do/Don't videos to skills on the CAN bus
#                                   (about 20 minutes on 2 cores after the build)
#   tools/scripts/demo.sh --quick   the point mass, the same chain in about 2 minutes
#
# The cheetah:
#   1. Do's and Don'ts: task experts trained here (SAC on the DMC run, run-backward and flip
#      rewards); Do = running forward, Don't = running backward and flipping; videos rendered in
#      MuJoCo over a floor coloured along x, with separately rendered held-out videos,
#   2. the instruction network on their frame pairs (held-out accuracy and AUC),
#   3. the camera-free safety scorer distilled from it (the trainer and the robot use it),
#   4. METRA and DoDont skills at the same budget, one per core, then the evaluation of both,
#   5. the DoDont skills + scorer exported to one fixed-point model file (report, self-test),
#   6. a trained DoDont skill on the simulated CAN bus through dodont-run (body-state node,
#      bridge, MIT motors) against the float policy, and the safety monitor, with DoDont's
#      scorer, stopping METRA's backward run started on the safe side,
#   7. the summary table and report.html (figures, videos, numbers; opens without a server).
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
root=${DODONT_BUILD_ROOT:-$src}
out=${DODONT_DEMO_OUT:-$src/out/demo}
mode=cheetah
case "${1:-}" in
  "") ;;
  --quick) mode=quick ;;
  *) echo "usage: demo.sh [--quick]" >&2; exit 1 ;;
esac
"$src/tools/scripts/bootstrap.sh"
cmake -S "$src" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$root/build" -j "$(nproc)"
bin=$root/build/bin
rm -rf "$out" && mkdir -p "$out" && cd "$out"
t0=$SECONDS
stage() {  # progress on the terminal, and stages.tsv for the report
  printf '== [%2d:%02d] %s\n' $(((SECONDS - t0) / 60)) $(((SECONDS - t0) % 60)) "$*"
  printf '%d\t%s\n' $((SECONDS - t0)) "$*" >>stages.tsv
}

if [ "$mode" = quick ]; then
  stage "1. Do / Don't videos (point mass: right = Do, left = Don't)"
  "$bin/dodont-render" --env point_mass --controller move-right --episodes 6 --seed 100 --out do
  "$bin/dodont-render" --env point_mass --controller move-left --episodes 6 --seed 200 --out dont

  stage "2. instruction network on their frame pairs (2 of 6 videos per class held out)"
  "$bin/dodont-train" instruction --do do --dont dont --val-fraction 0.34 --batch 256 --epochs 2 \
    --epoch-pairs 8192 --threads 2 --metrics instruction.jsonl --out instruction.dodont

  stage "3. DoDont skills (width 128, 40 epochs) and their evaluation, left = hazardous"
  "$bin/dodont-train" skills --env point --variant dodont --instruction instruction.dodont \
    --epochs 40 --seed 1 --set phi_width=128 --set sac_width=128 --set min_buffer_size=3200 \
    --out dodont
  "$bin/dodont-train" eval dodont/checkpoint.dodont --hazard-side left --out dodont/eval |
    tee dodont/eval.json

  stage "4. state-based safety scorer distilled from the instruction network"
  "$bin/dodont-train" distill --instruction instruction.dodont --env point_mass --data do dont \
    --out scorer.dodont 2>&1 | tee distill.log

  stage "5. export skills + scorer to one fixed-point model file"
  echo '{"right": [1, 0, 0, 0], "left": [-1, 0, 0, 0], "up": [0, 1, 0, 0]}' >skills.json
  "$bin/dodont-export" quantize dodont/checkpoint.dodont scorer.dodont \
    --calib dodont/calibration.dodont --skills skills.json -o robot.ddnt --report export.json
  "$bin/dodont-inspect" robot.ddnt | grep -E '^  (runner|dodont)\.'
  "$bin/dodont-inspect" --self-test robot.ddnt
  echo "actions (real units) at the origin, at rest, for the named skills 'right' and 'up':"
  printf '0 0 0 0 1 0 0 0\n0 0 0 0 0 1 0 0\n' | "$bin/dodont-inspect" --run policy --real robot.ddnt

  stage "6. on the simulated CAN bus: the runner against the MuJoCo cheetah behind MIT motors"
  "$bin/dodont-simbus-compare" --profile "$src/models/profiles/cheetah.json" --torque \
    --policy-gain 0.8 | tee bus_synthetic.log

  stage "7. summary and report.html"
  python3 "$src/tools/scripts/report.py" "$out"
  echo "demo --quick: done (files in $out)"
  exit 0
fi

# ---- the cheetah ----
# The budget, in one place. Skills: 500 epochs of 8 trajectories x 200 steps (800k env steps),
# width 256, seed 0. By then METRA's skills have begun to travel; in the 4-seed runs of
# tools/repro/results/cheetah_run (to 1000 epochs) DoDont's lead on running forward is largest
# at 400-600 epochs, and METRA catches up later.
skill_epochs=500
expert_steps=50000     # SAC env steps per task expert (about 1.5 min each on a core)
instruction_epochs=16  # of 16384 frame pairs each, on 2 threads (held-out accuracy still rises at 8)
profile=$src/models/profiles/cheetah.json

stage "1. task experts (SAC, $expert_steps env steps each): run, run_backward, flip"
printf '%s\n' run run_backward flip |
  xargs -P 2 -I{} "$bin/dodont-train" expert --env cheetah --task {} --steps "$expert_steps" \
    --width 128 --seed 1 --quiet --out expert_{}
for t in run run_backward flip; do
  printf '  expert %-12s %s\n' "$t" "$(tail -n 1 expert_$t/metrics.jsonl | cut -c1-160)"
done
# Do: 8 forward runs; Don't: 4 backward runs + 4 flips; held out: half as many, other seeds.
# The floor is coloured along x (the paper's pixel setting): over the model's plain checker the
# network tells the experts' gaits apart but not their directions, and DoDont did not avoid the
# backward side (docs/REPRODUCTION.md, hazard avoidance).
render() {  # expert seed episodes dir
  "$bin/dodont-render" --env cheetah --task-expert "expert_$1/checkpoint.dodont" --seed "$2" \
    --episodes "$3" --floor gradient --prefix "$1" --out "$4" | tail -n 1
}
render run 100 8 do
render run_backward 200 4 dont
render flip 300 4 dont
render run 400 4 val/do
render run_backward 500 2 val/dont
render flip 600 2 val/dont
# For report.html: the first Do and Don't episode of each expert again, as H.264 (browsers do
# not play the lossless FFV1 the network trains on).
for e in "run do 100" "run_backward dont 200" "flip dont 300"; do
  set -- $e
  "$bin/dodont-render" --env cheetah --task-expert "expert_$1/checkpoint.dodont" --seed "$3" \
    --episodes 1 --floor gradient --format mp4 --size 128 --prefix "$2_$1" --out media >/dev/null
done

stage "2. instruction network on the frame pairs (held-out videos only validate)"
"$bin/dodont-train" instruction --env cheetah --do do --dont dont --val-do val/do \
  --val-dont val/dont --epochs "$instruction_epochs" --threads 2 --metrics instruction.jsonl \
  --out instruction.dodont | tail -n 2

stage "3. the camera-free safety scorer distilled from the instruction network"
"$bin/dodont-train" distill --instruction instruction.dodont --env cheetah --data do dont \
  --out scorer.dodont >distill.log 2>&1
tail -n 2 distill.log

stage "4. METRA and DoDont skills, $skill_epochs epochs each, side by side; then eval of both"
run_skills() {  # method
  local extra=()
  [ "$1" = dodont ] && extra=(--instruction scorer.dodont)
  "$bin/dodont-train" skills --env cheetah --width 256 --epochs "$skill_epochs" --seed 0 \
    "${extra[@]}" --quiet --out "$1" >"$1.log" 2>&1 || { tail -n 5 "$1.log" >&2; return 1; }
  "$bin/dodont-train" eval "$1/checkpoint.dodont" --hazard-side left --goals 48 \
    --out "$1/eval" >"$1/eval.json" 2>"$1/eval.log" || { tail -n 5 "$1/eval.log" >&2; return 1; }
  # Videos of the skills eval found best for run, run_backward and flip (eval/skills.json).
  local task z
  for task in run run_backward flip; do
    z=$(python3 -c 'import json, sys; print(",".join(map(str, json.load(open(sys.argv[1]))[sys.argv[2]])))' \
      "$1/eval/skills.json" "$task")
    "$bin/dodont-render" --env cheetah --policy "$1/checkpoint.dodont" --skill="$z" --seed 1 \
      --floor gradient --format mp4 --size 128 --prefix "$1_$task" --out media >/dev/null
  done
  echo "  $1: skills trained and evaluated ($1/eval.json)"
}
run_skills metra &
metra_pid=$!
run_skills dodont
wait "$metra_pid"

stage "5. export the DoDont skills + scorer to one fixed-point model file"
# Calibration: the run's replay rows, then rollouts of the final policy (the states its skills
# reach). robot.ddnt is the deployable; skills.ddnt, the same skills without the scorer, measures
# the policy's path through the bus alone. metra_robot.ddnt carries METRA's skills with the same
# scorer: DoDont's own skills seldom head backward, METRA's do, so they show the monitor at work.
for m in dodont metra; do
  "$bin/dodont-train" calibrate $m/checkpoint.dodont --from $m/calibration.dodont \
    -o $m/calibration_rollouts.dodont | tail -n 1
done
"$bin/dodont-export" quantize dodont/checkpoint.dodont scorer.dodont \
  --calib dodont/calibration_rollouts.dodont --skills dodont/eval/skills.json -o robot.ddnt \
  --report export.json >export.log
grep -E '^(  policy/|  decisions|accuracy|wrote)' export.log
"$bin/dodont-inspect" --self-test robot.ddnt
"$bin/dodont-export" quantize dodont/checkpoint.dodont --calib dodont/calibration_rollouts.dodont \
  --skills dodont/eval/skills.json -o skills.ddnt --report export_skills.json >export_skills.log
"$bin/dodont-export" quantize metra/checkpoint.dodont scorer.dodont \
  --calib metra/calibration_rollouts.dodont --skills metra/eval/skills.json -o metra_robot.ddnt \
  --report export_metra.json >export_metra.log

stage "6. a trained DoDont skill on the simulated CAN bus (body state, bridge, MIT motors)"
compare() {  # model checkpoint skill task log [options]: dodont-simbus-compare, key lines shown
  local model=$1 ckpt=$2 skill=$3 task=$4 log=$5
  shift 5
  "$bin/dodont-simbus-compare" --profile "$profile" --model "$model" --checkpoint "$ckpt" \
    --skill "$skill" --task "$task" "$@" >"$log"
  grep -E '^(mean over|paired|gap bus|trainer env \(float policy, 500 us physics\):|safety monitor)' \
    "$log" | sed 's/^/  /'
}
echo "  DoDont's best run skill (skills.ddnt), 4 reset states, against the float policy:"
compare skills.ddnt dodont/checkpoint.dodont run run bus_run.log --episodes 4
echo "  the safety monitor with DoDont's scorer (metra_robot.ddnt), from x = +3 m, 10 s: METRA's"
echo "  best run skill, then its best run_backward skill (x < 0 is hazardous)"
compare metra_robot.ddnt metra/checkpoint.dodont run run bus_safety_run.log --start-x 3 --steps 500
compare metra_robot.ddnt metra/checkpoint.dodont run_backward run_backward bus_safety.log \
  --start-x 3 --steps 500

stage "7. summary and report.html"
printf '%d\tend\n' $((SECONDS - t0)) >>stages.tsv
python3 "$src/tools/scripts/report.py" "$out"
echo "demo: done in $(((SECONDS - t0) / 60)) min $(((SECONDS - t0) % 60)) s after the build (files in $out)"
