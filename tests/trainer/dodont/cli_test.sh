#!/bin/sh
# dodont-train: bad input gives exactly one line on stderr and a non-zero exit; help exits 0.
bin="$1"
. "$(dirname "$0")/../cli_check.sh"
check
check skills
check skills --env dog --out "$tmp/x"
check skills --env point --epochs zero --out "$tmp/x"
check skills --env point --epochs 0 --out "$tmp/x"
check skills --env point --out "$tmp/x" --resume
check skills --env point --out "$tmp/x" --variant dodont
check skills --env point --out "$tmp/x" --instruction "$tmp/missing.dodont"
check skills --env point --out "$tmp/x" --set bogus=1
check eval "$tmp/missing.dodont"
check eval random:point --hazard-side up
check nosuchcommand
check expert --env point --task fly --out "$tmp/x"
check expert --env point --out "$tmp/x"
check expert --env point --task reach --steps -3 --out "$tmp/x"
check controller --skills "$tmp/missing.dodont" --out "$tmp/x"
check controller --skills "$tmp/missing.dodont" --interval 0 --out "$tmp/x"
check expert --env point --task reach --out "$tmp/x" --resume
check eval random:point --videos 2 --out "$tmp/x"
check eval random:point --goals -1
"$bin" skills --help >/dev/null || { echo "FAIL: skills --help"; fail=1; }
"$bin" eval random:point --trajectories 4 --hazard-side left --out "$tmp/e" >"$tmp/j" || { echo "FAIL: eval random"; fail=1; }
grep -q '"coverage":' "$tmp/j" || { echo "FAIL: eval json"; fail=1; }
[ -s "$tmp/e/paths.png" ] && [ -s "$tmp/e/paths.csv" ] || { echo "FAIL: eval outputs"; fail=1; }
# expert -> checkpoint with graph policy; skills -> controller -> eval with goals, plots, videos.
q="--quiet --width 16"
"$bin" expert --env point --task move_right --steps 600 --set warmup=300 --set eval_every=300 $q \
  --out "$tmp/expert" || { echo "FAIL: expert"; fail=1; }
[ -s "$tmp/expert/checkpoint.dodont" ] && grep -q '"eval_return"' "$tmp/expert/metrics.jsonl" ||
  { echo "FAIL: expert outputs"; fail=1; }
# --resume goes on to a larger --steps; another task is refused with one line.
"$bin" expert --env point --task move_right --steps 1000 --set warmup=300 --set eval_every=300 $q \
  --out "$tmp/expert" --resume || { echo "FAIL: expert --resume"; fail=1; }
[ -s "$tmp/expert/replay-1000.dodont" ] && [ ! -e "$tmp/expert/replay-600.dodont" ] ||
  { echo "FAIL: expert --resume replay files"; ls "$tmp/expert"; fail=1; }
check expert --env point --task reach --steps 1200 $q --out "$tmp/expert" --resume
"$bin" skills --env point --epochs 2 --set min_buffer_size=256 --set eval_every=1 $q \
  --out "$tmp/skills" || { echo "FAIL: skills"; fail=1; }
grep -q '"eval_coverage"' "$tmp/skills/metrics.jsonl" || { echo "FAIL: eval_coverage"; fail=1; }
"$bin" controller --skills "$tmp/skills/checkpoint.dodont" --steps 80 --set warmup=40 \
  --set batch_size=32 --set eval_every=40 $q --out "$tmp/ctl" || { echo "FAIL: controller"; fail=1; }
"$bin" eval "$tmp/ctl/checkpoint.dodont" --trajectories 4 --goals 4 --plots "$tmp/plots" \
  --metrics "$tmp/skills/metrics.jsonl" --videos 1 --video-format mkv >"$tmp/j" ||
  { echo "FAIL: eval controller"; fail=1; }
grep -q '"goal_reaching":{"goals":4' "$tmp/j" && grep -q '"controller":{"goals":4' "$tmp/j" ||
  { echo "FAIL: eval goal json"; cat "$tmp/j"; fail=1; }
for f in paths.png coverage.png skill_00.mkv; do
  [ -s "$tmp/plots/$f" ] || { echo "FAIL: eval wrote no $f"; fail=1; }
done
# Each evaluated skill's returns and z, and the best skill per task as named skills to export.
[ "$(wc -l <"$tmp/plots/skills.csv")" -eq 5 ] && head -n 1 "$tmp/plots/skills.csv" | grep -q '^trajectory,reset_seed,reach_return,move_right_return,z0,z1,z2,z3$' ||
  { echo "FAIL: eval skills.csv"; cat "$tmp/plots/skills.csv"; fail=1; }
grep -q '^{"reach": \[' "$tmp/plots/skills.json" && grep -q '"move_right": \[' "$tmp/plots/skills.json" ||
  { echo "FAIL: eval skills.json"; cat "$tmp/plots/skills.json"; fail=1; }
exit $fail
