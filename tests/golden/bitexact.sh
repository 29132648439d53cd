#!/usr/bin/env bash
# bitexact.sh SRC_DIR WORK_DIR: builds the runtime and dodont-golden-check with gcc and clang at
# -O0 and -O3, for aarch64 (with and without the dot-product extension) and armhf (with and
# without NEON) with Debian's cross compilers, runs each (under qemu-user where foreign) on the
# golden models, and requires the committed per-layer hashes from every one of them. Where the last column says so it also builds and runs
# dodont-kernel-equivalence-check (every optimised kernel set against the reference on random and
# worst-case shapes); "neon" additionally requires that the NEON set is in the build.
set -euo pipefail
src=$1 work=$2
expected=$src/tests/golden/expected_hashes.txt
models=("$src/tests/golden/policy_mlp.ddnt" "$src/tests/golden/cnn_scorer.ddnt" "$src/tests/golden/every_op.ddnt"
        "$src/tests/golden/policy_mixed.ddnt" "$src/tests/golden/policy_blocked.ddnt")
tc=$src/cmake/toolchains
# name | C compiler | C++ compiler | flags | toolchain file | emulator | kernel equivalence
# (empty: not run; "any": the sets the build has; a set name: that set must be there)
variants=(
  "x86_64-gcc-O0|gcc|g++|-O0|||"
  "x86_64-gcc-O3|gcc|g++|-O3|||any"
  "x86_64-clang-O0|clang|clang++|-O0|||"
  "x86_64-clang-O3|clang|clang++|-O3|||any"
  "aarch64-gcc-O3|||-O3|$tc/aarch64-linux-gnu.cmake|qemu-aarch64 -L /usr/aarch64-linux-gnu|neon"
  "aarch64-dotprod-gcc-O3|||-O3 -march=armv8.2-a+dotprod|$tc/aarch64-linux-gnu.cmake|qemu-aarch64 -L /usr/aarch64-linux-gnu|neon"
  "armhf-gcc-O3|||-O3|$tc/arm-linux-gnueabihf.cmake|qemu-arm -L /usr/arm-linux-gnueabihf|"
  "armhf-neon-gcc-O2|||-O2 -mfpu=neon|$tc/arm-linux-gnueabihf.cmake|qemu-arm -L /usr/arm-linux-gnueabihf|neon"
)
for tool in gcc clang aarch64-linux-gnu-g++ arm-linux-gnueabihf-g++ qemu-aarch64 qemu-arm ninja; do
  command -v "$tool" >/dev/null || { echo "bitexact: '$tool' is missing (run tools/scripts/bootstrap.sh)"; exit 1; }
done
mkdir -p "$work"
failed=0
for v in "${variants[@]}"; do
  IFS='|' read -r name cc cxx flags toolchain emulator equivalence <<<"$v"
  dir=$work/$name
  args=(-S "$src" -B "$dir" -G Ninja -DDODONT_RUNTIME_ONLY=ON -DCMAKE_BUILD_TYPE=None
        "-DCMAKE_CXX_FLAGS=$flags" "-DCMAKE_C_FLAGS=$flags")
  [ -n "$cc" ] && args+=("-DCMAKE_C_COMPILER=$cc" "-DCMAKE_CXX_COMPILER=$cxx")
  [ -n "$toolchain" ] && args+=("-DCMAKE_TOOLCHAIN_FILE=$toolchain")
  targets=(dodont-golden-check)
  [ -n "$equivalence" ] && targets+=(dodont-kernel-equivalence-check)
  if ! cmake "${args[@]}" >"$work/$name.log" 2>&1 || ! ninja -C "$dir" -j2 "${targets[@]}" >>"$work/$name.log" 2>&1; then
    echo "[$name] build failed:"; tail -20 "$work/$name.log"; failed=1; continue
  fi
  emu=()
  [ -n "$emulator" ] && emu=(--emulator "$emulator")
  if out=$("$src/tests/golden/compare_hashes.sh" "$expected" "$dir/bin/dodont-golden-check" "${emu[@]}" "${models[@]}"); then
    echo "[$name] $out"
  else
    echo "[$name] $out"; failed=1
  fi
  if [ -n "$equivalence" ]; then
    require=()
    [ "$equivalence" != any ] && require=(--require "$equivalence")
    IFS=' ' read -r -a emu_cmd <<<"$emulator"
    start=$(date +%s.%N)
    out=$("${emu_cmd[@]}" "$dir/bin/dodont-kernel-equivalence-check" "${require[@]}" 2>&1) || failed=1
    echo "[$name] $out ($(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }') s wall)"
  fi
done
[ $failed -eq 0 ] && echo "bit-exact on all ${#variants[@]} builds" || { echo "bit-exactness FAILED"; exit 1; }
