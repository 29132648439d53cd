# Helpers the VM payloads source (dodont_vm_test FILES .../payload_lib.sh, then
# `. /payload/payload_lib.sh`): verdict lines and waits that poll instead of sleeping a fixed
# time, which under TCG loses frames or races. Payloads start with rc=0 and exit $rc.
ok() { echo "ok   $*"; }
fail() { echo "FAIL $*"; rc=1; }
check() { # check NAME COMMAND...: ok/FAIL line for one condition
  name=$1; shift
  if "$@"; then ok "$name"; else fail "$name"; fi
}
# Waits until some socket is bound on $1 (sleeping a fixed time instead loses frames under TCG).
wait_bound() {
  i=0
  until grep -Eq "^ +$1 +[0-9A-Fa-f]+ " /proc/net/can/rcvlist_all /proc/net/can/rcvlist_err \
      2>/dev/null; do
    i=$((i + 1)); [ $i -gt 200 ] && return 1; sleep 0.05
  done
}
# Waits up to $2 tenths of a second for the pattern $3 in file $1.
wait_for() {
  i=0
  until grep -q "$3" "$1" 2>/dev/null; do
    i=$((i + 1)); [ $i -gt "$2" ] && return 1; sleep 0.1
  done
}
alive() { [ -r /proc/$1/stat ] && [ "$(awk '{print $3}' /proc/$1/stat)" != Z ]; }
# Waits up to $2 s for background process $1, SIGKILLs it past that; its exit status in $s.
reap() {
  i=0
  while alive $1 && [ $i -lt $(($2 * 10)) ]; do i=$((i + 1)); sleep 0.1; done
  if alive $1; then fail "pid $1 still running $2 s after the stop: killed"; kill -KILL $1; fi
  wait $1; s=$?
}
# slowed_cheetah_profile OUT: cheetah.json (in /payload) with the timing TCG can keep (the host VM
# tests say why): 100 Hz, setpoint 100 ms, reply 200 ms, bus lost and enable reply 1 s, the
# body-state node at 100 Hz with a 100 ms timeout.
slowed_cheetah_profile() {
  sed -e 's/"period_us": 2000,/"period_us": 10000,/' \
      -e 's/"setpoint_timeout_us": 6000,/"setpoint_timeout_us": 100000,/' \
      -e 's/"reply_timeout_us": 6000,/"reply_timeout_us": 200000,/' \
      -e 's/"bus_lost_us": 100000,/"bus_lost_us": 1000000,/' \
      -e 's/"enable_reply_timeout_us": 100000,/"enable_reply_timeout_us": 1000000,/' \
      -e 's/"rate_hz": 500,/"rate_hz": 100,/' -e 's/"timeout_us": 6000,/"timeout_us": 100000,/' \
      /payload/cheetah.json > "$1"
}
