#!/usr/bin/env bash
# run.sh: boots the SocketCAN test VM once with a payload and reports its verdict (README.md here).
#   run.sh --vm-dir DIR --out DIR --payload SCRIPT [--bin PATH]... [--host-bin NAME]...
#          [--file PATH]... [--timeout SECONDS]
# Exit status: 0 payload passed, 1 payload failed, 2 no verdict (VM did not boot, crashed or hung),
# 3 bad invocation or missing prerequisite. The console goes to stdout and to OUT/console.log.
set -euo pipefail
die() { echo "dodont-vm: $*" >&2; exit 3; }

vm_dir= out= payload= timeout_s=120
bins=() host_bins=() files=()
while [ $# -gt 0 ]; do
  [ $# -ge 2 ] || die "$1 needs a value (see tests/integration/vm/README.md)"
  case $1 in
    --vm-dir) vm_dir=$2 ;;
    --out) out=$2 ;;
    --payload) payload=$2 ;;
    --bin) bins+=("$2") ;;
    --host-bin) host_bins+=("$2") ;;
    --file) files+=("$2") ;;
    --timeout) timeout_s=$2 ;;
    *) die "unknown argument '$1' (see tests/integration/vm/README.md)" ;;
  esac
  shift 2
done
[ -n "$vm_dir" ] && [ -n "$out" ] && [ -n "$payload" ] || die "--vm-dir, --out and --payload are required"
[ -f "$payload" ] || die "payload script '$payload' does not exist"
[[ $timeout_s =~ ^[0-9]+$ ]] && [ "$timeout_s" -gt 0 ] || die "--timeout '$timeout_s' is not a positive integer"
for f in kernel initrd.gz busybox stamp; do
  [ -f "$vm_dir/$f" ] || die "no prepared VM in $vm_dir ($f missing): run tests/integration/vm/prepare.sh"
done
vm_dir=$(cd "$vm_dir" && pwd)
command -v qemu-system-x86_64 >/dev/null || die "qemu-system-x86_64 is missing: run tools/scripts/bootstrap.sh"

# Stage the payload tree: it is appended to the base initramfs as a second cpio archive, so the guest
# needs no shared folder (no 9p modules, about 1.5 s less per boot).
rm -rf "$out" && mkdir -p "$out/stage/payload/bin"
out=$(cd "$out" && pwd)
stage=$out/stage
cp "$payload" "$stage/payload/run.sh"

# A dynamic binary brings its shared libraries along, at the paths its loader expects.
add_binary() {
  local src=$1 name=$2 lib
  [ -x "$src" ] || die "binary '$src' does not exist or is not executable"
  cp -L "$src" "$stage/payload/bin/$name"
  if readelf -l "$src" 2>/dev/null | grep -q 'program interpreter'; then
    for lib in $(ldd "$src" | sed -n 's/.*=> \(\/[^ ]*\) .*/\1/p; s/^[[:space:]]*\(\/[^ ]*\) (0x.*/\1/p'); do
      mkdir -p "$stage$(dirname "$lib")"
      [ -e "$stage$lib" ] || cp -L "$lib" "$stage$lib"
    done
  fi
}
for b in "${bins[@]}"; do add_binary "$b" "$(basename "$b")"; done
for h in "${host_bins[@]}"; do
  p=$(command -v "$h") || die "host program '$h' is not installed (can-utils: tools/scripts/bootstrap.sh)"
  add_binary "$p" "$(basename "$h")"
done
for f in "${files[@]}"; do
  [ -f "$f" ] || die "payload file '$f' does not exist"
  cp "$f" "$stage/payload/"
done

# Base archive padded to 4 bytes, then the payload archive: the kernel unpacks both into rootfs.
initrd=$out/initrd.img
cp "$vm_dir/initrd.gz" "$initrd"
pad=$(( (4 - $(stat -c %s "$initrd") % 4) % 4 ))
head -c "$pad" /dev/zero >> "$initrd"
(cd "$stage" && find . | "$vm_dir/busybox" cpio -o -H newc -R 0:0 2>/dev/null) >> "$initrd"

accel=tcg
[ -w /dev/kvm ] && accel=kvm
start=$(date +%s.%N)
set +e
# The host-side timeout only catches a guest whose own payload timeout did not fire.
timeout $((timeout_s + 90)) qemu-system-x86_64 -accel $accel -cpu max -smp "${DODONT_VM_SMP:-2}" \
  -m "${DODONT_VM_MEM:-512M}" -nodefaults -display none -monitor none -no-reboot \
  -serial stdio -serial "file:$out/artifacts.tar" \
  -kernel "$vm_dir/kernel" -initrd "$initrd" \
  -append "console=ttyS0 quiet loglevel=3 panic=-1 i8042.noaux i8042.nokbd 8250.nr_uarts=2 dodont_vm_timeout=$timeout_s" \
  -device isa-debug-exit,iobase=0xf4,iosize=0x04 </dev/null 2>&1 | tr -d '\r' | tee "$out/console.log"
qemu_status=${PIPESTATUS[0]}
set -e
elapsed=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')

if [ -s "$out/artifacts.tar" ]; then
  mkdir -p "$out/artifacts" && tar -x -C "$out/artifacts" -f "$out/artifacts.tar" 2>/dev/null ||
    echo "dodont-vm: artifacts.tar from the guest is damaged"
fi
rm -rf "$stage" "$initrd"

# PASS needs both the console line and isa-debug-exit status 1 (guest value 0).
result=$(grep -a '^DODONT-VM-RESULT: ' "$out/console.log" | tail -n1 || true)
if [ "$qemu_status" = 1 ] && [ "$result" = "DODONT-VM-RESULT: PASS" ]; then
  echo "dodont-vm: PASS in $elapsed s (accel $accel)"
  exit 0
elif [ -n "$result" ]; then
  echo "dodont-vm: payload FAILED (${result#DODONT-VM-RESULT: }) in $elapsed s; log: $out/console.log"
  exit 1
fi
echo "dodont-vm: no verdict after $elapsed s (qemu status $qemu_status: boot failure, kernel panic or hang); log: $out/console.log"
exit 2
