#!/usr/bin/env bash
# demo.sh: the main job at demo scale, on the embedded defaults. What exists today:
#   1. a cheetah-sized policy checkpoint (obs 18 + skill 2 -> 6 joint targets) with calibration data,
#   2. exported to a fixed-point model file with its accuracy report,
#   3. inspected, its self-test verified, and run on integer inputs.
# It grows into the whole pipeline (videos -> instruction network -> skills -> export -> skills
# running on a simulated CAN bus) as those parts land. Output in out/demo (DODONT_DEMO_OUT).
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
root=${DODONT_BUILD_ROOT:-$src}
out=${DODONT_DEMO_OUT:-$src/out/demo}
"$src/tools/scripts/bootstrap.sh"
cmake -S "$src" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$root/build" -j "$(nproc)"
bin=$root/build/bin
mkdir -p "$out"
echo "== 1. checkpoint: policy mlp 20-256-256-6 (18-D cheetah observation + 2-D skill)"
"$bin/dodont-export" synth --graph policy --arch mlp:20-256-256-6 --skill-dim 2 --seed 1 \
  -o "$out/policy.ckpt" --calib-out "$out/policy.calib"
echo "== 2. export to fixed point"
"$bin/dodont-export" quantize "$out/policy.ckpt" --calib "$out/policy.calib" -o "$out/policy.ddnt" \
  --report "$out/report.json"
echo "== 3. inspect, self-test, run"
"$bin/dodont-inspect" "$out/policy.ddnt" | grep -v '^ *[0-9]* \(policy\|selftest\)/'
"$bin/dodont-inspect" --self-test "$out/policy.ddnt"
echo "policy actions (real units) for a zero observation and two skills on the unit circle:"
zeros=$(printf '0 %.0s' $(seq 18))
printf '%s 0.7071 0.7071\n%s -0.7071 0.7071\n' "$zeros" "$zeros" |
  "$bin/dodont-inspect" --run policy --real "$out/policy.ddnt"
echo "demo: done (files in $out)"
