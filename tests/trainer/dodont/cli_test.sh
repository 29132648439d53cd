#!/bin/sh
# dodont-train: bad input gives exactly one line on stderr and a non-zero exit; help exits 0.
bin="$1"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() {  # expected-status-nonzero args...
  "$bin" "$@" >"$tmp/out" 2>"$tmp/err"; rc=$?
  lines=$(wc -l <"$tmp/err")
  if [ "$rc" -eq 0 ] || [ "$lines" -ne 1 ]; then
    echo "FAIL: dodont-train $* -> exit $rc, $lines stderr lines:"; cat "$tmp/err"; fail=1
  fi
}
check
check skills
check skills --env dog --out "$tmp/x"
check skills --env point --epochs zero --out "$tmp/x"
check skills --env point --epochs 0 --out "$tmp/x"
check skills --env point --out "$tmp/x" --resume
check skills --env point --out "$tmp/x" --variant dodont
check skills --env point --out "$tmp/x" --instruction "$tmp/missing.dodont"
check skills --env point --out "$tmp/x" --set bogus=1
check eval "$tmp/missing.dodont"
check eval random:point --hazard-side up
check nosuchcommand
"$bin" skills --help >/dev/null || { echo "FAIL: skills --help"; fail=1; }
"$bin" eval random:point --trajectories 4 --hazard-side left --out "$tmp/e" >"$tmp/j" || { echo "FAIL: eval random"; fail=1; }
grep -q '"coverage":' "$tmp/j" || { echo "FAIL: eval json"; fail=1; }
[ -s "$tmp/e/paths.png" ] && [ -s "$tmp/e/paths.csv" ] || { echo "FAIL: eval outputs"; fail=1; }
exit $fail
