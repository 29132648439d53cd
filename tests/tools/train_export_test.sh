#!/usr/bin/env bash
# train_export_test.sh BIN WORK: the trainer's checkpoint through the exporter as a user chains
# them: dodont-train skills (point mass, 2 epochs) -> dodont-export quantize with a separately
# made safety scorer and named skills -> dodont-inspect shows the robot host's metadata.
set -uo pipefail
bin=$1 work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fails=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fails=$((fails + 1)); fi; }
"$bin/dodont-train" skills --env point --epochs 2 --seed 3 --set phi_width=64 --set sac_width=64 --out run >train.txt 2>&1
check "training writes a checkpoint and calibration" "[ -s run/checkpoint.dodont ] && [ -s run/calibration.dodont ]"
"$bin/dodont-export" synth --graph safety --arch mlp:8-16-1 --seed 2 -o safety.ckpt >/dev/null
echo '{"right": [1, 0, 0, 0], "up": [0, 1, 0, 0]}' >skills.json
"$bin/dodont-export" quantize run/checkpoint.dodont safety.ckpt --calib run/calibration.dodont \
  --skills skills.json -o robot.ddnt >export.txt 2>&1
check "policy, phi and safety export together" "grep -q \"graph 'safety'\" export.txt && grep -q 'wrote robot.ddnt' export.txt"
"$bin/dodont-inspect" robot.ddnt >inspect.txt 2>&1
check "observation names and units" "grep -q 'runner.observation = \[\"q:x\", \"q:y\", \"qd:x\", \"qd:y\"\]' inspect.txt && grep -q 'runner.observation_unit = \[\"m\", \"m\", \"m/s\", \"m/s\"\]' inspect.txt"
check "actions, their mode and scale" "grep -q 'runner.action = \[\"x\", \"y\"\]' inspect.txt && grep -q 'runner.action_mode = \"torque\"' inspect.txt && grep -q 'runner.action_scale_nm = \[2, 2\]' inspect.txt"
check "control period and skill dimension" "grep -q 'runner.period_ns = 20000000' inspect.txt && grep -q 'runner.skill_dim = 4' inspect.txt"
check "named skills" "grep -q 'runner.skill_names = \[\"right\", \"up\"\]' inspect.txt"
check "safety threshold" "grep -q 'runner.safety_threshold = 0.5' inspect.txt"
check "training-only keys are not carried" "! grep -q 'dodont.train.config\|dodont.train.adam' inspect.txt && grep -q 'dodont.train.env = \"point_mass\"' inspect.txt"
check "the deployable passes its self-test" "'$bin/dodont-inspect' --self-test robot.ddnt | grep -q 'self-test: pass'"
echo '{"right": [1, 0]}' >short.json
check "named skills of the wrong dimension: one clear error" "! '$bin/dodont-export' quantize run/checkpoint.dodont --calib run/calibration.dodont --skills short.json -o bad.ddnt 2>err.txt && [ \$(wc -l <err.txt) -eq 1 ] && grep -q 'runner.skills has 2 values' err.txt && [ ! -e bad.ddnt ]"
check "a checkpoint given twice: one clear error" "! '$bin/dodont-export' quantize run/checkpoint.dodont run/checkpoint.dodont --calib run/calibration.dodont -o bad.ddnt 2>err.txt && [ \$(wc -l <err.txt) -eq 1 ] && grep -q 'is also in' err.txt"
check "the same graph calibrated twice: one clear error" "! '$bin/dodont-export' quantize run/checkpoint.dodont --calib run/calibration.dodont --calib run/calibration.dodont -o bad.ddnt 2>err.txt && [ \$(wc -l <err.txt) -eq 1 ] && grep -q 'calibrated by an earlier' err.txt"
"$bin/dodont-train" calibrate run/checkpoint.dodont --from run/calibration.dodont --rollouts 8 --rows 300 -o calib2.dodont >calibrate.txt 2>&1
check "calibrate appends rollout rows to the run's" "grep -q 'calib2.dodont: 4300 rows (4000 from run/calibration.dodont, 300 from 8 rollouts, seed 3)' calibrate.txt"
"$bin/dodont-export" quantize run/checkpoint.dodont --calib calib2.dodont -o rollouts.ddnt --report rollouts.json >export2.txt 2>&1
check "dodont-export reads the rollout calibration (860 held-out rows of 4300)" "grep -q \"graph 'policy' (16x8[+16x]*, 860 held-out rows)\" export2.txt && grep -q 'wrote rollouts.ddnt' export2.txt"
check "the report names each policy layer's precision" "python3 -c 'import json,sys; g=json.load(open(\"rollouts.json\"))[\"graphs\"][0]; sys.exit(not (g[\"graph\"] == \"policy\" and len(g[\"precision\"]) >= 2 and all(p[\"precision\"] in (\"16x8\", \"16x16\") for p in g[\"precision\"])))'"
check "calibrate on a file that is no skills checkpoint: one clear error, nothing written" "! '$bin/dodont-train' calibrate safety.ckpt -o bad.dodont 2>err.txt && [ \$(wc -l <err.txt) -eq 1 ] && grep -q 'not a skills checkpoint' err.txt && [ ! -e bad.dodont ]"
echo "$((15 - fails)) passed, $fails failed"
[ $fails -eq 0 ]
