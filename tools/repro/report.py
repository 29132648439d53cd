#!/usr/bin/env python3
"""Tables and figures of a reproduction experiment from its saved files, without rerunning anything.

    tools/repro/report.py RESULTS_DIR [--md OUT.md] [--svg]

RESULTS_DIR holds one `METHOD_sSEED.json` per run: the JSON line `dodont-train eval` prints, which
each experiment script writes to OUT/results/ (and tools/repro/results/ keeps the committed ones). For every method the table gives the
mean over seeds and a 95 % confidence interval (Student's t, n - 1 degrees of freedom), then each
seed's value, so a reader sees both the spread and the effect.

With --svg, the learning curves too: RESULTS_DIR's `METHOD_sSEED.curve.csv` (the training run's
periodic evaluations: epoch, env_steps, coverage and the best return of each task, from its
metrics.jsonl; `curve` below writes them) become one SVG per metric (coverage.svg, and run.svg,
run_backward.svg, flip.svg for the cheetah, walk.svg, run.svg, upright.svg for the quadruped): each method's mean over seeds with its 95 % interval shaded. Standard library only.

    tools/repro/report.py curve RUN_DIR/metrics.jsonl OUT.curve.csv
"""
import argparse
import json
import math
import pathlib
import re
import sys

# Two-sided 95 % Student-t quantiles by degrees of freedom (from tables, so no scipy is needed).
T95 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262}

def task(name, key):
    return lambda e: e["tasks"].get(name, {}).get(key)


