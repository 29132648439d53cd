#!/usr/bin/env python3
"""The learning curve of a skills run, for any robot: the periodic evaluations in its metrics.jsonl
as CSV, `epoch,env_steps,coverage,TASK...` with the best zero-shot return of each of the robot's
tasks (point mass: reach, move_right). tools/repro/report.py curve writes the same columns for the
cheetah's tasks (run, run_backward, flip), which its figures read.

    tools/sweep/curve.py RUN_DIR/metrics.jsonl OUT.curve.csv
"""
import json
import pathlib
import sys


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: curve.py METRICS.jsonl OUT.curve.csv")
    metrics, out = map(pathlib.Path, sys.argv[1:])
    rows, tasks = [], None
    for line in metrics.read_text().splitlines():
        m = json.loads(line)
        if "eval_coverage" not in m:
            continue
        names = [k[len("eval_best_"):] for k in m if k.startswith("eval_best_")]
        tasks = tasks or names
        if names != tasks:
            sys.exit(f"curve.py: {metrics}: epoch {m['epoch']} evaluates other tasks ({names})")
        rows.append([m["epoch"], m["env_steps"], m["eval_coverage"]] +
                    [m["eval_best_" + t] for t in tasks])
    if not rows:
        sys.exit(f"curve.py: {metrics}: no evaluation lines (eval_coverage)")
    out.write_text(",".join(["epoch", "env_steps", "coverage"] + tasks) + "\n" +
                   "".join(",".join(f"{v:g}" for v in r) + "\n" for r in rows))


if __name__ == "__main__":
    main()
