#!/usr/bin/env bash
# export_cli_test.sh BIN WORK: dodont-export as a user runs it: synth -> quantize -> inspect
# --self-test; bad inputs give one line on stderr and a non-zero exit and leave files alone.
set -uo pipefail
bin=$1 work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fails=0
check() { if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fails=$((fails + 1)); fi; }
one_line_error() {  # command... : non-zero exit and exactly one stderr line
  "$@" >/dev/null 2>err.txt; local rc=$?
  [ $rc -ne 0 ] && [ "$(wc -l <err.txt)" -eq 1 ] && grep -q '^dodont-export: ' err.txt
}
"$bin/dodont-export" synth --graph policy --arch mlp:40-64-64-6 --skill-dim 4 --seed 7 -o p.ckpt --calib-out p.calib >/dev/null
check "synth writes a checkpoint and calibration" "[ -s p.ckpt ] && [ -s p.calib ]"
"$bin/dodont-export" quantize p.ckpt --calib p.calib -o p.ddnt --report r.json >table.txt
check "quantize exits 0 and reports pass" "grep -q 'accuracy: pass' table.txt"
check "the JSON report says pass" "grep -q '\"pass\": true' r.json"
check "the deployable passes its self-test" "'$bin/dodont-inspect' --self-test p.ddnt | grep -q 'self-test: pass'"
cp p.ddnt before.ddnt
check "a checkpoint as calibration is one clear error" "one_line_error '$bin/dodont-export' quantize p.ckpt --calib p.ckpt -o p.ddnt"
check "a missing checkpoint is one clear error" "one_line_error '$bin/dodont-export' quantize nothing.ckpt --calib p.calib -o p.ddnt"
head -c 1000 p.ckpt >trunc.ckpt
check "a truncated checkpoint is one clear error" "one_line_error '$bin/dodont-export' quantize trunc.ckpt --calib p.calib -o p.ddnt"
check "a failed accuracy check is one clear error" "one_line_error '$bin/dodont-export' quantize p.ckpt --calib p.calib -o p.ddnt --max-action-error 0.0000001"
check "failures leave the existing model untouched" "cmp -s p.ddnt before.ddnt"
check "a bad architecture is one clear error" "one_line_error '$bin/dodont-export' synth --arch mlp:x-3 -o q.ckpt"
check "an unknown graph is one clear error" "one_line_error '$bin/dodont-export' synth --graph legs --arch mlp:3-3 -o q.ckpt"
check "no stray files" "[ ! -e q.ckpt ] && ! ls ./*.tmp.* >/dev/null 2>&1"
echo "$((12 - fails)) passed, $fails failed"
[ $fails -eq 0 ]
