#!/usr/bin/env bash
# cross_host_test.sh SRC_DIR WORK_DIR: the robot host's binaries cross-compiled as README.md
# "Deploy on a robot host" says (aarch64 and armhf, Debian's cross compilers, the repository's
# toolchain files, no trainer), then run under qemu-user: dodont-run replays the golden feedback
# log and must send the golden command frames byte for byte (auto and reference kernels), and
# both binaries answer --help and refuse a missing bus in one line with exit 1.
set -euo pipefail
src=$1 work=$2
data=$src/tests/firmware_host/testdata
profile=$src/models/profiles/cheetah.json
mkdir -p "$work"
failed=0
for v in "aarch64-linux-gnu|qemu-aarch64" "arm-linux-gnueabihf|qemu-arm"; do
  IFS='|' read -r triple qemu <<<"$v"
  dir=$work/$triple
  emu=("$qemu" -L "/usr/$triple")
  if ! cmake -S "$src" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_TOOLCHAIN_FILE="$src/cmake/toolchains/$triple.cmake" -DDODONT_BUILD_TRAINER=OFF \
    -DDODONT_BUILD_TESTS=OFF >"$work/$triple.log" 2>&1 ||
    ! ninja -C "$dir" -j2 dodont-run dodont-bridge >>"$work/$triple.log" 2>&1; then
    echo "[$triple] build failed:"; tail -20 "$work/$triple.log"; failed=1; continue
  fi
  file -b "$dir/bin/dodont-run" | grep -qiE 'aarch64|ARM' || { echo "[$triple] not an ARM binary"; failed=1; }
  for kernels in auto reference; do
    out=$work/$triple-$kernels.log
    if ! "${emu[@]}" "$dir/bin/dodont-run" --model "$data/runner_golden.ddnt" --profile "$profile" \
      --replay "$data/runner_feedback.log" --can can0,can1 --skill forward -q --kernels "$kernels" \
      -o "$out" 2>>"$work/$triple-replay.err"; then
      echo "[$triple] replay ($kernels kernels) failed"; failed=1; continue
    fi
    if cmp -s "$out" "$data/runner_commands.log"; then
      echo "[$triple] replay ($kernels kernels): command frames equal the golden log"
    else
      echo "[$triple] replay ($kernels kernels): command frames DIFFER from the golden log"; failed=1
    fi
  done
  out=$work/$triple-servo.log
  if "${emu[@]}" "$dir/bin/dodont-run" --model "$data/runner_servo_golden.ddnt" --profile "$profile" \
    --replay "$data/runner_feedback.log" --can can0,can1 --skill forward -q -o "$out" \
    2>>"$work/$triple-replay.err" && cmp -s "$out" "$data/runner_servo_commands.log"; then
    echo "[$triple] servo-mode replay: command frames equal the golden log"
  else
    echo "[$triple] servo-mode replay: failed or DIFFERS from the golden log"; failed=1
  fi
  for b in dodont-run dodont-bridge; do
    "${emu[@]}" "$dir/bin/$b" --help >/dev/null || { echo "[$triple] $b --help failed"; failed=1; }
  done
  set +e
  msg=$("${emu[@]}" "$dir/bin/dodont-run" --model "$data/runner_golden.ddnt" --profile "$profile" 2>&1)
  rc=$?
  set -e
  if [ "$rc" -ne 1 ] || [ "$(printf '%s\n' "$msg" | wc -l)" -ne 1 ]; then
    echo "[$triple] dodont-run without a bus: exit $rc, want 1 and one line: $msg"; failed=1
  fi
done
[ $failed -eq 0 ] && echo "cross_host: pass" || { echo "cross_host: FAILED"; exit 1; }
