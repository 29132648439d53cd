#!/usr/bin/env bash
# train_export_test.sh BIN WORK: the trainer's checkpoint through the exporter as a user chains
# them: dodont-train skills (point mass, 2 epochs) -> dodont-export quantize with a separately
# made safety scorer and named skills -> dodont-inspect shows the robot host's metadata.
set -uo pipefail
bin=$1 work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fails=0 passes=0
check() {
  if eval "$2"; then echo "ok: $1"; passes=$((passes + 1)); else echo "FAIL: $1"; fails=$((fails + 1)); fi
}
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
check "the deployable passes its self-test" "'$bin/dodont-inspect' --self-test robot.ddnt >selftest.txt && grep -q 'self-test: pass' selftest.txt"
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
# The instruction network itself: trained on videos with --calib-out, exported with its report.
"$bin/dodont-render" --env point_mass --controller move-right --episodes 3 --max-steps 60 --seed 100 --out do >/dev/null 2>&1
"$bin/dodont-render" --env point_mass --controller move-left --episodes 3 --max-steps 60 --seed 200 --out dont >/dev/null 2>&1
check "instruction with --calib-out into a missing folder: one clear error before training, nothing written" "! '$bin/dodont-train' instruction --do do --dont dont --out pm.ddnt --calib-out nodir/pm.calib 2>err.txt && [ \$(wc -l <err.txt) -eq 1 ] && grep -q 'folder nodir does not exist' err.txt && [ ! -e pm.ddnt ]"
"$bin/dodont-train" instruction --do do --dont dont --val-fraction 0.34 --epochs 2 --epoch-pairs 4096 --batch 128 \
  --out pm.ddnt --calib-out pm.calib >instruction.txt 2>&1
check "instruction writes its calibration pairs, report rows from the held-out videos" "grep -q 'wrote pm.calib (1000 calibration pairs; every fifth, the exporter.s report rows, from the held-out videos)' instruction.txt"
"$bin/dodont-export" quantize pm.ddnt --calib pm.calib -o instruction.ddnt --report instruction.json >export3.txt 2>&1
check "the trained instruction network exports as an 8x8 graph on 200 held-out pairs" "grep -q \"graph 'instruction' (8x8, 200 held-out rows)\" export3.txt && grep -q 'wrote instruction.ddnt' export3.txt"
check "its report: decision agreement >= 99 % and an AUC within 0.005 of the float network's" "python3 -c 'import json,sys; d=json.load(open(\"instruction.json\"))[\"graphs\"][0][\"decision\"]; sys.exit(not (d[\"agreement\"] >= 0.99 and d[\"auc_drop\"] <= 0.005 and d[\"auc_float\"] > 0.9 and 0 < d[\"auc_float_at_output_steps\"] <= 1))'"
check "the exported instruction network passes its self-test" "'$bin/dodont-inspect' --self-test instruction.ddnt >selftest2.txt && grep -q 'self-test: pass' selftest2.txt"
# The state scorer distilled from it, with its own calibration transitions.
"$bin/dodont-train" distill --instruction pm.ddnt --env point_mass --data do dont --epochs 5 \
  --out scorer.ddnt --calib-out scorer.calib >distill.txt 2>&1
check "distill writes calibration transitions, report rows from held-out trajectories" "grep -q 'wrote scorer.calib (4000 calibration transitions; every fifth, the exporter.s report rows, from the held-out trajectories)' distill.txt"
"$bin/dodont-export" quantize scorer.ddnt --calib scorer.calib -o scorer_robot.ddnt --report scorer.json >export4.txt 2>&1
check "the distilled scorer exports (16x8) with agreement and AUC on 800 held-out transitions" "grep -q \"graph 'safety' (16x8, 800 held-out rows)\" export4.txt && python3 -c 'import json,sys; d=json.load(open(\"scorer.json\"))[\"graphs\"][0][\"decision\"]; sys.exit(not (d[\"agreement\"] >= 0.99 and \"auc_int\" in d))'"
echo "$passes passed, $fails failed"
[ $fails -eq 0 ]
