#!/bin/sh
# dodont-simbus-compare --episodes: one line per episode, the mean returns, the paired 95 %
# intervals and the gap of the means; --max-gap judges that mean (exit 3, one line); bad
# combinations are one clear line and exit 1.
# usage: compare_cli_test.sh DODONT_SIMBUS_COMPARE PROFILE
cmp="$1"
profile="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
run="$cmp --profile $profile --torque --policy-gain 0.8 --episodes 3"

$run >"$tmp/out" 2>"$tmp/err"
rc=$?
[ $rc -eq 0 ] || { echo "FAIL: --episodes 3 exit $rc"; cat "$tmp/err"; fail=1; }
[ "$(grep -c '^episode [123], reset seed [123]: env ' "$tmp/out")" -eq 3 ] ||
  { echo "FAIL: not three episode lines from seeds 1-3"; fail=1; }
grep -q '^mean over 3 episodes: trainer env [0-9.]*, trainer env observing 2 ms late [0-9.]*, bus ' \
  "$tmp/out" || { echo "FAIL: no mean line"; fail=1; }
grep -q '^paired bus - env: .* +- .*(95 %, ' "$tmp/out" || { echo "FAIL: no interval line"; fail=1; }
grep -q '^gap bus - env: .*mean of 3 episodes$' "$tmp/out" || { echo "FAIL: no gap line"; fail=1; }
# the means are the episodes' means
eps=$(sed -n 's/^episode [0-9]*, reset seed [0-9]*: env \([-0-9.]*\) .*, bus \([-0-9.]*\), gap.*/\1 \2/p' "$tmp/out")
means=$(sed -n 's/^mean over 3 episodes: trainer env \([-0-9.]*\), .*, bus \([-0-9.]*\);.*/\1 \2/p' "$tmp/out")
echo "$eps" | awk -v m="$means" '{ e += $1; b += $2 } END { split(m, v, " ");
  d1 = e / 3 - v[1]; d2 = b / 3 - v[2]; if (d1 < 0) d1 = -d1; if (d2 < 0) d2 = -d2;
  exit !(NR == 3 && d1 < 1e-3 && d2 < 1e-3) }' ||
  { echo "FAIL: means ($means) are not the episodes' means"; cat "$tmp/out"; fail=1; }

$run --max-gap 0 >"$tmp/out" 2>"$tmp/err"
rc=$?
{ [ $rc -eq 3 ] && [ "$(wc -l <"$tmp/err")" -eq 1 ] && grep -q 'exceeds --max-gap' "$tmp/err"; } ||
  { echo "FAIL: --max-gap 0 -> exit $rc:"; cat "$tmp/err"; fail=1; }

$run --env-only >"$tmp/out" 2>"$tmp/err"
rc=$?
{ [ $rc -eq 1 ] && [ "$(wc -l <"$tmp/err")" -eq 1 ]; } ||
  { echo "FAIL: --episodes with --env-only -> exit $rc:"; cat "$tmp/err"; fail=1; }

[ $fail -eq 0 ] && echo "compare_cli_test: pass"
exit $fail
