# Payload of vm_host_bridge_simbus: the MIT codec against can-utils, then dodont-bridge against
# dodont-simbus over vcan0/vcan1 (status, stream + SIGTERM e-stop, every exit of an active stream and run, ENOBUFS, bus-off error frame, silent motors).
rc=0
. /payload/payload_lib.sh
since() { echo $(( $(date +%s) - $1 )); }
t_start=$(date +%s)

# ---- 1. codec: cansend -> codec_vm_check rx ----
codec_vm_check rx vcan0 > /tmp/codec_rx.txt 2>&1 &
crx=$!
wait_bound vcan0 || fail "codec_vm_check bound vcan0"
for f in 000#01123456789A1903 000#02FFFFFFF00028 000#030000000FFF 000#0480007FF8 \
    001#FFFFFFFFFFFFFFFC 001#FFFFFFFFFFFFFFFD 001#FFFFFFFFFFFFFFFE 001#FFFFFFFFFFFFFF \
    001#8A3C7B0147333838; do
  cansend vcan0 $f || fail "cansend vcan0 $f"
done
wait $crx || rc=1
cat /tmp/codec_rx.txt

# ---- 1b. codec: codec_vm_check tx -> candump ----
candump -L -n 10 -T 5000 vcan1 > /tmp/codec_dump.txt &
cd1=$!
wait_bound vcan1 || fail "candump bound vcan1"
codec_vm_check tx vcan1 || rc=1
wait $cd1 || fail "candump -n 10 on vcan1 exited non-zero"
got=$(awk '{print $3}' /tmp/codec_dump.txt | tr '\n' ' ')
# Bytes worked out by hand from codec.h's layout with the default ranges (p 12.5, v 65, kp 500,
# kd 5, t 18) and the firmware's truncating map (int)((x - lo) * (2^bits - 1) / (hi - lo)).
want="001#7FFF7FF0000007FF 002#FFFFFFFFFFFFFFFB 003#0000000000000000 004#FFFF0007FF7FF000 \
005#8A3C7B0147333838 006#FFFFFFFFFFFFFFFC 006#FFFFFFFFFFFFFFFD 006#FFFFFFFFFFFFFFFE \
000#07123456789A1902 000#07123456789A "
if [ "$got" = "$want" ]; then ok "candump read the codec's frames byte for byte"; else
  fail "candump read '$got', want '$want'"; fi
echo "time codec $(since $t_start) s"

