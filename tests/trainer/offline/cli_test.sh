#!/bin/sh
# dodont-train collect: bad input gives one stderr line, a non-zero exit and no output file; a
# short collection on the point mass and the cheetah (random actions, and a trained cheetah's skills)
# writes a dataset file of whole episodes.
bin="$1"
src="$2"
skills="$src/tests/simbus/testdata/cheetah_metra_w64.dodont"  # a trained METRA cheetah
. "$(dirname "$0")/../cli_check.sh"
check_clean() {  # check, and nothing left behind
  check "$@"
  if [ -n "$(ls "$tmp" | grep -v '^out$\|^err$')" ]; then
    echo "FAIL: dodont-train $* left files:"; ls "$tmp"; fail=1
  fi
}
check_clean collect --env dog --episodes 2 -o "$tmp/d.dodont"
check_clean collect --env point --episodes 0 -o "$tmp/d.dodont"
check_clean collect --env point --episodes 2 --episode-length 0 -o "$tmp/d.dodont"
check_clean collect --env point --episodes 2 --policy expert -o "$tmp/d.dodont"
check_clean collect --env point --episodes 2 --seed -1 -o "$tmp/d.dodont"
check_clean collect --env point --episodes 2 -o "$tmp/no/such/dir/d.dodont"
check_clean collect --env point --episodes 2 -o "$tmp"
check_clean collect --env point -o "$tmp/d.dodont"
check_clean collect --env cheetah --episodes 2 --policy skills -o "$tmp/d.dodont"
check_clean collect --env cheetah --episodes 2 --protocol exorl -o "$tmp/d.dodont"
check_clean collect --env point --episodes 2 --protocol dmc -o "$tmp/d.dodont"
check_clean collect --env quadruped --episodes 2 --policy skills --checkpoint "$skills" -o "$tmp/d.dodont"
check_clean collect --env cheetah --episodes 2 --policy skills --checkpoint "$tmp/none.dodont" -o "$tmp/d.dodont"
"$bin" collect --help >/dev/null || { echo "FAIL: collect --help"; fail=1; }
"$bin" collect --env point --episodes 2 --episode-length 50 --seed 3 -o "$tmp/p.dodont" >"$tmp/out" ||
  { echo "FAIL: collect point"; fail=1; }
grep -q "100 transitions, 2 episodes of 50 steps, point_mass, policy random, seed 3" "$tmp/out" ||
  { echo "FAIL: collect summary"; cat "$tmp/out"; fail=1; }
[ -s "$tmp/p.dodont" ] || { echo "FAIL: no dataset file"; fail=1; }
"$bin" collect --env cheetah --episodes 2 --episode-length 50 --quiet -o "$tmp/c.dodont" >"$tmp/out" ||
  { echo "FAIL: collect cheetah"; fail=1; }
[ -s "$tmp/c.dodont" ] && [ ! -s "$tmp/out" ] || { echo "FAIL: collect cheetah outputs"; fail=1; }
"$bin" collect --env cheetah --episodes 2 --episode-length 50 --policy skills --checkpoint "$skills" \
  -o "$tmp/s.dodont" >"$tmp/out" || { echo "FAIL: collect skills"; fail=1; }
grep -q "100 transitions, 2 episodes of 50 steps, cheetah, policy skills" "$tmp/out" ||
  { echo "FAIL: collect skills summary"; cat "$tmp/out"; fail=1; }
"$bin" collect --env quadruped --episodes 1 --episode-length 20 --protocol dmc -o "$tmp/q.dodont" \
  >"$tmp/out" || { echo "FAIL: collect --protocol dmc"; fail=1; }
grep -q "protocol dmc (s of 78)" "$tmp/out" || { echo "FAIL: dmc summary"; cat "$tmp/out"; fail=1; }
# The same seed gives the same file, byte for byte.
"$bin" collect --env point --episodes 2 --episode-length 50 --seed 3 --quiet -o "$tmp/p2.dodont" &&
  cmp -s "$tmp/p.dodont" "$tmp/p2.dodont" || { echo "FAIL: collect not deterministic"; fail=1; }
exit $fail
