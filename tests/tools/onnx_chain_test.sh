#!/usr/bin/env bash
# onnx_chain_test.sh SRC BIN WORK: a PyTorch policy onto the robot as a user chains it: torch.onnx
# export (tests/tools/onnx_models.py: a cheetah policy with its own normaliser) -> dodont-train
# layout (the cheetah's runner.* keys) -> dodont-export import / quantize -> dodont-run's live loop
# on the simulated bus (dodont-simbus-compare), within limits and close to the float policy in the
# trainer's env.
set -uo pipefail  # (a check never pipes into grep -q: an early exit would be a SIGPIPE failure)
src=$1 bin=$2 work=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fails=0 passes=0
check() {
  if eval "$2"; then echo "ok: $1"; passes=$((passes + 1)); else echo "FAIL: $1"; fails=$((fails + 1)); fi
}
/usr/bin/python3 "$src/tests/tools/onnx_models.py" models >models.txt 2>&1 || { cat models.txt; exit 1; }
"$bin/dodont-train" layout --env cheetah --skill-dim 2 -o layout.dodont >layout.txt 2>&1
check "layout: the cheetah's 18 observations and 6 torque actions" "grep -q '18 observation elements (q:rootx' layout.txt && grep -q '6 actions (torque), skill dimension 2' layout.txt"
"$bin/dodont-export" quantize models/cheetah.onnx layout.dodont --graph policy --calib models/obs_z.npy \
  -o direct.ddnt --report direct.json >direct.txt 2>&1
check "quantize MODEL.onnx LAYOUT --graph policy --calib X.npy: the runner's keys come along" "grep -q 'wrote direct.ddnt' direct.txt && '$bin/dodont-inspect' direct.ddnt >inspect.txt && grep -q 'runner.action_mode = \"torque\"' inspect.txt"
"$bin/dodont-export" import models/cheetah.onnx --graph policy --with layout.dodont -o policy.dodont >import.txt 2>&1
"$bin/dodont-export" quantize policy.dodont --graph policy --calib models/obs_z.npy -o robot.ddnt >export.txt 2>&1
check "import writes the float checkpoint; quantize takes it with .npy rows and --graph" "grep -q 'wrote policy.dodont (graph .policy., 1 input(s)' import.txt && grep -q 'wrote robot.ddnt' export.txt"
"$bin/dodont-simbus-compare" --profile "$src/models/profiles/cheetah.json" --model robot.ddnt \
  --checkpoint policy.dodont --skill=0.6,-0.8 --task run --episodes 2 >compare.txt 2>&1
rc=$?
cat compare.txt
check "the policy runs on the simulated bus: every command within the limits, no fallback" "[ $rc -eq 0 ] && grep -q '0 limit violations, 0 fallback steps' compare.txt"
check "bus and float env returns within 10 % of each other (2 episodes)" "python3 -c 'import re,sys; m=re.search(r\"gap bus - env: (\\S+) \\((\\S+)% of the env return\\)\", open(\"compare.txt\").read()); sys.exit(not (m and abs(float(m.group(2))) <= 10))'"
check "an ONNX model without --graph: one clear error" "! '$bin/dodont-export' quantize models/cheetah.onnx --calib models/obs_z.npy -o bad.ddnt 2>err.txt && [ \$(wc -l <err.txt) -eq 1 ] && grep -q 'needs --graph NAME' err.txt"
check "one .npy for a two-input graph: one clear error" "! '$bin/dodont-export' quantize models/policy.onnx --graph policy --calib models/obs.npy -o bad.ddnt 2>err.txt && [ \$(wc -l <err.txt) -eq 1 ] && grep -q 'has 2 inputs, 1 .npy' err.txt"
"$bin/dodont-export" onnx policy.dodont -o back.onnx >onnx.txt 2>&1
check "onnx out: the float checkpoint as an ONNX model that onnx's full check accepts" "grep -q \"wrote back.onnx (graph 'policy')\" onnx.txt && /usr/bin/python3 -c 'import onnx; onnx.checker.check_model(onnx.load(\"back.onnx\"), full_check=True)'"
check "onnx out of a deployable (integer graphs): one clear error" "! '$bin/dodont-export' onnx robot.ddnt -o bad.onnx 2>err.txt && [ \$(wc -l <err.txt) -eq 1 ] && grep -q 'integer graph' err.txt && [ ! -e bad.onnx ]"
echo "$passes passed, $fails failed"
[ $fails -eq 0 ]
