# Payload of vm_loop_bench: dodont-bench-loop (the real runner loop against ideal motors, next to
# a bare clock_nanosleep loop) on vcan0/vcan1 and on the in-process bus, inside the VM. It prints
# figures only: the checks are that the program runs and reports, never its timing (the guest
# runs under TCG on a shared host; its jitter says nothing about a robot host).
rc=0
ok() { echo "ok   $*"; }
fail() { echo "FAIL $*"; rc=1; }
SECONDS_EACH=${DODONT_BENCH_SECONDS:-4}
# cheetah.json at its own 2 ms period, and slowed to 10 ms with the VM watchdogs of host_payload.sh
sed -e 's/"period_us": 2000,/"period_us": 10000,/' \
    -e 's/"setpoint_timeout_us": 6000,/"setpoint_timeout_us": 100000,/' \
    -e 's/"reply_timeout_us": 6000,/"reply_timeout_us": 200000,/' \
    -e 's/"bus_lost_us": 100000,/"bus_lost_us": 1000000,/' \
    -e 's/"enable_reply_timeout_us": 100000,/"enable_reply_timeout_us": 1000000,/' \
    /payload/cheetah.json > /tmp/vm10.json
grep -q '"period_us": 10000,' /tmp/vm10.json || fail "10 ms profile written"
: > /tmp/bench.txt
for prof in /payload/cheetah.json /tmp/vm10.json; do
  for bus in vcan0,vcan1 inproc; do
    arg=""; [ $bus = inproc ] || arg="--can $bus"
    dodont-bench-loop --model /payload/runner_golden.ddnt --profile $prof --seconds $SECONDS_EACH \
      $arg > /tmp/b.out 2> /tmp/b.err
    s=$?
    cat /tmp/b.out >> /tmp/bench.txt
    cat /tmp/b.out
    # 0: ran to the end; 2: a watchdog stopped it (expected at 2 ms under TCG); both report.
    if [ $s = 0 ] || [ $s = 2 ]; then ok "bench $prof $bus: exit $s"; else
      fail "bench $prof $bus: exit $s"; cat /tmp/b.err; fi
    if grep -q '^peer clock_nanosleep loop: .*jitter us p50' /tmp/b.out &&
        grep -q '^runner loop (run_live): .*jitter us p50' /tmp/b.out &&
        grep -q '^runner loop ended ' /tmp/b.out; then ok "bench $prof $bus: printed peer and loop";
    else fail "bench $prof $bus: output"; cat /tmp/b.err; fi
  done
done
mkdir -p "$VM_OUT" && cp /tmp/bench.txt "$VM_OUT/bench.txt"
exit $rc
