# Payload of vm_simbus_return_gap: the bus-vs-trainer return comparison (dodont-simbus-compare)
# with the bus side over SocketCAN: the runner's and the simbus's own sockets on vcan0/vcan1, in
# lockstep on the episode's clock (so the VM's slowness changes neither the physics nor the
# watchdogs, and cheetah.json is used as it is). Position and torque mode, one 200-step episode
# each (torque mode at the test's weight gain 0.8), the tolerance of simbus_return_gap_test; the
# in-process bus in the same VM must give the same bus return (the frames of every cycle are the
# same, only the transport differs). Then one trained skill, whose root joints come from the
# body-state node, against the trainer's env observing 2 ms late as the bus does; and the trained
# quadruped on its 16 hinge motors over five vcan buses.
rc=0
ok() { echo "ok   $*"; }
fail() { echo "FAIL $*"; rc=1; }
since() { echo $(( $(date +%s) - $1 )); }
t_start=$(date +%s)
export DODONT_MODELS_DIR=/payload
PROF=/payload/cheetah.json
field() { # field FILE LINE-PREFIX WORD: the value after WORD on the first line starting so
  awk -v p="$2" -v w="$3" 'index($0, p) == 1 { for (i = 1; i < NF; i++) if ($i == w) {
    v = $(i + 1); sub(/,$/, "", v); print v; exit } }' "$1"
}

for mode in position torque; do
  flag=; [ $mode = torque ] && flag="--torque --policy-gain 0.8"
  out=/tmp/gap_$mode.txt
  timeout 300 dodont-simbus-compare --profile $PROF --can vcan0,vcan1 $flag > $out 2> /tmp/gap_$mode.err
  s=$?
  cat $out /tmp/gap_$mode.err
  if [ $s != 0 ]; then fail "$mode: dodont-simbus-compare --can vcan0,vcan1 exit $s"; continue; fi
  env=$(field $out 'trainer env (float policy, 500 us physics):' return)
  bus=$(field $out 'bus (' return)
  gap=$(field $out 'gap bus - env:' env:)
  echo "$mode over SocketCAN vcan0,vcan1: env return $env, bus return $bus, gap $gap"
  if grep -q "^episode: 200 env steps, 400 control-step rewards.* $mode actions" $out; then
    ok "$mode: 200 env steps, 400 rewards"; else fail "$mode: episode line"; fi
  if grep -q 'lockstep simbus, SocketCAN vcan0,vcan1): .* 0 limit violations, 0 fallback steps' $out
  then ok "$mode: over SocketCAN, no limit violation, no fallback step"; else
    fail "$mode: bus line (SocketCAN, 0 violations, 0 fallback)"; fi
  # 201 runner steps of 6 commands and 6 replies per 2 ms cycle: thousands of frames each way
  frames=$(field $out 'bus (' steps,)
  if [ "${frames:-0}" -gt 10000 ]; then ok "$mode: $frames frames crossed vcan"; else
    fail "$mode: only ${frames:-0} frames"; fi
  if awk -v e="$env" -v b="$bus" 'BEGIN { d = b - e; if (d < 0) d = -d; a = e < 0 ? -e : e
      exit !(e > 0 && d <= 0.05 * a + 0.01) }'; then
    ok "$mode: |gap| $gap <= 5% of env $env + 0.01"; else
    fail "$mode: |gap| $gap above 5% of env $env + 0.01"; fi
  echo "time $mode $(since $t_start) s"
done

# The same position episode over the in-process bus: lockstep makes the transport invisible.
dodont-simbus-compare --profile $PROF > /tmp/gap_inproc.txt 2> /tmp/gap_inproc.err
s=$?
cat /tmp/gap_inproc.txt /tmp/gap_inproc.err
inproc=$(field /tmp/gap_inproc.txt 'bus (' return)
vcan=$(field /tmp/gap_position.txt 'bus (' return)
if [ $s = 0 ] && [ -n "$inproc" ] && [ "$inproc" = "$vcan" ]; then
  ok "position: in-process bus return $inproc = SocketCAN bus return"; else
  fail "position: in-process bus return '$inproc' (exit $s) != SocketCAN '$vcan'"; fi

# trained NAME IFACES BOUND EPISODE-REGEX ARGS...: a trained skill over SocketCAN IFACES and in
# process; the bus return within BOUND x |env observing 2 ms late| + 0.05, no limit violation, no
# fallback step, the same bus return on both transports (lockstep).
trained() {
  name=$1 ifaces=$2 bound=$3 episode=$4
  shift 4
  timeout 300 dodont-simbus-compare "$@" --can $ifaces > /tmp/gap_$name.txt 2> /tmp/gap_$name.err
  s=$?
  cat /tmp/gap_$name.txt /tmp/gap_$name.err
  dodont-simbus-compare "$@" > /tmp/gap_${name}_inproc.txt 2> /tmp/gap_${name}_inproc.err
  s2=$?
  if [ $s != 0 ] || [ $s2 != 0 ]; then
    fail "$name: dodont-simbus-compare exit $s over vcan, $s2 in process"; return
  fi
  env=$(field /tmp/gap_$name.txt \
    'trainer env (float policy, 500 us physics, observation 2 ms late as on the bus):' return)
  bus=$(field /tmp/gap_$name.txt 'bus (' return)
  inproc=$(field /tmp/gap_${name}_inproc.txt 'bus (' return)
  echo "$name over SocketCAN $ifaces: env (2 ms late) return $env, bus return $bus"
  if grep -q "$episode" /tmp/gap_$name.txt &&
     grep -q "SocketCAN $ifaces): .* 0 limit violations, 0 fallback steps" /tmp/gap_$name.txt
  then ok "$name: over SocketCAN, no violation, no fallback"; else fail "$name: bus line"; fi
  if awk -v e="$env" -v b="$bus" -v f="$bound" 'BEGIN { d = b - e; if (d < 0) d = -d
      a = e < 0 ? -e : e; exit !(e > 1 && d <= f * a + 0.05) }'; then
    ok "$name: |bus $bus - env 2 ms late $env| <= $bound x env + 0.05"; else
    fail "$name: gap above the bound"; fi
  if [ -n "$inproc" ] && [ "$inproc" = "$bus" ]; then
    ok "$name: in-process bus return $inproc = SocketCAN"; else
    fail "$name: in-process '$inproc' != SocketCAN '$bus'"; fi
  echo "time $name $(since $t_start) s"
}

# A trained cheetah skill (tests/simbus/testdata): its root state from the emulated body-state
# node on bus 0; the bound of simbus_trained_gap_test.
trained trained vcan0,vcan1 0.05 '(cheetah flip), torque' --profile $PROF \
  --model /payload/vm_trained.ddnt --checkpoint /payload/cheetah_metra_w64.dodont --skill e1 \
  --task flip --body-ideal --widen-body-ranges

# The trained quadruped: 16 hinge motors on four buses driven by the host's servos
# (runner.action_mode servo), the body-state node on a fifth; one episode, so a looser bound.
for k in 2 3 4; do canlink vcan vcan$k 16 || fail "quadruped: canlink vcan$k"; done
trained quadruped vcan0,vcan1,vcan2,vcan3,vcan4 0.1 '(quadruped walk), servo' \
  --profile /payload/quadruped.json --model /payload/vm_quadruped.ddnt \
  --checkpoint /payload/quadruped_metra_w64.dodont --skill walk --task walk --body-ideal

cp /tmp/gap_* "$VM_OUT/" 2>/dev/null
echo "time total $(since $t_start) s"
exit $rc
