#!/usr/bin/env bash
# slurm_sweep_test.sh SRC BIN WORK: the point-mass smoke sweep (tools/sweep/point_smoke.sweep) on
# a real one-node Slurm cluster against the local backend. The test starts Debian's munged,
# slurmctld and slurmd as root in a temporary directory (no systemd, no /etc/slurm), runs the
# sweep locally, submits it as a job array, requeues one task in the middle of its training (the
# trainer gets SIGTERM, checkpoints, and the task starts again), kills another task's trainer
# (SIGKILL: the task fails, a partial collect says so, a second submission resumes that run
# alone), and requires the collected results, the checkpoints and the calibration files to equal
# the local backend's byte for byte.
# Every daemon it started is stopped on exit, failed or not. Exit 77 (skipped) without root or
# without the packages (tools/scripts/bootstrap.sh installs them), except under CI=true, where
# that is a failure.
set -uo pipefail
src=$1 bin=$2 work=$3
sweep_py="$src/tools/sweep/sweep.py"
sweep="$src/tools/sweep/point_smoke.sweep"
export PATH="$PATH:/usr/sbin:/sbin"

skip() {
  if [ "${CI:-}" = true ]; then echo "FAIL: $1 (CI must run this test)"; exit 1; fi
  echo "SKIP: $1"
  exit 77
}
[ "$(id -u)" -eq 0 ] || skip "needs root: it starts munged, slurmctld and slurmd"
for p in munged mungekey munge slurmctld slurmd sbatch squeue scontrol scancel sinfo; do
  command -v "$p" >/dev/null || skip "$p is missing (apt-get install slurmctld slurmd slurm-client munge)"
done
[ -x "$bin/dodont-train" ] || { echo "FAIL: $bin/dodont-train is not built"; exit 1; }

t_start=$(date +%s)
rm -rf "$work" && mkdir -p "$work" || exit 1
# The cluster's files in a short path: munged's socket path must fit a sockaddr_un (108 bytes),
# and munged wants every directory above it searchable by all.
cluster=$(mktemp -d /tmp/dodont-slurm.XXXXXX) && chmod 755 "$cluster" || exit 1
pids=()
cleanup() {
  if [ -n "${SLURM_CONF:-}" ] && [ -f "$cluster/slurmctld.pid" ]; then
    scancel --user="$(id -un)" >/dev/null 2>&1
    for _ in $(seq 30); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.5; done
  fi
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill "${pids[i]}" 2>/dev/null; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null; done
  # The daemons' logs stay with the test's files, for a failure's post-mortem.
  cp -r "$cluster/log" "$work/cluster-log" 2>/dev/null
  rm -rf "$cluster"
}
trap cleanup EXIT
fails=0 passes=0
check() {  # name, then a command that must succeed
  local name=$1
  shift
  if "$@"; then echo "ok: $name"; passes=$((passes + 1)); else echo "FAIL: $name"; fails=$((fails + 1)); fi
}
die() { echo "FAIL: $*"; echo "$passes passed, $((fails + 1)) failed"; exit 1; }
elapsed() { echo "$(($(date +%s) - t_start)) s"; }

# 1. munge: its own key, socket and files in the cluster directory.
mkdir -p "$cluster/munge" "$cluster/log" "$cluster/state" "$cluster/spool"
mungekey -c -k "$cluster/munge/munge.key" || die "mungekey"
munged -F --socket="$cluster/munge/socket" --key-file="$cluster/munge/munge.key" \
  --pid-file="$cluster/munge/munged.pid" --log-file="$cluster/log/munged.log" \
  --seed-file="$cluster/munge/seed" >"$cluster/log/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$cluster/munge/socket" ] && break; sleep 0.1; done
munge -n -S "$cluster/munge/socket" | unmunge -S "$cluster/munge/socket" >/dev/null ||
  die "munged does not answer ($(tail -n 1 "$cluster/log/munged.out"))"

