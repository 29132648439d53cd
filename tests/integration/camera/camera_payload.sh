# Payload of vm_v4l2_capture: V4l2Camera and FrameConverter on vivid's /dev/video0.
rc=0
# devtmpfs (mounted by /init) creates the node when vivid registers its capture device.
if [ -c /dev/video0 ]; then
  echo "ok   /dev/video0 is a character device: $(cat /sys/class/video4linux/video0/name)"
else
  echo "FAIL no /dev/video0 (is vivid loaded? lsmod: $(cut -d' ' -f1 /proc/modules | tr '\n' ' '))"
  exit 1
fi
nodes=$(ls /sys/class/video4linux | tr '\n' ' ')
[ "$nodes" = "video0 " ] && echo "ok   vivid registered video0 only" ||
  { echo "FAIL video4linux nodes: $nodes"; rc=1; }
v4l2_capture_check /dev/video0 "$VM_OUT" || rc=1
exit $rc
