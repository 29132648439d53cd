#!/usr/bin/env bash
# prepare.sh: builds the SocketCAN test VM (Debian kernel + busybox initramfs) into a cache folder.
#   prepare.sh VM_DIR CANLINK
# VM_DIR receives kernel, initrd.gz, busybox and a stamp; CANLINK is the static canlink binary.
# A second call with the same kernel package, init and canlink does nothing (no download, no extract).
# Only Debian packages: the current linux-image-* that linux-image-amd64 depends on, busybox-static.
set -euo pipefail
die() { echo "dodont-vm prepare: $*" >&2; exit 1; }
[ $# -eq 2 ] || die "usage: prepare.sh VM_DIR CANLINK"
here=$(cd "$(dirname "$0")" && pwd)
canlink=$2
[ -x "$canlink" ] || die "canlink binary '$canlink' is missing (build target dodont_vm_canlink)"
mkdir -p "$1" || die "cannot create $1"
W=$(cd "$1" && pwd)
for tool in apt-get apt-cache dpkg-deb xz readelf objcopy gzip sha256sum; do
  command -v "$tool" >/dev/null || die "'$tool' is missing: run tools/scripts/bootstrap.sh"
done

# Modules the VM loads: CAN core, raw sockets, virtual links, and the netem and plug qdiscs that
# emulate a slow or stuck bus behind a real driver's transmit queue; then vivid, the kernel's
# virtual camera, with what it needs (media controller, V4L2 core, videobuf2, its test pattern
# generator, and CEC and rc-core, which it links even without HDMI inputs).
mods=(net/can/can.ko net/can/can-raw.ko net/can/can-bcm.ko net/can/can-isotp.ko
      drivers/net/can/dev/can-dev.ko drivers/net/can/vcan.ko drivers/net/can/vxcan.ko
      net/sched/sch_netem.ko net/sched/sch_plug.ko
      drivers/media/mc/mc.ko drivers/media/v4l2-core/videodev.ko
      drivers/media/v4l2-core/v4l2-dv-timings.ko drivers/media/common/v4l2-tpg/v4l2-tpg.ko
      drivers/media/common/videobuf2/videobuf2-common.ko
      drivers/media/common/videobuf2/videobuf2-memops.ko
      drivers/media/common/videobuf2/videobuf2-v4l2.ko
      drivers/media/common/videobuf2/videobuf2-vmalloc.ko
      drivers/media/common/videobuf2/videobuf2-dma-contig.ko
      drivers/media/rc/rc-core.ko drivers/media/cec/core/cec.ko
      drivers/media/test-drivers/vivid/vivid.ko)
# insmod parameters by module name. vivid: one instance with only a video capture node
# (/dev/video0) and one input, a webcam (instead of capture, output, VBI, radio, SDR, meta, touch
# and a framebuffer, with webcam, TV, S-Video and HDMI inputs).
declare -A params=([vivid]="n_devs=1 node_types=0x1 num_inputs=1 input_types=0x0")

# The kernel package's name changes with every ABI bump; never pin it, resolve it.
resolve_kernel() {
  apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/ {print $2; exit}'
}
kpkg=$(resolve_kernel)
if [ -z "$kpkg" ] && [ "$(id -u)" = 0 ]; then
  apt-get update -qq >/dev/null 2>&1 || true
  kpkg=$(resolve_kernel)
fi
[ -n "$kpkg" ] || die "apt cannot resolve linux-image-amd64 (run apt-get update as root)"

stamp="$kpkg $(sha256sum "$here/init" "$here/prepare.sh" "$canlink" | cut -c1-16 | tr '\n' ' ')"
if [ -f "$W/stamp" ] && [ "$(cat "$W/stamp")" = "$stamp" ] && [ -f "$W/initrd.gz" ]; then
  echo "dodont-vm prepare: cached ($kpkg) in $W"
  exit 0
fi

# Download only what is not in the cache; _apt must be able to write into the folder.
mkdir -p "$W/debs"
chmod 777 "$W/debs"
find "$W/debs" -name 'linux-image-*.deb' ! -name "${kpkg}_*" -delete   # superseded kernels
(
  cd "$W/debs"
  ls "${kpkg}"_*.deb >/dev/null 2>&1 || apt-get download -qq "$kpkg" >/dev/null 2>&1 ||
    die "apt-get download $kpkg failed (no network to the Debian mirror, or stale lists)"
  ls busybox-static_*.deb >/dev/null 2>&1 || apt-get download -qq busybox-static >/dev/null 2>&1 ||
    die "apt-get download busybox-static failed"
)
kdeb=$(ls "$W/debs/${kpkg}"_*.deb | head -n1)
bdeb=$(ls "$W/debs"/busybox-static_*.deb | head -n1)

# Selective extraction: the kernel image and a few modules (11 MB) instead of the whole 400 MB tree.
rm -rf "$W/x" && mkdir -p "$W/x/k" "$W/x/bb"
patterns=("./boot/vmlinuz-*")
for m in "${mods[@]}"; do patterns+=("./lib/modules/*/kernel/$m"); done
dpkg-deb --fsys-tarfile "$kdeb" | tar -x -C "$W/x/k" --wildcards "${patterns[@]}" ||
  die "extracting $kdeb failed"
dpkg-deb -x "$bdeb" "$W/x/bb"
kver=$(ls "$W/x/k/lib/modules")
moddir=$W/x/k/lib/modules/$kver/kernel

# The uncompressed ELF boots through PVH: no real-mode BIOS path, no xz decompression under TCG
# (about 4 s per boot). The payload is the first xz stream in the bzImage.
vmlinuz=$W/x/k/boot/vmlinuz-$kver
offset=$(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$vmlinuz" | head -n1 | cut -d: -f1 || true)
kernel=$vmlinuz
# (pipefail off inside: tail is cut short by SIGPIPE when xz stops after the first stream)
if [ -n "$offset" ] && (set +o pipefail
  tail -c +$((offset + 1)) "$vmlinuz" | xz -dc --single-stream >"$W/x/vmlinux" 2>/dev/null); then
  notes=$(readelf -n "$W/x/vmlinux" 2>/dev/null || true)
  # note type 0x12 is XEN_ELFNOTE_PHYS32_ENTRY, the PVH entry point
  if grep -q 'note type: (0x00000012)' <<<"$notes"; then kernel=$W/x/vmlinux; fi
fi

# Load order from the modules' own "depends=" fields (the .deb ships no modules.dep).
declare -A path_of=() done_mod=()
for m in "${mods[@]}"; do
  n=$(basename "$m" .ko)
  path_of[$n]=$moddir/$m
done
order=()
visit() {
  local n=$1 deps d
  [ -n "${done_mod[$n]:-}" ] && return 0
  [ -n "${path_of[$n]:-}" ] || die "module $n is needed but not in the list in prepare.sh"
  deps=$(objcopy -O binary --only-section=.modinfo "${path_of[$n]}" /dev/stdout | tr '\0' '\n' |
    sed -n 's/^depends=//p' | tr ',' ' ')
  for d in $deps; do visit "${d//_/-}"; done
  done_mod[$n]=1
  order+=("$n")
}
for m in "${mods[@]}"; do visit "$(basename "$m" .ko)"; done

# The base initramfs: busybox, canlink, the modules and /init (payloads are appended by run.sh).
# lib/modules/order has one line per module, in load order: its name, then its parameters.
R=$W/x/root
mkdir -p "$R"/{bin,proc,sys,dev,tmp,lib/modules}
cp "$W/x/bb/bin/busybox" "$R/bin/"
cp "$canlink" "$R/bin/canlink"
for n in "${order[@]}"; do cp "${path_of[$n]}" "$R/lib/modules/$n.ko"; done
for n in "${order[@]}"; do echo "$n${params[$n]:+ ${params[$n]}}"; done > "$R/lib/modules/order"
cp "$here/init" "$R/init"
chmod 755 "$R/init" "$R/bin/canlink"
(cd "$R" && find . | "$W/x/bb/bin/busybox" cpio -o -H newc -R 0:0 2>/dev/null | gzip -1) > "$W/initrd.gz.new"

# Publish atomically: the stamp is written last, so an interrupted prepare is redone.
cp "$kernel" "$W/kernel.new" && mv "$W/kernel.new" "$W/kernel"
cp "$W/x/bb/bin/busybox" "$W/busybox.new" && mv "$W/busybox.new" "$W/busybox"
mv "$W/initrd.gz.new" "$W/initrd.gz"
rm -rf "$W/x"
echo "$stamp" > "$W/stamp"
echo "dodont-vm prepare: kernel $kver ($(basename "$kernel")), modules ${order[*]}," \
  "initrd $(stat -c %s "$W/initrd.gz") bytes in $W"