# 2. slurm.conf for this host: root daemons, linuxproc tracking (cgroups are not available in
# every container), loopback addresses and two free ports.
host=$(hostname -s)
read -r ctld_port node_port < <(python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*(x.getsockname()[1] for x in s))')
mem_mb=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 2048))
export SLURM_CONF="$cluster/slurm.conf"
cat >"$SLURM_CONF" <<EOF
ClusterName=dodontsweep
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$node_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$cluster/munge/socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
StateSaveLocation=$cluster/state
SlurmdSpoolDir=$cluster/spool
SlurmctldPidFile=$cluster/slurmctld.pid
SlurmdPidFile=$cluster/slurmd.pid
SlurmctldLogFile=$cluster/log/slurmctld.log
SlurmdLogFile=$cluster/log/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
KillWait=10
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -f "$SLURM_CONF" >"$cluster/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$cluster/log/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 120); do [ "$(sinfo -h -n "$host" -o %T 2>/dev/null)" = idle ] && break; sleep 0.5; done
[ "$(sinfo -h -n "$host" -o %T 2>/dev/null)" = idle ] ||
  die "the node did not come up idle: $(sinfo -h -o '%T %E' 2>&1 | head -n 1); $(tail -n 1 "$cluster/log/slurmd.out")"
echo "cluster up ($host, ports $ctld_port/$node_port) after $(elapsed)"

# 3. The local backend: the reference.
sweep() { python3 "$sweep_py" "$@" --set bin="$bin"; }
sweep run "$sweep" --backend local --out "$work/local" >"$work/local.txt" 2>&1 ||
  die "local backend: $(tail -n 1 "$work/local.txt")"
sweep collect "$sweep" --out "$work/local" >>"$work/local.txt" 2>&1 || die "local collect"
echo "local backend done after $(elapsed)"

# 4. The same sweep as a job array (after its setup job).
out="$work/slurm"
sweep run "$sweep" --backend slurm --out "$out" >"$work/submit.txt" 2>&1 ||
  die "submission: $(tail -n 1 "$work/submit.txt")"
cat "$work/submit.txt"
array=$(python3 -c 'import json, sys; print([j["job"] for j in json.load(open(sys.argv[1])) if j["what"] == "array"][0])' \
  "$out/.sweep/jobs.json") || die "no array job recorded"

# 5. Requeue task 0 (metra_s0) in the middle of its training: after its first checkpoint and
# before the end. Slurm sends SIGTERM to the task's processes; the trainer saves a checkpoint,
# the task ends unfinished and starts again.
target="$out/metra_s0" marker="$out/.sweep/done/runs/metra_s0.train"
for _ in $(seq 600); do
  [ -f "$target/checkpoint.dodont" ] && break
  [ -f "$marker" ] && break
  sleep 0.1
done
[ -f "$target/checkpoint.dodont" ] && [ ! -f "$marker" ] ||
  die "task 0 did not reach its first checkpoint in time, or finished before the requeue ($(squeue -h -o '%i %T %r' | tr '\n' ' '))"
scontrol requeue "${array}_0" || die "scontrol requeue ${array}_0"
echo "requeued ${array}_0 at epoch $(wc -l <"$target/metrics.jsonl") after $(elapsed)"
# A requeued job waits about two minutes before it may start again (Reason=BeginTime): release it.
for _ in $(seq 100); do
  [ "$(squeue -h -j "${array}_0" -o %T 2>/dev/null)" = PENDING ] && break
  sleep 0.2
done
scontrol update JobId="${array}_0" StartTime=now || die "scontrol update StartTime=now"

# 6. Task 3 (dodont_s1) loses its trainer to SIGKILL (a crash, the OOM killer) a few epochs after
# a checkpoint: the task fails, the run stays unfinished, and its metrics hold epochs that the
# resumed run will write again.
target="$out/dodont_s1" marker="$out/.sweep/done/runs/dodont_s1.train"
for _ in $(seq 900); do
  [ -f "$target/checkpoint.dodont" ] && [ "$(wc -l <"$target/metrics.jsonl")" -ge 7 ] && break
  [ -f "$marker" ] && break
  sleep 0.1