# ---- 2. bridge against the simulated bus ----
export DODONT_MODELS_DIR=/payload
# Under TCG on a shared 2-core host the guest runs far slower than a robot host: the bridge and
# the simbus's physics miss 2 ms periods and the profile's 6 ms reply / setpoint watchdogs trip on
# their own (replies measured 30-40 ms late). The VM profile keeps cheetah.json's motors and limits
# and slows its timing: 100 Hz, setpoint 100 ms, reply 200 ms, bus lost and enable reply 1 s; a
# copy of it tolerates persistent drops so they can be counted.
slowed_cheetah_profile /tmp/vm.json
PROF=/tmp/vm.json
check "VM profile: 5 timing values scaled" [ "$(grep -Ec '"(period_us": 10000|setpoint_timeout_us": 100000|reply_timeout_us": 200000|bus_lost_us": 1000000|enable_reply_timeout_us": 1000000),' $PROF)" = 5 ]
# The body-state node (dodont-simbus emulates it on vcan0) slowed alike: 100 Hz, timeout 100 ms
# (under 15 sample periods, so its 4-bit counter cannot wrap unseen).
check "VM profile: body-state node at 100 Hz, timeout 100 ms" \
  [ "$(grep -Ec '"(rate_hz": 100|timeout_us": 100000),' $PROF)" = 2 ]
sed 's/"enobufs_fault_cycles": 10$/"enobufs_fault_cycles": 10000/' $PROF > /tmp/tolerant.json
check "tolerant profile written" grep -q '"enobufs_fault_cycles": 10000' /tmp/tolerant.json

simbus_start() { # simbus_start TAG: dodont-simbus in the background, pid in $sim
  dodont-simbus --robot cheetah --profile $PROF --can vcan0,vcan1 --physics-dt-us 2000 \
    --watchdog-ms 100 --report /tmp/sim_$1.report \
    > /tmp/sim_$1.out 2> /tmp/sim_$1.err &
  sim=$!
  wait_bound vcan1 && wait_for /tmp/sim_$1.err 100 'real time' ||
    { fail "simbus $1 started"; cat /tmp/sim_$1.err; }
}
simbus_stop() { # simbus_stop TAG: SIGTERM, exit 0 and zero out-of-limit commands
  kill -TERM $sim; reap $sim 20; src=$s
  cat /tmp/sim_$1.out
  check "simbus $1: exit 0 (no out-of-limit command), got $src" [ $src = 0 ]
  check "simbus $1: report says violations 0" grep -q 'violations 0$' /tmp/sim_$1.report
}
BR="dodont-bridge --can vcan0,vcan1"

simbus_start main
timeout 60 $BR --profile $PROF --count 50 status > /tmp/status.txt 2> /tmp/status.err; s=$?
cat /tmp/status.txt /tmp/status.err
check "bridge status: exit 0, got $s" [ $s = 0 ]
for j in bthigh bshin bfoot fthigh fshin ffoot; do
  n=$(awk -v j=$j '$1 == j {print $4}' /tmp/status.txt)
  check "status: $j replied ($n replies)" [ "${n:-0}" -gt 0 ]
done
check "status: both buses normal, nothing dropped" \
  [ "$(grep -c 'normal   bus-off 0 error-passive 0 dropped 0 send-errors 0' /tmp/status.txt)" = 2 ]

# stream: a few setpoints inside the limits, then hold; SIGTERM while streaming.
printf '%s\n' 'bthigh=0.1 fthigh=-0.2' 'bshin=0.05,0,25,0.6' '*=0' 'bfoot=-0.3 ffoot=0.1' \
  'wait 20000' > /tmp/stream.txt
$BR --profile $PROF --log /tmp/stream.log stream /tmp/stream.txt > /tmp/stream.out \
  2> /tmp/stream.err &
br=$!
wait_for /tmp/stream.err 150 '] enabled$' || fail "stream: bridge enabled"
sleep 1
kill -TERM $br 2>/dev/null; reap $br 10
cat /tmp/stream.err
check "stream + SIGTERM: exit 3 (e-stop), got $s" [ $s = 3 ]
check "stream: e-stop event printed" grep -q 'e-stop latched' /tmp/stream.err
# The input's positions on the bus (p raw = (q + 12.5) * 65535 / 25 in float32, truncated).
for want in 'vcan0 001#8105' 'vcan1 001#7DF3' 'vcan0 002#8082' 'vcan0 003#7CED' 'vcan1 003#8105'; do
  check "stream: setpoint reached the bus as $want..." \
    grep -q " $(echo $want | cut -d' ' -f1) $(echo $want | cut -d' ' -f2)" /tmp/stream.log
done
# estop_log LOG WHAT: per motor, setpoints reached the bus, then damping (kp 0, v 0, t 0, kd =
# damping_kd), then exit-motor-mode and after it nothing with a gain (a disabled bridge keeps
# polling with zero-gain commands, kp = kd = 0). Damping kd raw: 1.5 -> 4CC (id 1), 1.0 -> 333
# (id 2), 0.8 -> 28F (id 3).
estop_log() {
  for ifc in vcan0 vcan1; do
    for id in 1 2 3; do
      kd=$(echo "4CC 333 28F" | cut -d' ' -f$id)
      res=$(awk -v ifc=$ifc -v id=00$id -v kd=$kd '
        $2 == ifc && substr($3, 1, 3) == id {
          d = substr($3, 5)
          if (d == "FFFFFFFFFFFFFFFD") { fd++; if (fd == 1) before = last; next }
          if (fd > 0 && substr(d, 8, 6) == "000000") next  # zero-gain poll
          if (fd > 0) after++
          if (substr(d, 5) == "7FF000" kd "7FF") { damp++; if (fd == 0) run++ } else { run = 0; set++ }
          last = d
        }
        END { ok = fd >= 1 && after == 0 && run >= 3 && set > 0 &&
                   substr(before, 5) == "7FF000" kd "7FF"
              printf "%s setpoints %d damping-run %d exit %d after-exit %d\n",
                     ok ? "yes" : "no", set, run, fd, after }' $1)
      case $res in
        yes*) ok "$2 log $ifc id $id: setpoints, damping, then exit motor mode ($res)" ;;
        *) fail "$2 log $ifc id $id: $res" ;;
      esac
    done
  done
}
estop_log /tmp/stream.log e-stop

# An over-long input line while active is bad input: e-stop through damping and exit motor mode,
# exit 1 (it used to exit at once, the motors left enabled).
{ echo 'bthigh=0.1 fthigh=-0.2'; echo 'wait 1000'; head -c 9000 /dev/zero | tr '\0' x; echo; } \
  > /tmp/long.txt
timeout 60 $BR --profile $PROF --log /tmp/long.log stream /tmp/long.txt > /tmp/long.out \
  2> /tmp/long.err; s=$?
cat /tmp/long.err
check "stream, over-long line: exit 1, got $s" [ $s = 1 ]
check "stream, over-long line: named" grep -q 'input: line longer than 8191 bytes' /tmp/long.err
estop_log /tmp/long.log "over-long line"

# A line that does not parse while active: the same e-stop path, exit 1.
printf '%s\n' 'bthigh=0.1 fthigh=-0.2' 'wait 1000' 'bthigh=banana' > /tmp/bad.txt
timeout 60 $BR --profile $PROF --log /tmp/bad.log stream /tmp/bad.txt > /tmp/bad.out \
  2> /tmp/bad.err; s=$?
cat /tmp/bad.err
check "stream, bad line: exit 1, got $s" [ $s = 1 ]
estop_log /tmp/bad.log "bad line"

# End of input while active: the disable sequence (damping, then exit motor mode), exit 0.
printf '%s\n' 'bthigh=0.1 fthigh=-0.2' 'wait 1000' > /tmp/eof.txt
timeout 60 $BR --profile $PROF --log /tmp/eof.log stream /tmp/eof.txt > /tmp/eof.out \
  2> /tmp/eof.err; s=$?
cat /tmp/eof.err
check "stream, end of input: exit 0, got $s" [ $s = 0 ]
estop_log /tmp/eof.log "end of input"
echo "time bridge/simbus $(since $t_start) s"

# ---- 3. ENOBUFS: netem holds vcan0's frames 20 ms and refuses more than 4 queued ----
sockets() { grep -Ec "^ +$1 +[0-9A-Fa-f]+ " /proc/net/can/rcvlist_all; }
n0=$(sockets vcan0)
candump -L vcan0 > /tmp/nobufs_dump.txt &
cdp=$!
i=0; until [ "$(sockets vcan0)" -gt "$n0" ] || [ $i -gt 200 ]; do i=$((i + 1)); sleep 0.05; done
canlink netem vcan0 20000 4 || fail "canlink netem vcan0"
timeout 60 $BR --profile /tmp/tolerant.json --count 100 --log /tmp/nobufs.log status > /tmp/nobufs.txt \
  2> /tmp/nobufs.err; s=$?
sleep 0.3  # let netem deliver what it holds before the qdisc goes
canlink noqdisc vcan0 || fail "canlink noqdisc vcan0"
sleep 0.2; kill $cdp; wait $cdp
cat /tmp/nobufs.txt /tmp/nobufs.err
# with 60 % of vcan0's frames refused, a motor may get no frame through before its reply timeout;
# the bridge must run to the end (0, or 2 for "did not reply"), never hang (124) or crash
check "ENOBUFS, tolerant profile: status ran to the end (exit 0 or 2), got $s" [ $s = 0 -o $s = 2 ]
busfield() { awk -v b=$1 -v f=$2 '$1 == "bus" && $2 == b { for (i = 3; i < NF; i++) if ($i == f) print $(i + 1) }' /tmp/nobufs.txt; }
D=$(busfield 0 dropped); E=$(busfield 0 send-errors); D1=$(busfield 1 dropped)
C=$(sed -n 's/^state [a-z]*, cycles \([0-9]*\),.*/\1/p' /tmp/nobufs.txt)
S=$(awk '$2 == "vcan0" && $3 ~ /^00[123]#/' /tmp/nobufs.log | wc -l)
B=$(awk '$3 ~ /^00[123]#/' /tmp/nobufs_dump.txt | wc -l)
check "ENOBUFS: bus 0 counted drops ($D) and vcan1 none (${D1:-?})" [ "${D:-0}" -gt 0 -a "${D1:-x}" = 0 ]
check "ENOBUFS: sent $S + dropped $D + errors $E = 3 x $C cycles (one try per motor per cycle)" \
  [ $((S + D + E)) = $((3 * ${C:-0})) ]
check "ENOBUFS: the bus carried exactly the $S frames logged as sent ($B): nothing resent" [ "$B" = "$S" ]

# Persistent ENOBUFS while streaming (default profile: 10 cycles) stops the bridge.
printf 'wait 20000\n' > /tmp/hold.txt
$BR --profile $PROF --log /tmp/persist.log stream /tmp/hold.txt > /tmp/persist.out \
  2> /tmp/persist.err &
br=$!
wait_for /tmp/persist.err 150 '] enabled$' || fail "persistent ENOBUFS: bridge enabled"
canlink netem vcan0 50000 4 || fail "canlink netem vcan0"
reap $br 20
sleep 0.2; canlink noqdisc vcan0 || fail "canlink noqdisc vcan0"
cat /tmp/persist.err
check "persistent ENOBUFS: exit 2 (fault), got $s" [ $s = 2 ]
# netem lets a few frames through, so which detector trips first depends on timing: the send-drop
# counter, or the bus-lost watchdog of a motor whose commands were all refused; both stop the bus
check "persistent ENOBUFS: drop or bus-lost fault reported" grep -Eq 'persistent send drops|bus-lost' /tmp/persist.err
check "persistent ENOBUFS: vcan1's motors got exit motor mode" \
  [ "$(awk '$2 == "vcan1" && $3 ~ /^00[123]#FFFFFFFFFFFFFFFD$/' /tmp/persist.log | wc -l)" -ge 9 ]

# ---- 4. bus-off error frame on vcan0 while streaming ----
$BR --profile $PROF --log /tmp/busoff.log stream /tmp/hold.txt > /tmp/busoff.out \
  2> /tmp/busoff.err &
br=$!
wait_for /tmp/busoff.err 150 '] enabled$' || fail "bus-off: bridge enabled"
sleep 0.3
cansend vcan0 20000040#0000000000000000 || fail "cansend error frame"
reap $br 20
cat /tmp/busoff.err
check "bus-off: exit 2 (fault), got $s" [ $s = 2 ]
check "bus-off: event reported" grep -q 'bus-off' /tmp/busoff.err
res=$(awk '$3 ~ /^20000040#/ { seen = 1; next }
  seen && $2 == "vcan0" && $3 ~ /^00[123]#/ { cmd0++ }
  seen && $2 == "vcan1" && $3 ~ /^00[123]#FFFFFFFFFFFFFFFD$/ { fd1++ }
  END { printf "%s error-frame %d vcan0-commands-after %d vcan1-exit-frames-after %d\n",
        (seen && cmd0 == 0 && fd1 >= 9) ? "yes" : "no", seen, cmd0, fd1 }' /tmp/busoff.log)
case $res in
  yes*) ok "bus-off log: error frame logged, no vcan0 command after it, vcan1 exits ($res)" ;;
  *) fail "bus-off log: $res" ;;
