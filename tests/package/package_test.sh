#!/usr/bin/env bash
# package_test.sh BUILD_DIR SRC_DIR WORK_DIR: installs the runtime package into a fresh prefix,
# builds a consumer with find_package(dodont_runtime) and runs it on a golden model.
set -euo pipefail
build=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" >"$work/install.log"
cmake -S "$src/tests/package/consumer" -B "$work/consumer" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" >"$work/configure.log"
cmake --build "$work/consumer" >"$work/build.log"
"$work/consumer/consumer" "$src/tests/golden/every_op.ddnt"