done
trainer=$(pgrep -f -x ".*/dodont-train skills .* --out $target( --resume)?")
[ -n "$trainer" ] && [ ! -f "$marker" ] || die "task 3's trainer was not found running in time"
kill -KILL "$trainer"
echo "killed task 3's trainer (pid $trainer) at epoch $(wc -l <"$target/metrics.jsonl") after $(elapsed)"
wait_queue() {
  for _ in $(seq 300); do [ -z "$(squeue -h 2>/dev/null)" ] && return 0; sleep 0.5; done
  die "jobs still queued after 150 s: $(squeue -h -o '%i %T %r' | tr '\n' ' ')"
}
wait_queue
echo "job array done after $(elapsed)"

# 7. Collect: partial, one line naming the failed run; then a second submission runs that run
# alone, from its checkpoint.
sweep collect "$sweep" --out "$out" >"$work/collect1.txt" 2>"$work/collect1.err"
check "a partial collect fails with one line naming the failed run" \
  test $? -ne 0 -a "$(wc -l <"$work/collect1.err")" -eq 1
check "... which says why (the trainer was killed)" \
  grep -q "partial collect: 1 of 4 runs are not finished: dodont_s1 (failed: step train was killed by signal 9" "$work/collect1.err"
check "... and gathers the 3 finished runs" test "$(ls "$out/results" | wc -l)" -eq 6
check "the failed task said so in one line in its log" \
  grep -q "^sweep: run dodont_s1 failed: step train was killed by signal 9" "$out/logs/slurm-${array}_3.out"
sweep run "$sweep" --backend slurm --out "$out" >"$work/submit2.txt" 2>&1 ||
  die "second submission: $(tail -n 1 "$work/submit2.txt")"
check "the second submission asks for the unfinished run only" \
  grep -q "submitted job array [0-9]*: 1 of 4 runs (indices 3)\$" "$work/submit2.txt"
wait_queue
echo "second submission done after $(elapsed)"

# 8. Collect, then the same files as the local backend's.
sweep collect "$sweep" --out "$out" >"$work/collect.txt" 2>&1
check "collect of the Slurm runs succeeds" test $? -eq 0
check "the collected results equal the local backend's byte for byte" \
  diff -r "$work/local/results" "$out/results"
check "the layout report.py reads: METHOD_sSEED.json and .curve.csv for 2 methods x 2 seeds" \
  test "$(cd "$out/results" && ls | tr '\n' ' ')" = \
  "dodont_s0.curve.csv dodont_s0.json dodont_s1.curve.csv dodont_s1.json metra_s0.curve.csv metra_s0.json metra_s1.curve.csv metra_s1.json "
same_files() {
  for r in metra_s0 metra_s1 dodont_s0 dodont_s1; do
    for f in checkpoint.dodont calibration.dodont eval.json curve.csv eval/skills.json; do
      cmp "$work/local/$r/$f" "$out/$r/$f" || return 1
    done
  done
  cmp "$work/local/oracle.dodont" "$out/oracle.dodont"
}
check "checkpoints, calibration and eval files are bit-identical to the local backend's" same_files
log0="$out/logs/slurm-${array}_0.out"
check "the requeued task ran twice and resumed its training from the checkpoint" \
  grep -q "attempt 2" "$log0"
check "... with --resume" grep -q "step train resumes: .*--resume" "$log0"
check "the interrupted attempt was not marked finished (no task ran twice to the end)" \
  test "$(grep -c 'run metra_s0: done' "$log0")" -eq 1
epochs_once() {  # the killed run's log, settled: epochs 1..40, each once
  python3 -c 'import json, sys; e = [json.loads(l)["epoch"] for l in open(sys.argv[1])]; sys.exit(e != list(range(1, 41)))' "$1"
}
check "the killed run's metrics hold each epoch once after its resume" epochs_once "$out/dodont_s1/metrics.jsonl"
check "no failure is left on record" test -z "$(ls -A "$out/.sweep/failed" 2>/dev/null)"
sweep run "$sweep" --backend slurm --out "$out" >"$work/resubmit.txt" 2>&1
check "a second submission of the finished sweep submits nothing" \
  grep -q "nothing to submit" "$work/resubmit.txt"
check "... and records no new job" \
  test "$(python3 -c 'import json, sys; print(len(json.load(open(sys.argv[1]))))' "$out/.sweep/jobs.json")" -eq 3
echo "total $(elapsed)"
echo "$passes passed, $fails failed"
[ $fails -eq 0 ]
