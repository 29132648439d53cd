#!/bin/sh
# dodont-train instruction / distill: each bad input file (corrupt, empty, unreadable, too short)
# gives exactly one stderr line naming it and a non-zero exit, and an existing --out is untouched.
# usage: cli_test.sh DODONT_TRAIN DODONT_RENDER
train="$1"
render="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0

# Good inputs: one short Do and one short Don't episode (videos + state CSVs).
"$render" --env point_mass --controller move-right --max-steps 8 --out "$tmp/do" 2>/dev/null &&
  "$render" --env point_mass --controller move-left --max-steps 8 --out "$tmp/dont" 2>/dev/null ||
  { echo "FAIL: dodont-render could not make the test videos"; exit 1; }
do_video="$tmp/do/move-right_0000.mkv"
dont_video="$tmp/dont/move-left_0000.mkv"
[ -s "$do_video" ] && [ -s "$dont_video" ] || { echo "FAIL: no rendered videos"; exit 1; }

for f in "$tmp/do/move-right_0000.camera.json" "$tmp/dont/move-left_0000.camera.json"; do
  grep -q '"camera":"follow:torso"' "$f" || { echo "FAIL: no camera record $f"; exit 1; }
done
# Videos of another view: a cheetah episode, and a point-mass one at another size.
"$render" --env cheetah --random --max-steps 4 --out "$tmp/cheetah" 2>/dev/null &&
  "$render" --env point_mass --controller move-left --max-steps 4 --size 32 --out "$tmp/small" \
    2>/dev/null || { echo "FAIL: dodont-render (other views)"; exit 1; }

# Bad videos.
head -c 4096 /dev/urandom >"$tmp/corrupt.mkv"
: >"$tmp/empty.mkv"
"$render" --env point_mass --controller move-right --max-steps 0 --out "$tmp/short" 2>/dev/null
short="$tmp/short/move-right_0000.mkv"
# Bad trajectories.
: >"$tmp/empty.csv"
printf 'step,obs0,obs1\n0,1,zz\n' >"$tmp/corrupt.csv"
cp "$tmp/short/move-right_0000.csv" "$tmp/short.csv"  # one row: no transition
printf 'not a checkpoint' >"$tmp/corrupt.ddnt"

# The output checkpoint that every failing run must leave as it is.
printf 'previous checkpoint\n' >"$tmp/out.ddnt"
before=$(cksum <"$tmp/out.ddnt")

# expect NAME ARGS...: exit non-zero, one stderr line that mentions NAME, --out unchanged.
expect() {
  name="$1"
  shift
  "$train" "$@" >"$tmp/stdout" 2>"$tmp/stderr"
  rc=$?
  lines=$(wc -l <"$tmp/stderr")
  if [ "$rc" -eq 0 ] || [ "$lines" -ne 1 ] || ! grep -qF -- "$name" "$tmp/stderr"; then
    echo "FAIL: dodont-train $* -> exit $rc, $lines stderr line(s), expected one naming $name:"
    cat "$tmp/stderr"
    fail=1
  fi
  if [ "$(cksum <"$tmp/out.ddnt")" != "$before" ]; then
    echo "FAIL: dodont-train $* changed the existing output checkpoint"
    fail=1
    printf 'previous checkpoint\n' >"$tmp/out.ddnt"
  fi
}

out="--out $tmp/out.ddnt"
# instruction: each bad video as a Do and as a Don't input.
for bad in "$tmp/corrupt.mkv" "$tmp/empty.mkv" "$short" "$tmp/missing.mkv"; do
  expect "$bad" instruction --do "$do_video" "$bad" --dont "$dont_video" $out
  expect "$bad" instruction --do "$do_video" --dont "$bad" "$dont_video" $out
done
mkdir "$tmp/novideos"
expect "$tmp/novideos" instruction --do "$tmp/novideos" --dont "$dont_video" $out
if [ "$(id -u)" -ne 0 ]; then  # root reads any file: the unreadable case needs another user
  cp "$do_video" "$tmp/locked.mkv" && chmod 000 "$tmp/locked.mkv"
  expect "$tmp/locked.mkv" instruction --do "$tmp/locked.mkv" --dont "$dont_video" $out
fi
# Videos filmed with different cameras, or at another size than the network's, name the file.
expect "$tmp/cheetah/random_0000.camera.json" instruction --do "$do_video" \
  --dont "$tmp/cheetah/random_0000.mkv" $out
expect "$tmp/small/move-left_0000.camera.json" instruction --do "$do_video" \
  --dont "$tmp/small/move-left_0000.mkv" $out
expect "--env" instruction --do "$do_video" --dont "$dont_video" --env dog $out
expect "$tmp/do/move-right_0000.camera.json" instruction --do "$do_video" --dont "$dont_video" \
  --env cheetah $out
