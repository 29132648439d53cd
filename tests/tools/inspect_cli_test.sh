#!/usr/bin/env bash
# inspect_cli_test.sh BIN GOLDEN_DIR WORK: dodont-inspect as a user runs it: the summary, --self-test
# (pass, and the first mismatch on a damaged file), --run with integer and real inputs, bad input.
set -uo pipefail
bin=$1 golden=$2 work=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fails=0 total=0
check() { total=$((total + 1)); if eval "$2"; then echo "ok: $1"; else echo "FAIL: $1"; fails=$((fails + 1)); fi; }
one_line_error() { "$@" >/dev/null 2>err.txt </dev/null; local rc=$?; [ $rc -ne 0 ] && [ "$(wc -l <err.txt)" -eq 1 ] && grep -q '^dodont-inspect: ' err.txt; }
insp=$bin/dodont-inspect
"$insp" "$golden/every_op.ddnt" >summary.txt
check "the summary names graphs, ops and the arena" "grep -q \"graph 'safety' (integer): 18 ops\" summary.txt && grep -q 'arena: ' summary.txt && grep -q 'op10  conv2d' summary.txt"
check "--self-test passes on every golden model" "for f in policy_mlp cnn_scorer every_op; do '$insp' --self-test '$golden/'\$f.ddnt | grep -q 'self-test: pass' || exit 1; done"
check "--self-test passes with the reference kernels" "'$insp' --self-test --kernels reference '$golden/every_op.ddnt' | grep -q 'kernels reference'"
# damage one expected output byte and fix the CRC: the self-test must name the mismatch
python3 - "$golden/policy_mlp.ddnt" bad.ddnt <<'PY'
import struct, sys, zlib
b = bytearray(open(sys.argv[1], 'rb').read())
def crc32c(data):
    crc = 0xFFFFFFFF
    for x in data:
        crc ^= x
        for _ in range(8):
            crc = (crc >> 1) ^ (0x82F63B78 if crc & 1 else 0)
    return crc ^ 0xFFFFFFFF
b[-2] ^= 0x01  # the last tensor holds the expected self-test outputs
b[32:36] = b'\0\0\0\0'
b[32:36] = struct.pack('<I', crc32c(bytes(b)))
open(sys.argv[2], 'wb').write(b)
PY
"$insp" --self-test bad.ddnt >st.txt; rc=$?
check "--self-test fails non-zero and names the first mismatch" "[ $rc -ne 0 ] && grep -q 'self-test: FAIL: graph .policy. vector' st.txt"
out=$(printf '1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 100 -100\n' | "$insp" --run policy "$golden/policy_mlp.ddnt")
check "--run prints one line of integer outputs per input line" "[ \$(echo '$out' | wc -w) -eq 6 ]"
again=$(printf '1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 100 -100\n' | "$insp" --run policy --kernels reference "$golden/policy_mlp.ddnt")
check "--run gives the same outputs with the reference kernels" "[ '$out' = '$again' ]"
piped_error() {  # INPUT command...: non-zero exit, exactly one stderr line
  local input=$1; shift
  printf '%s\n' "$input" | "$@" >/dev/null 2>err.txt; local rc=$?
  [ $rc -ne 0 ] && [ "$(wc -l <err.txt)" -eq 1 ] && grep -q '^dodont-inspect: ' err.txt
}
check "too few values is one clear error" "piped_error '1 2 3' '$insp' --run policy '$golden/policy_mlp.ddnt' && grep -q 'expected 22 values, got 3\\|expected 22 values' err.txt"
check "an out-of-range integer is one clear error" "piped_error '40000 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0' '$insp' --run policy '$golden/policy_mlp.ddnt' && grep -q 'outside s16' err.txt"
check "a non-number is one clear error" "piped_error 'x 0 0' '$insp' --run policy '$golden/policy_mlp.ddnt' && grep -q 'not an integer' err.txt"
check "an unknown graph is one clear error listing the graphs" "one_line_error '$insp' --run phi '$golden/policy_mlp.ddnt' && grep -q 'it has: policy' err.txt"
check "--real without exported scales is one clear error" "one_line_error '$insp' --run policy --real '$golden/policy_mlp.ddnt'"
check "a missing file is one clear error" "one_line_error '$insp' nothing.ddnt"
head -c 100 "$golden/every_op.ddnt" >trunc.ddnt
check "a truncated file is one clear error" "one_line_error '$insp' trunc.ddnt && grep -q 'truncated' err.txt"
check "not a model file is one clear error" "one_line_error '$insp' '$golden/expected_hashes.txt'"
echo "$((total - fails)) passed, $fails failed"
[ $fails -eq 0 ]
