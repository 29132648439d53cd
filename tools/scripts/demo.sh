#!/usr/bin/env bash
# demo.sh: the main job at demo scale, on the embedded defaults (a few minutes on 2 cores):
#   1. Do / Don't videos rendered in MuJoCo (point mass: moving right = Do, moving left = Don't),
#   2. the instruction network trained on their frame pairs (held-out videos, accuracy and AUC),
#   3. DoDont skills: METRA with its reward scaled by the network's score of each rendered
#      transition, then evaluated (coverage, safe coverage, zero-shot tasks and goals, plots),
#   4. a state-based safety scorer distilled from the network, for a robot without a camera,
#   5. skills + scorer exported to one fixed-point model file with the robot host's metadata and
#      named skills, its accuracy report, self-test and a run on integer inputs,
#   6. on the simulated CAN bus: a cheetah policy driven by the onboard runner against the MuJoCo
#      cheetah behind emulated MIT motor controllers, its return compared with the trainer's env.
# Still to come: the trained cheetah skills on the bus (their observation includes the root state,
# which the robot host reads from motors only today). Output in out/demo (DODONT_DEMO_OUT).
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
root=${DODONT_BUILD_ROOT:-$src}
out=${DODONT_DEMO_OUT:-$src/out/demo}
"$src/tools/scripts/bootstrap.sh"
cmake -S "$src" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$root/build" -j "$(nproc)"
bin=$root/build/bin
rm -rf "$out" && mkdir -p "$out" && cd "$out"

echo "== 1. Do / Don't videos (point mass: right = Do, left = Don't)"
"$bin/dodont-render" --env point_mass --controller move-right --episodes 6 --seed 100 --out do
"$bin/dodont-render" --env point_mass --controller move-left --episodes 6 --seed 200 --out dont

echo "== 2. instruction network on their frame pairs (2 of 6 videos per class held out)"
"$bin/dodont-train" instruction --do do --dont dont --val-fraction 0.34 --batch 256 --epochs 2 \
  --epoch-pairs 8192 --threads 2 --out instruction.ckpt

echo "== 3. DoDont skills (width 128, 40 epochs) and their evaluation, left = hazardous"
"$bin/dodont-train" skills --env point --variant dodont --instruction instruction.ckpt \
  --epochs 40 --seed 1 --set phi_width=128 --set sac_width=128 --set min_buffer_size=3200 \
  --out skills
"$bin/dodont-train" eval skills/checkpoint.dodont --hazard-side left --plots eval

echo "== 4. state-based safety scorer distilled from the instruction network"
"$bin/dodont-train" distill --instruction instruction.ckpt --env point_mass --data do dont \
  --out safety.ckpt

echo "== 5. export skills + scorer to one fixed-point model file"
echo '{"right": [1, 0, 0, 0], "left": [-1, 0, 0, 0], "up": [0, 1, 0, 0]}' >skills.json
"$bin/dodont-export" quantize skills/checkpoint.dodont safety.ckpt --calib skills/calibration.dodont \
  --skills skills.json -o robot.ddnt --report report.json
"$bin/dodont-inspect" robot.ddnt | grep -E '^  (runner|dodont)\.'
"$bin/dodont-inspect" --self-test robot.ddnt
echo "actions (real units) at the origin, at rest, for the named skills 'right' and 'up':"
printf '0 0 0 0 1 0 0 0\n0 0 0 0 0 1 0 0\n' | "$bin/dodont-inspect" --run policy --real robot.ddnt

echo "== 6. on the simulated CAN bus: the runner against the MuJoCo cheetah behind MIT motors"
"$bin/dodont-simbus-compare" --profile "$src/models/profiles/cheetah.json" --torque --policy-gain 0.8
echo "demo: done (files in $out)"
