# Payload of vm_socketcan_smoke: raw-socket checks on the VM's links, with can-utils as peers.
rc=0
socketcan_smoke vcan0 vcan1 vxcan0 vxcan1 || rc=1
# The links /init promises, as the kernel lists them (vxcan ends show their peer).
ip -o link > /tmp/links.txt
for l in 'vcan0:.*mtu 72' 'vcan1:.*mtu 16' 'vxcan0@vxcan1:.*mtu 72' 'vxcan1@vxcan0:.*mtu 72'; do
  grep -q "$l" /tmp/links.txt || { echo "FAIL link '$l' missing"; rc=1; }
done
# can-utils against each other across the vxcan pair, in a script as a user would run them.
candump -L -n 2 -T 4000 vxcan1 > /tmp/dump.txt &
dump=$!
# wait until candump's socket is bound (sleeping instead loses frames under TCG)
i=0
until cat /proc/net/can/rcvlist_all | grep -Eq '^ +vxcan1 +[0-9A-Fa-f]+ '; do
  i=$((i + 1)); [ $i -gt 100 ] && break; sleep 0.05
done
cansend vxcan0 5A1#1122 && cansend vxcan0 5A2##3AABBCCDD || rc=1
wait $dump || rc=1
cp /tmp/dump.txt "$VM_OUT/vxcan_dump.log"
frames=$(awk '{print $3}' /tmp/dump.txt | tr '\n' ' ')
case $frames in
  # the kernel marks received FD frames with CANFD_FDF: flags 3 may be logged as 7
  "5A1#1122 5A2##3AABBCCDD " | "5A1#1122 5A2##7AABBCCDD ") echo "ok   candump on vxcan1 got: $frames" ;;
  *) echo "FAIL candump on vxcan1 got: '$frames'"; rc=1 ;;
esac
exit $rc
