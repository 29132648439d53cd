#!/usr/bin/env bash
# tools/repro/report.sh regenerates what docs/REPRODUCTION.md shows from the committed result files:
# on a copy of tools/repro/results, every table.md comes out equal to the committed one, and every
# learning-curve SVG (coverage and each task of the robot: run, run_backward, flip for the cheetah,
# walk, run, upright for the quadruped) parses and holds one mean curve and one shaded interval per
# method. A results
# folder without result files is refused with exit 1.
#   repro_report_test.sh SOURCE_DIR
set -euo pipefail
src=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "repro_report_test: $*" >&2; exit 1; }
cp -r "$src/tools/repro/results" "$work/results"
"$src/tools/repro/report.sh" "$work/results" >"$work/out.txt"
n=0
for dir in "$src"/tools/repro/results/*/; do
  name=$(basename "$dir")
  cmp -s "$dir/table.md" "$work/results/$name/table.md" || fail "$name/table.md differs from the regenerated one"
  # one curve per column of the runs' curve files: coverage and each of the robot's tasks
  curve=$(ls "$dir"/*.curve.csv | head -1)
  metrics=$(head -1 "$curve" | tr ',' '\n' | grep -v -x -e epoch -e env_steps)
  echo "$metrics" | grep -qx coverage || fail "$name: $curve has no coverage column"
  for svg in $metrics; do
    f=$work/results/$name/$svg.svg
    [ -f "$f" ] || fail "$name: no $svg.svg"
    methods=$(ls "$dir" | sed -n 's/^\(.*\)_s[0-9]*\.curve\.csv$/\1/p' | sort -u | wc -l)
    python3 - "$f" "$methods" <<'PY' || fail "$name/$svg.svg is not what it should be"
import sys, xml.etree.ElementTree as ET
root = ET.parse(sys.argv[1]).getroot()
ns = "{http://www.w3.org/2000/svg}"
want = int(sys.argv[2])
lines = root.findall(f"{ns}polyline")
bands = root.findall(f"{ns}polygon")
assert len(lines) == want and len(bands) == want, (len(lines), len(bands), want)
assert all(len(l.get("points").split()) >= 10 for l in lines)
PY
    cmp -s "$f" "$dir/$svg.svg" || fail "$name/$svg.svg differs from the committed one (run tools/repro/report.sh)"
  done
  n=$((n + 1))
done
[ "$n" -ge 2 ] || fail "expected at least two experiments in tools/repro/results, found $n"
mkdir "$work/none"
if "$src/tools/repro/report.sh" "$work/none" 2>"$work/err.txt"; then fail "an empty results root gave a report"; fi
[ "$(wc -l <"$work/err.txt")" -eq 1 ] || fail "expected one error line: $(cat "$work/err.txt")"
echo "repro_report_test: $n experiments regenerate as committed"