esac

echo "time faults $(since $t_start) s"

# ---- 5. dodont-run live: synthetic exported policy, fixed skill, 3 s, then SIGTERM ----
dodont-run --model /payload/vm_policy.ddnt --profile $PROF --can vcan0,vcan1 --skill 0.6,0.8 \
  --log /tmp/run.log > /tmp/run.out 2> /tmp/run.err &
rn=$!
wait_for /tmp/run.err 150 '] enabled$' || fail "dodont-run: bridge enabled"
sleep 3
kill -TERM $rn 2>/dev/null; reap $rn 10
cat /tmp/run.err
check "dodont-run + SIGTERM: exit 3 (e-stop, as dodont-bridge), got $s" [ $s = 3 ]
# Bridge events only: dodont-run's exit lines also count body-state frame faults.
check "dodont-run: e-stop latched, no fault" \
  sh -c "grep -q 'e-stop latched' /tmp/run.err && ! grep -q 'bridge: .*fault' /tmp/run.err"
# run_log LOG WHAT: per bus, the policy's setpoints (gains on) reached every motor, and its last
# frame was exit motor mode.
run_log() {
  for ifc in vcan0 vcan1; do
    res=$(awk -v ifc=$ifc '$2 == ifc && $3 ~ /^00[123]#/ {
        id = substr($3, 1, 3); d = substr($3, 5); n[id]++; last[id] = d
        if (d != "FFFFFFFFFFFFFFFD" && substr(d, 8, 3) != "000") gain[id]++ }
      END { ok = 1
        for (k = 1; k <= 3; k++) { id = "00" k
          if (last[id] != "FFFFFFFFFFFFFFFD" || gain[id] < 100) ok = 0
          printf " %s:%d/%d", id, gain[id], n[id] }
        print (ok ? " yes" : " no") }' $1)
    case $res in
      *yes) ok "$2 log $ifc: policy setpoints (gains on), last frame exit motor mode ($res)" ;;
      *) fail "$2 log $ifc: $res" ;;
    esac
  done
}
run_log /tmp/run.log "dodont-run + SIGTERM"

