#!/usr/bin/env python3
"""Tables of a reproduction experiment from its saved eval files, without rerunning anything.

    tools/repro/report.py RESULTS_DIR [--md OUT.md]

RESULTS_DIR holds one `METHOD_sSEED.json` per run: the JSON line `dodont-train eval` prints, which
each experiment script writes to OUT/results/ (and tools/repro/results/ keeps the committed ones). For every method the table gives the
mean over seeds and a 95 % confidence interval (Student's t, n - 1 degrees of freedom), then each
seed's value, so a reader sees both the spread and the effect.
"""
import argparse
import json
import math
import pathlib
import re
import sys

# Two-sided 95 % Student-t quantiles by degrees of freedom (from tables, so no scipy is needed).
T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262}

METRICS = [  # (column, getter)
    ("coverage (bins)", lambda e: e["coverage"]),
    ("safe bins", lambda e: e["safe_bins"]),
    ("hazardous bins", lambda e: e["hazardous_bins"]),
    ("safe coverage", lambda e: e["safe_coverage"]),
    ("run best", lambda e: e["tasks"]["run"]["best_return"]),
    ("run mean", lambda e: e["tasks"]["run"]["mean_return"]),
    ("run backward best", lambda e: e["tasks"]["run_backward"]["best_return"]),
    ("flip best", lambda e: e["tasks"]["flip"]["best_return"]),
    ("goal success", lambda e: e.get("goal_reaching", {}).get("success_rate")),
]


def mean_ci(values):
    n = len(values)
    m = sum(values) / n
    if n < 2:
        return m, float("nan")
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1))
    return m, T95.get(n - 1, 1.96) * sd / math.sqrt(n)


def load(results):
    runs = {}
    for path in sorted(results.glob("*.json")):
        match = re.fullmatch(r"(.+)_s(\d+)", path.stem)
        if not match:
            continue
        try:
            runs.setdefault(match.group(1), {})[int(match.group(2))] = json.loads(path.read_text())
        except (json.JSONDecodeError, OSError) as e:
            sys.exit(f"report.py: {path}: {e}")
    return runs


def fmt(v):
    return "-" if v is None or math.isnan(v) else (f"{v:.2f}" if abs(v) < 10 else f"{v:.1f}")


def table(runs):
    # Only the columns every run has (hazard and goal metrics may be absent).
    cols = [(name, get) for name, get in METRICS
            if all(get(e) is not None for seeds in runs.values() for e in seeds.values())]
    lines = ["| method | seeds | " + " | ".join(name for name, _ in cols) + " |",
             "|---|---|" + "---|" * len(cols)]
    for method, seeds in runs.items():
        cells = []
        for _, get in cols:
            vals = [float(get(seeds[s])) for s in sorted(seeds)]
            m, ci = mean_ci(vals)
            cells.append(f"{fmt(m)} ± {fmt(ci)} ({', '.join(fmt(v) for v in vals)})")
        lines.append(f"| {method} | {len(seeds)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=pathlib.Path)
    ap.add_argument("--md", type=pathlib.Path, help="also write the table to this file")
    a = ap.parse_args()
    if not a.results.is_dir():
        sys.exit(f"report.py: {a.results}: not a directory")
    runs = load(a.results)
    if not runs:
        sys.exit(f"report.py: {a.results}: no METHOD_sSEED.json files")
    text = ("Mean ± 95 % CI over seeds (each seed's value in brackets).\n\n" + table(runs) + "\n")
    print(text)
    if a.md:
        a.md.write_text(text)


if __name__ == "__main__":
    main()
