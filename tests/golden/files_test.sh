#!/usr/bin/env bash
# files_test.sh MAKE_GOLDEN SRC_DIR OUT_DIR: the committed golden models are what the builders write.
set -euo pipefail
make_golden=$1 src=$2 out=$3
mkdir -p "$out"
"$make_golden" "$out"
for f in policy_mlp.ddnt cnn_scorer.ddnt every_op.ddnt policy_mixed.ddnt policy_blocked.ddnt; do
  if ! cmp -s "$src/$f" "$out/$f"; then
    echo "tests/golden/$f differs from what the writer produces now ($out/$f)."
    echo "If the format or the builders changed on purpose, regenerate: dodont-make-golden tests/golden"
    echo "and update expected_hashes.txt; otherwise the writer lost determinism."
    exit 1
  fi
done
echo "golden files: identical"
