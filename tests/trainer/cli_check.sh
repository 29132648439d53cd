# Sourced by the trainer's CLI tests (sh): a scratch folder $tmp removed on exit, $fail, and
# check ARGS..., which runs "$bin" ARGS and fails unless it exits non-zero with exactly one line
# on stderr (the project's rule for bad input).
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
check() {
  "$bin" "$@" >"$tmp/out" 2>"$tmp/err"; rc=$?
  lines=$(wc -l <"$tmp/err")
  if [ "$rc" -eq 0 ] || [ "$lines" -ne 1 ]; then
    echo "FAIL: dodont-train $* -> exit $rc, $lines stderr lines:"; cat "$tmp/err"; fail=1
  fi
}
