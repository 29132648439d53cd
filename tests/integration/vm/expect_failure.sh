#!/usr/bin/env bash
# expect_failure.sh RUN_SH ARGS...: passes when run.sh reports a payload failure (exit 1, the
# guest's "FAIL rc=3" line), fails when it reports a pass or no verdict: the harness cannot hide a
# failing payload.
set -uo pipefail
"$@"
status=$?
if [ "$status" != 1 ]; then
  echo "expect_failure: run.sh exited $status, expected 1 (payload failure)"
  exit 1
fi
out=
while [ $# -gt 0 ]; do [ "$1" = --out ] && out=$2; shift; done
grep -qx 'DODONT-VM-RESULT: FAIL rc=3' "$out/console.log" ||
  { echo "expect_failure: no 'FAIL rc=3' verdict in $out/console.log"; exit 1; }
echo "expect_failure: the failing payload was reported as a failure"
