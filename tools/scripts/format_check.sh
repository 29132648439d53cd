#!/usr/bin/env bash
# format_check.sh: every C++ file of the repository is clang-format clean (.clang-format at the
# top). Prints the files that are not, with the first differing lines, and exits 1; the fix is
# `clang-format -i FILE`. Files: git's list when the tree is a clone, else every *.cc / *.h.
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
cd "$src"
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files '*.cc' '*.h')
else
  mapfile -t files < <(find . -path ./build\* -prune -o \( -name '*.cc' -o -name '*.h' \) -print)
fi
bad=0
for f in "${files[@]}"; do
  [ -f "$f" ] || continue
  if ! clang-format --dry-run --Werror "$f" 2>/tmp/format_check.$$; then
    echo "not clang-format clean: $f"
    head -n 6 /tmp/format_check.$$
    bad=$((bad + 1))
  fi
done
rm -f /tmp/format_check.$$
echo "format_check: ${#files[@]} files, $bad not clean"
[ $bad = 0 ]
