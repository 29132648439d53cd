#!/usr/bin/env bash
# bootstrap.sh: installs the Debian 12 packages dodont needs that are missing. Idempotent: a
# machine that has them all is left alone. Runs apt-get directly as root, through sudo otherwise.
set -euo pipefail

packages=(
  # build and test
  cmake ninja-build g++ clang clang-format libclang-rt-14-dev googletest libgtest-dev libgmock-dev
  libbenchmark-dev libcli11-dev nlohmann-json3-dev
  # bit-exact checks on other architectures
  qemu-user g++-aarch64-linux-gnu g++-arm-linux-gnueabihf
  # trainer: physics, rendering, video, linear algebra
  libeigen3-dev libmujoco-dev libopencv-dev libegl-dev libosmesa6-dev
  # benchmark peers
  libxnnpack-dev libpthreadpool-dev
  # ONNX in (tools/export/onnx_import.h): the ONNX protobuf messages and checker; python3-onnx
  # checks the files the tests write
  libonnx-dev libprotobuf-dev python3-onnx
  # the PyTorch peer of the SAC+METRA step (tools/bench/metra_torch_peer.py); OpenBLAS, as the
  # reference BLAS makes it ten times slower
  python3-torch libopenblas0-pthread
  # real SocketCAN inside a QEMU VM (tests/integration/vm) and can-utils as protocol peers
  qemu-system-x86 xz-utils binutils libc6-dev can-utils
  # the demo's report.html, checked in a headless browser (tests/docs/report_html_test.sh)
  chromium
  # a one-node Slurm cluster for the sweep runner's test (tests/integration/sweep)
  slurmctld slurmd slurm-client munge
)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [ "$status" = "install ok installed" ] || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "bootstrap: all ${#packages[@]} packages present"
  exit 0
fi
sudo=()
[ "$(id -u)" -eq 0 ] || sudo=(sudo -n)
echo "bootstrap: installing ${missing[*]}"
"${sudo[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "bootstrap: done"
