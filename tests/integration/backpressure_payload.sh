# Payload of vm_socketcan_backpressure: ENOBUFS/EAGAIN, receive overflow and error frames, then the
# canlink tool as payloads use it.
rc=0
socketcan_backpressure vxcan0 vxcan1 || rc=1
canlink netem vcan0 100000 4 && tc qdisc show dev vcan0 | grep -q netem &&
  canlink noqdisc vcan0 && tc qdisc show dev vcan0 | grep -q noqueue &&
  echo "ok   canlink netem / noqdisc on vcan0" || { echo "FAIL canlink netem / noqdisc"; rc=1; }
if canlink vcan vcan0 72 2>/tmp/err.txt; then
  echo "FAIL canlink created vcan0 twice"; rc=1
else
  echo "ok   canlink refuses an existing link: $(cat /tmp/err.txt)"
fi
canlink vcan x 7z 2>/tmp/err.txt; [ $? = 2 ] && [ "$(wc -l < /tmp/err.txt)" = 1 ] &&
  echo "ok   canlink rejects a bad number: $(cat /tmp/err.txt)" || { echo "FAIL canlink bad number"; rc=1; }
exit $rc
