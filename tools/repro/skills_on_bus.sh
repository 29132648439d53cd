#!/usr/bin/env bash
# skills_on_bus.sh: trained cheetah or quadruped skills on the simulated CAN bus against the float
# policy (issue "trained skills on the robot"). For each skills run folder: evaluate its 48 skills,
# pick five that move (cheetah: the two best forward runs, the two best backward runs, the best
# flip; quadruped: the five that travel farthest, scored on the walk reward), add
# calibration rows from rollouts of the final policy, export skills to one fixed-point file (the
# exporter chooses 16x8 or 16x16 per layer for the action-error budget), then run each skill
# through the body-state node, dodont-run's live loop, the bridge, the MIT codec and the lockstep
# simbus, against the float policy in the trainer's env from the same reset states, and print the
# gap of the mean returns over EPISODES reset seeds with its 95 % interval (paired by seed: one
# episode of a lively skill is chaotic), and the gap to the env observing 2 ms late as the bus
# does (what the bus adds beyond that latency).
#
#   tools/repro/skills_on_bus.sh OUT RUN_DIR...     (a table in OUT/table.md)
#
# Environment: BIN (build/bin), PROFILE (models/profiles/ENV.json for the run's env), EPISODES
# (16), BUDGET (the export's action-error budget, 0.01).
set -euo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
bin=${BIN:-$src/build/bin}
episodes=${EPISODES:-16}
budget=${BUDGET:-0.01}
[ "$episodes" -ge 2 ] || { echo "skills_on_bus: EPISODES must be at least 2" >&2; exit 1; }
[ $# -ge 2 ] || { echo "usage: skills_on_bus.sh OUT RUN_DIR..." >&2; exit 1; }
out=$1
shift
mkdir -p "$out"
table=$out/table.md
{
  echo "| run | skill | task | env return | env, 2 ms late | bus return | gap (95 % interval) | gap to env 2 ms late (95 %) | export: max action error, 16x16 layers |"
  echo "|---|---|---|---|---|---|---|---|---|"
} >"$table"
for run in "$@"; do
  name=$(basename "$run")
  ckpt=$run/checkpoint.dodont
  [ -f "$ckpt" ] || { echo "skills_on_bus: $ckpt: no checkpoint" >&2; exit 1; }
  w=$out/$name
  mkdir -p "$w"
  if [ ! -f "$w/eval/skills.csv" ]; then
    "$bin/dodont-train" eval "$ckpt" --goals 0 --out "$w/eval" >"$w/eval.json" 2>"$w/eval.log"
  fi
  env=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["env"])' "$w/eval.json")
  profile=${PROFILE:-$src/models/profiles/$env.json}
  # Five skills that move: columns trajectory,reset_seed,TASK_return...,z...; paths x, y per step
  python3 - "$w/eval/skills.csv" "$w/skills.json" "$w/skills.tsv" "$w/eval/paths.csv" <<'PY'
import csv, json, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
zs = lambda r: [float(r[k]) for k in r if k.startswith("z")]
picked, names = [], {}
if "run_backward_return" in rows[0]:  # the cheetah
    for task, n in (("run", 2), ("run_backward", 2), ("flip", 1)):
        best = sorted(rows, key=lambda r: -float(r[task + "_return"]))
        for i, r in enumerate([r for r in best if r["trajectory"] not in picked][:n]):
            picked.append(r["trajectory"])
            names[f"{task}{i + 1}"] = (r, task)
else:  # the quadruped: the farthest travellers in the x-y plane
    end = {}
    for p in csv.DictReader(open(sys.argv[4])):
        end[p["trajectory"]] = math.hypot(float(p["x"]), float(p["y"]))
    far = sorted(rows, key=lambda r: -end[r["trajectory"]])[:5]
    for i, r in enumerate(far):
        names[f"move{i + 1}"] = (r, "walk")
json.dump({k: zs(r) for k, (r, _) in names.items()}, open(sys.argv[2], "w"))
with open(sys.argv[3], "w") as f:
    for k, (r, task) in names.items():
        f.write(f"{k}\t{task}\t{r['reset_seed']}\n")
PY
  if [ ! -f "$w/calibration.dodont" ]; then
    "$bin/dodont-train" calibrate "$ckpt" --from "$run/calibration.dodont" -o "$w/calibration.dodont" \
      >"$w/calibrate.log" 2>&1
  fi
  "$bin/dodont-export" quantize "$ckpt" --calib "$w/calibration.dodont" --skills "$w/skills.json" \
    --max-action-error "$budget" -o "$w/robot.ddnt" --report "$w/report.json" >"$w/export.log" 2>&1 ||
    { echo "skills_on_bus: export of $ckpt failed:" >&2; tail -n 5 "$w/export.log" >&2; exit 1; }
  export_summary=$(python3 - "$w/report.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
for g in r["graphs"]:
    if g["graph"] == "policy":
        wide = [l["layer"] for l in g.get("precision", []) if l.get("precision") == "16x16"]
        print(f"{100 * g['action']['max_error_fraction']:.2f} %, {', '.join(map(str, wide)) or 'none'}")
PY
)
  while IFS=$'\t' read -r skill task _; do
    "$bin/dodont-simbus-compare" --profile "$profile" --model "$w/robot.ddnt" --checkpoint "$ckpt" \
      --skill "$skill" --task "$task" --episodes "$episodes" >"$w/$skill.log" 2>&1 || true
    row=$(python3 - "$w/$skill.log" <<'PY'
import re, sys
text = open(sys.argv[1]).read()
m = re.search(r"trainer env ([-0-9.]+), trainer env observing 2 ms late ([-0-9.]+), bus ([-0-9.]+)", text)
ci = re.search(r"paired bus - env: .*?\(95 %, ([-+0-9.]+)% \+- ([0-9.]+)%\); "
               r"bus - env 2 ms late: .*?\(([-+0-9.]+)% \+- ([0-9.]+)%\)", text)
if m and ci:
    env, late, bus = map(float, m.groups())
    g, gh, l, lh = ci.groups()
    print(f"{env:.2f} | {late:.2f} | {bus:.2f} | {float(g):+.1f} % +- {float(gh):.1f} | "
          f"{float(l):+.1f} % +- {float(lh):.1f}")
PY
)
    echo "| $name | $skill | $task | ${row:-failed, see $w/$skill.log | | | |} | $export_summary |" |
      tee -a "$table"
  done <"$w/skills.tsv"
done
echo "skills_on_bus: table in $table"