# --duration: the end of the run is the disable sequence, exit 0.
timeout 60 dodont-run --model /payload/vm_policy.ddnt --profile $PROF --can vcan0,vcan1 \
  --skill 0.6,0.8 --duration 3 --log /tmp/run_dur.log > /tmp/run_dur.out 2> /tmp/run_dur.err; s=$?
cat /tmp/run_dur.err
check "dodont-run --duration 3: exit 0, got $s" [ $s = 0 ]
run_log /tmp/run_dur.log "dodont-run --duration"

# A bus fault while active: the simulated motors freeze (SIGSTOP), their replies stop, the bridge
# damps the silent buses after reply_timeout_us, then stops them at bus_lost_us and dodont-run exits
# 2 (a bus fault). The commands after the freeze are damping, never a gain-carrying setpoint.
dodont-run --model /payload/vm_policy.ddnt --profile $PROF --can vcan0,vcan1 --skill 0.6,0.8 \
  --log /tmp/run_fault.log > /tmp/run_fault.out 2> /tmp/run_fault.err &
rn=$!
wait_for /tmp/run_fault.err 150 '] enabled$' || fail "dodont-run (fault): bridge enabled"
sleep 1
kill -STOP $sim
reap $rn 20
kill -CONT $sim
cat /tmp/run_fault.err
check "dodont-run, motors silent: exit 2 (bus fault), got $s" [ $s = 2 ]
check "dodont-run, motors silent: reply timeout damped, then bus lost" \
  sh -c "grep -q 'reply-timeout: bus damping' /tmp/run_fault.err && grep -q 'bus-lost' /tmp/run_fault.err"
