#!/usr/bin/env bash
# report.sh: every table and figure of docs/REPRODUCTION.md again, from the committed result files
# in tools/repro/results/ (each experiment script's OUT/results, copied), without rerunning
# anything: per experiment, table.md (mean, 95 % interval and each seed) and the learning curves
# coverage.svg, run.svg, run_backward.svg, flip.svg.
#   tools/repro/report.sh [RESULTS_ROOT]     (default tools/repro/results)
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
root=${1:-$src/tools/repro/results}
found=0
for dir in "$root"/*/; do
  [ -n "$(ls "$dir"/*_s[0-9]*.json 2>/dev/null)" ] || continue
  found=1
  echo "== $(basename "$dir")"
  python3 "$src/tools/repro/report.py" "$dir" --md "$dir/table.md" --svg
done
[ $found -eq 1 ] || { echo "report.sh: $root: no experiment results (METHOD_sSEED.json)" >&2; exit 1; }