# Missing or bad options name the option.
expect "--dont" instruction --do "$do_video" $out
expect "--epochs" instruction --do "$do_video" --dont "$dont_video" --epochs 0 $out

# distill, labelled: each bad trajectory file.
for bad in "$tmp/empty.csv" "$tmp/corrupt.csv" "$tmp/short.csv" "$tmp/missing.csv"; do
  expect "$bad" distill --do "$tmp/do/move-right_0000.csv" "$bad" \
    --dont "$tmp/dont/move-left_0000.csv" $out
done
# distill from a teacher: a bad checkpoint, a bad replay file.
expect "$tmp/corrupt.ddnt" distill --instruction "$tmp/corrupt.ddnt" --env point_mass \
  --data "$tmp/do/move-right_0000.csv" $out
expect "$tmp/missing.ddnt" distill --instruction "$tmp/missing.ddnt" --env point_mass \
  --data "$tmp/do/move-right_0000.csv" $out

# Success paths write a checkpoint (so the checks above can fail for the right reason).
"$train" instruction --do "$do_video" --dont "$dont_video" --epochs 1 --epoch-pairs 0 --batch 16 \
  --val-fraction 0 --out "$tmp/ok.ddnt" 2>"$tmp/stderr" ||
  { echo "FAIL: instruction on good videos:"; cat "$tmp/stderr"; fail=1; }
[ -s "$tmp/ok.ddnt" ] || { echo "FAIL: instruction wrote no checkpoint"; fail=1; }
# Separately rendered validation videos: every given video trains, the others only validate.
"$render" --env point_mass --controller move-right --max-steps 8 --seed 7 --out "$tmp/val_do" \
  2>/dev/null && "$render" --env point_mass --controller move-left --max-steps 8 --seed 7 \
  --out "$tmp/val_dont" 2>/dev/null || { echo "FAIL: dodont-render (validation videos)"; exit 1; }
"$train" instruction --do "$do_video" --dont "$dont_video" --val-do "$tmp/val_do" \
  --val-dont "$tmp/val_dont" --epochs 1 --epoch-pairs 0 --batch 16 --out "$tmp/val.ddnt" \
  2>"$tmp/stderr" || { echo "FAIL: instruction with --val-do/--val-dont:"; cat "$tmp/stderr"; fail=1; }
grep -q "1 Do and 1 Don't videos, 2 train / 2 held-out videos" "$tmp/stderr" ||
  { echo "FAIL: --val-do/--val-dont did not train on both given videos:"; cat "$tmp/stderr"; fail=1; }
expect "--val-dont" instruction --do "$do_video" --dont "$dont_video" --val-do "$tmp/val_do" $out
expect "--val-fraction" instruction --do "$do_video" --dont "$dont_video" --val-do "$tmp/val_do" \
  --val-dont "$tmp/val_dont" --val-fraction 0.5 $out
expect "$tmp/short.csv" distill --instruction "$tmp/ok.ddnt" --env point_mass \
  --data "$tmp/short.csv" $out
"$train" distill --instruction "$tmp/ok.ddnt" --env point_mass --epochs 1 \
  --data "$tmp/do/move-right_0000.csv" "$tmp/dont/move-left_0000.csv" \
  --out "$tmp/safety.ddnt" 2>"$tmp/stderr" ||
  { echo "FAIL: distill from the teacher:"; cat "$tmp/stderr"; fail=1; }
[ -s "$tmp/safety.ddnt" ] || { echo "FAIL: distill wrote no checkpoint"; fail=1; }
# The pixel scorer in skill learning: renders at the checkpoint's camera; another robot's view is
# one error naming the camera, for skills and for distillation alike.
"$train" skills --env point --instruction "$tmp/ok.ddnt" --epochs 1 --quiet \
  --set episodes_per_epoch=1 --set min_buffer_size=100000 --set width=32 --out "$tmp/skills" \
  2>"$tmp/stderr" || { echo "FAIL: skills with the pixel scorer:"; cat "$tmp/stderr"; fail=1; }
grep -q '"mean_p_hat"' "$tmp/skills/metrics.jsonl" 2>/dev/null ||
  { echo "FAIL: skills with the pixel scorer wrote no metrics"; fail=1; }
expect "camera 'follow:torso' (follow) vs 'side' (trackcom)" skills --env cheetah \
  --instruction "$tmp/ok.ddnt" --epochs 1 --out "$tmp/skills_cheetah"
expect "camera 'follow:torso' (follow) vs 'side' (trackcom)" distill --instruction "$tmp/ok.ddnt" \
  --env cheetah --data "$tmp/cheetah/random_0000.csv" $out
"$train" instruction --help >/dev/null || { echo "FAIL: instruction --help"; fail=1; }
"$train" distill --help >/dev/null || { echo "FAIL: distill --help"; fail=1; }
exit $fail
