#!/usr/bin/env bash
# test.sh: every test. Installs what is missing, then
#   1. the main build (gcc, Release): every ctest label but the opt-in `learning` runs, the
#      cross-architecture bit-exact checks and the real-SocketCAN VM tests included;
#   2. the safety-relevant tests (runtime/, firmware_host/) again under ASan + UBSan (gcc);
#   3. clang: the same tests under ASan + UBSan, and libFuzzer on the model-file loader, the runner,
#      the profile reader and the candump parser for a bounded time each.
# Build trees: build/, build-asan/, build-fuzz/ (override the parent with DODONT_BUILD_ROOT).
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
root=${DODONT_BUILD_ROOT:-$src}
jobs=$(nproc)
"$src/tools/scripts/bootstrap.sh"

echo "== 1/3 main build and all tests"
cmake -S "$src" -B "$root/build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$root/build" -j "$jobs"
# learning runs take minutes each: opt-in with `ctest --test-dir build -L learning`
ctest --test-dir "$root/build" -j "$jobs" -LE "learning|integration" --output-on-failure
# The VM tests run the kernel under TCG emulation, whose timing varies with the host's load (the
# simulated cheetah may, for instance, still rest past a joint limit when the bridge checks it at
# enable); each is retried up to twice, and every failed attempt stays in the log.
ctest --test-dir "$root/build" -L integration --repeat until-pass:3 --output-on-failure

echo "== 2/3 runtime and robot-host tests under ASan + UBSan (gcc)"
cmake -S "$src" -B "$root/build-asan" -G Ninja -DCMAKE_BUILD_TYPE=Debug \
  -DDODONT_SANITIZE=address,undefined -DDODONT_BUILD_TRAINER=OFF -DDODONT_BUILD_TOOLS=OFF >/dev/null
cmake --build "$root/build-asan" -j "$jobs"
ctest --test-dir "$root/build-asan" -j "$jobs" -L "runtime|firmware_host" --output-on-failure

echo "== 3/3 clang: runtime and robot-host tests under ASan + UBSan, fuzzing (libFuzzer: loader, runner, profile, candump)"
cmake -S "$src" -B "$root/build-fuzz" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DDODONT_FUZZ=ON \
  -DDODONT_SANITIZE=address,undefined -DDODONT_BUILD_TRAINER=OFF -DDODONT_BUILD_TOOLS=OFF >/dev/null
cmake --build "$root/build-fuzz" -j "$jobs"
ctest --test-dir "$root/build-fuzz" -j "$jobs" -L "fuzz|runtime|firmware_host" --output-on-failure
