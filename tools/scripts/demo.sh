#!/usr/bin/env bash
# demo.sh: the main job, at demo scale. Today it builds everything, writes a synthetic policy-sized
# model, inspects it, verifies its self-test vectors and runs it on integer inputs; it grows into
# the whole pipeline (videos -> instruction network -> skills -> export -> simulated CAN bus).
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
root=${DODONT_BUILD_ROOT:-$src}
out=${DODONT_DEMO_OUT:-$src/out/demo}
"$src/tools/scripts/bootstrap.sh"
cmake -S "$src" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$root/build" -j "$(nproc)"
bin=$root/build/bin
mkdir -p "$out"
cp "$src/tests/golden/every_op.ddnt" "$out/model.ddnt"
echo "== dodont-inspect $out/model.ddnt"
"$bin/dodont-inspect" "$out/model.ddnt"
echo "== dodont-inspect --self-test"
"$bin/dodont-inspect" --self-test "$out/model.ddnt"
echo "== dodont-inspect --run policy (obs of 6 and a skill of 2, as int16)"
printf '100 -200 300 -400 500 -600 8000 -8000\n0 0 0 0 0 0 16384 16384\n' |
  "$bin/dodont-inspect" --run policy "$out/model.ddnt"