# (column, getter); a getter gives None where a run has no such value (the cheetah's tasks are run,
# run_backward and flip, the quadruped's walk, run and upright; hazard and goal metrics may be absent).
METRICS = [
    ("coverage (bins)", lambda e: e["coverage"]),
    ("safe bins", lambda e: e["safe_bins"]),
    ("hazardous bins", lambda e: e["hazardous_bins"]),
    ("safe coverage", lambda e: e["safe_coverage"]),
    ("run best", task("run", "best_return")),
    ("run mean", task("run", "mean_return")),
    ("run backward best", task("run_backward", "best_return")),
    ("flip best", task("flip", "best_return")),
    ("walk best", task("walk", "best_return")),
    ("upright best", task("upright", "best_return")),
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
    # Only the columns every run has.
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


CURVE_TITLES = {"coverage": "coverage of the evaluation's skills (1 m bins: x for the cheetah, x-y for the quadruped)",
                "run": "best zero-shot run return", "run_backward": "best zero-shot run-backward return",
                "flip": "best zero-shot flip return", "walk": "best zero-shot walk return",
                "upright": "best zero-shot upright return"}
COLOURS = {"metra": "#1f77b4", "dodont": "#d62728", "oracle": "#2ca02c"}


def write_curve(metrics, out):
    """The periodic evaluations of a training run's metrics.jsonl, as a small CSV: epoch, env_steps,
    coverage, then the best return of each of the robot's tasks (the eval_best_TASK fields)."""
    evals = [m for m in map(json.loads, metrics.read_text().splitlines()) if "eval_coverage" in m]
    if not evals:
        sys.exit(f"report.py: {metrics}: no evaluation lines (eval_coverage)")
    tasks = [k[len("eval_best_"):] for k in evals[0] if k.startswith("eval_best_")]
    head = ["epoch", "env_steps", "coverage"] + tasks
    rows = [[m["epoch"], m["env_steps"], m["eval_coverage"]] + [m["eval_best_" + t] for t in tasks]
            for m in evals]
    out.write_text(",".join(head) + "\n" + "".join(",".join(f"{v:g}" for v in r) + "\n" for r in rows))


def load_curves(results):
    curves = {}  # method -> seed -> {epoch: row}
    for path in sorted(results.glob("*.curve.csv")):
        match = re.fullmatch(r"(.+)_s(\d+)\.curve", path.stem)
        if not match:
            continue
        lines = path.read_text().splitlines()
        head = lines[0].split(",")
        rows = [dict(zip(head, map(float, l.split(",")))) for l in lines[1:] if l]
        curves.setdefault(match.group(1), {})[int(match.group(2))] = {int(r["epoch"]): r for r in rows}
    return curves


def svg_curves(curves, metric):
    """Mean over seeds and the shaded 95 % interval, per method, against env steps."""
    w, h, left, right, top, bottom = 640, 360, 60, 110, 30, 45
    series = {}
    for method, seeds in curves.items():
        epochs = sorted(set.intersection(*(set(c) for c in seeds.values())))
        pts = []
        for e in epochs:
            m, ci = mean_ci([seeds[s][e][metric] for s in sorted(seeds)])
            pts.append((next(iter(seeds.values()))[e]["env_steps"], m, 0.0 if math.isnan(ci) else ci))
        series[method] = (len(seeds), pts)
    xmax = max(p[0] for _, pts in series.values() for p in pts)
    ymax = max(p[1] + p[2] for _, pts in series.values() for p in pts) * 1.05 or 1.0
    ymin = min(0.0, min(p[1] - p[2] for _, pts in series.values() for p in pts))
    X = lambda x: left + (w - left - right) * x / xmax
    Y = lambda y: top + (h - top - bottom) * (1 - (y - ymin) / (ymax - ymin))
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" '
           f'font-size="12"><rect width="{w}" height="{h}" fill="white"/>',
           f'<text x="{left}" y="18" font-size="14">{CURVE_TITLES[metric]}</text>',
           f'<line x1="{left}" y1="{Y(ymin)}" x2="{w - right}" y2="{Y(ymin)}" stroke="black"/>',
           f'<line x1="{left}" y1="{top}" x2="{left}" y2="{Y(ymin)}" stroke="black"/>']
    for k in range(5):
        xv, yv = xmax * k / 4, ymin + (ymax - ymin) * k / 4
        out.append(f'<text x="{X(xv):.1f}" y="{h - bottom + 16}" text-anchor="middle">{xv / 1e6:.2g}M</text>')
        out.append(f'<text x="{left - 6}" y="{Y(yv) + 4:.1f}" text-anchor="end">{yv:.3g}</text>')
    out.append(f'<text x="{(left + w - right) / 2}" y="{h - 8}" text-anchor="middle">env steps</text>')
    for i, (method, (n, pts)) in enumerate(series.items()):
        c = COLOURS.get(method, "#555555")
        band = [(X(x), Y(m + ci)) for x, m, ci in pts] + [(X(x), Y(m - ci)) for x, m, ci in reversed(pts)]
        out.append('<polygon fill="' + c + '" fill-opacity="0.18" stroke="none" points="' +
                   " ".join(f"{a:.1f},{b:.1f}" for a, b in band) + '"/>')
        out.append('<polyline fill="none" stroke="' + c + '" stroke-width="2" points="' +
                   " ".join(f"{X(x):.1f},{Y(m):.1f}" for x, m, _ in pts) + '"/>')
        out.append(f'<text x="{w - right + 8}" y="{top + 16 * (i + 1)}" fill="{c}">{method} ({n} seeds)</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "curve":
        if len(sys.argv) != 4:
            sys.exit("usage: report.py curve METRICS.jsonl OUT.curve.csv")
        write_curve(pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3]))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=pathlib.Path)
    ap.add_argument("--md", type=pathlib.Path, help="also write the table to this file")
    ap.add_argument("--svg", action="store_true", help="also the learning curves, as SVG files")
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
    if a.svg:
        curves = load_curves(a.results)
        if not curves:
            sys.exit(f"report.py: {a.results}: no METHOD_sSEED.curve.csv files for --svg")
        columns = [set(row) for seeds in curves.values() for rows in seeds.values() for row in rows.values()]
        for metric in CURVE_TITLES:  # the metrics every curve has
            if all(metric in c for c in columns):
                (a.results / f"{metric}.svg").write_text(svg_curves(curves, metric))


if __name__ == "__main__":
    main()