# From the VM profile's reply timeout (200 ms) after the last reply, plus 100 ms for a slow guest: damping
# commands only (kp 0) on every motor, until the bus is stopped (the other bus is then disabled:
# exit-motor-mode frames, not counted as commands).
res=$(awk '{ t = substr($1, 2, length($1) - 2) + 0; line[NR] = $0; when[NR] = t }
    $3 ~ /^000#/ { last_reply = NR } END {
    for (i = last_reply + 1; i <= NR; i++) { split(line[i], f, " "); id = substr(f[3], 1, 3)
      if (id !~ /^00[123]$/ || when[i] < when[last_reply] + 0.3) continue
      d = substr(f[3], 5); if (d ~ /^FFFFFFFFFFFFFF/) { special++; continue }
      n++; if (substr(d, 8, 3) != "000") gain++ }
    printf "%s commands-after-the-timeout %d with-gain %d\n", (n > 0 && gain == 0) ? "yes" : "no",
           n, gain }' /tmp/run_fault.log)
case $res in
  yes*) ok "dodont-run, motors silent: only damping from the reply timeout on ($res)" ;;
  *) fail "dodont-run, motors silent: $res" ;;
esac

simbus_stop main
echo "time run $(since $t_start) s"

cp /tmp/*.txt /tmp/*.log /tmp/*.err /tmp/*.out /tmp/*.report "$VM_OUT/" 2>/dev/null
echo "time total $(since $t_start) s"
exit $rc
