# Payload of vm_run_v4l2_camera: dodont-run live on vcan0/vcan1 against dodont-simbus with its
# safety scored from vivid's camera (/dev/video0, 640x480 YUYV -> 64x64 RGB) by an 8x8 instruction
# CNN, then the run replayed from its candump log and frame log: the same safety decisions.
# The model (a synthetic policy and instruction network, exported on the host) allows frames up
# to 300 ms old: TCG delivers vivid's 25 fps frames and runs the loop far slower than a robot.
rc=0
. /payload/payload_lib.sh

[ -c /dev/video0 ] || { echo "FAIL no /dev/video0"; exit 1; }
# The host VM tests' slowed profile (payload_lib.sh; tests/integration/host/host_payload.sh says why).
slowed_cheetah_profile /tmp/vm.json
PROF=/tmp/vm.json
export DODONT_MODELS_DIR=/payload
dodont-simbus --robot cheetah --profile $PROF --can vcan0,vcan1 --physics-dt-us 2000 \
  --watchdog-ms 100 > /tmp/sim.out 2> /tmp/sim.err &
sim=$!
wait_bound vcan1 && wait_for /tmp/sim.err 100 'real time' || { fail "simbus started"; cat /tmp/sim.err; }

# ---- live: 4 s with the camera ----
timeout 90 dodont-run --model /payload/vm_pixel.ddnt --profile $PROF --can vcan0,vcan1 \
  --skill 0.6,0.8 --camera v4l2:/dev/video0 --camera-size 640x480 --duration 4 \
  --log /tmp/run.log --frames-log /tmp/run.frames > /tmp/run.out 2> /tmp/run.err; s=$?
cat /tmp/run.err
check "dodont-run --camera v4l2 --duration 4: exit 0, got $s" [ $s = 0 ]
check "the camera is vivid at 640x480 YUYV, converted to 64x64 RGB" \
  grep -q 'camera v4l2:/dev/video0 (vivid) 640x480 YUYV every 40.0 ms -> 64x64 RGB' /tmp/run.err
check "the runner scores from camera frames" grep -q 'from 64x64 camera frames (max age 300.0 ms)' /tmp/run.err
frames=$(sed -n 's/.*camera v4l2:\/dev\/video0: \([0-9]*\) frames.*/\1/p' /tmp/run.err)
check "the runner got vivid's frames (${frames:-none} in 4 s at 25 fps)" [ "${frames:-0}" -ge 40 ]
live=$(grep -c 'runner: step' /tmp/run.err)
grep 'runner: step' /tmp/run.err | sed 's/ t [0-9.]*:/:/' > /tmp/live.decisions

# ---- replay: the candump log and the frame log ----
timeout 60 dodont-run --model /payload/vm_pixel.ddnt --profile $PROF --replay /tmp/run.log \
  --frames /tmp/run.frames -o /tmp/replay.log > /tmp/replay.out 2> /tmp/replay.err; s=$?
tail -n 4 /tmp/replay.err
check "dodont-run --replay --frames: exit 0, got $s" [ $s = 0 ]
check "the replay stops where the frame log ends" grep -q 'the frame log ends at step' /tmp/replay.err
grep 'runner: step' /tmp/replay.err | sed 's/ t [0-9.]*:/:/' > /tmp/replay.decisions
if cmp -s /tmp/live.decisions /tmp/replay.decisions && [ "$live" -gt 0 ]; then
  ok "the replay repeats the live run's $live safety decisions"
else
  fail "live and replayed decisions differ ($live live)"; diff /tmp/live.decisions /tmp/replay.decisions | head
fi

# ---- refusals, one line each, nothing enabled ----
timeout 30 dodont-run --model /payload/vm_pixel.ddnt --profile $PROF --can vcan0,vcan1 \
  --skill 0.6,0.8 --duration 1 > /dev/null 2> /tmp/nocam.err; s=$?
check "no camera for a model scored from frames: exit 1, one line ($(cat /tmp/nocam.err))" \
  [ $s = 1 ] && [ "$(wc -l < /tmp/nocam.err)" = 1 ] && grep -q 'give a camera' /tmp/nocam.err
timeout 30 dodont-run --model /payload/vm_pixel.ddnt --profile $PROF --can vcan0,vcan1 \
  --skill 0.6,0.8 --camera v4l2:/dev/video7 --duration 1 > /dev/null 2> /tmp/missing.err; s=$?
check "a missing camera device: exit 1, one line naming it ($(cat /tmp/missing.err))" \
  [ $s = 1 ] && [ "$(wc -l < /tmp/missing.err)" = 1 ] && grep -q '/dev/video7' /tmp/missing.err
timeout 30 dodont-run --model /payload/vm_pixel_fast.ddnt --profile $PROF --can vcan0,vcan1 \
  --skill 0.6,0.8 --camera v4l2:/dev/video0 --duration 1 > /dev/null 2> /tmp/slow.err; s=$?
check "a camera slower than the frame age bound: exit 1, one line ($(cat /tmp/slow.err))" \
  [ $s = 1 ] && [ "$(wc -l < /tmp/slow.err)" = 1 ] && grep -q 'every 40.0 ms' /tmp/slow.err

kill -TERM $sim; wait $sim
exit $rc
