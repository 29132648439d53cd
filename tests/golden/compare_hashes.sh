#!/usr/bin/env bash
# compare_hashes.sh EXPECTED CHECKER [EMULATOR...] -- MODEL...  or  EXPECTED CHECKER MODEL...
# Runs the golden checker and compares its per-layer hashes with the committed ones; on a
# difference it names the first differing layer (model, graph, op index, op).
set -euo pipefail
expected=$1; shift
checker=$1; shift
emulator=()
if [ "${1:-}" = "--emulator" ]; then
  IFS=' ' read -r -a emulator <<<"$2"; shift 2
fi
actual=$(mktemp)
trap 'rm -f "$actual"' EXIT
if ! "${emulator[@]}" "$checker" "$@" >"$actual"; then
  cat "$actual"
  echo "golden check failed (self-test or kernel-set mismatch above)"
  exit 1
fi
if ! diff -q "$expected" "$actual" >/dev/null; then

  line=$(diff "$expected" "$actual" | grep -m1 -E '^[0-9]+' || true)
  echo "bit-exactness broken: first differing layer (expected vs got, diff hunk $line):"
  diff "$expected" "$actual" | grep -E '^[<>]' | head -2
  exit 1
fi
echo "golden hashes match: $(tail -1 "$actual")"
