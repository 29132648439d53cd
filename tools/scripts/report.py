#!/usr/bin/env python3
"""The demo's summary: a table on the terminal and OUT/report.html, from the files demo.sh kept.

    tools/scripts/report.py OUT

Reads what the stages wrote (instruction.jsonl, METHOD/eval.json and eval/*.png, media/*.mp4,
export.json, bus_*.log, stages.tsv) and links images and videos by relative path, so the page
opens from the folder with no server (file://) and moves with it. A stage whose files are missing
is left out of the page and named on stderr; no stage at all is an error (exit 1).
Standard library only.
"""
import argparse
import html
import json
import pathlib
import re
import sys

METHODS = ("metra", "dodont")
EVAL_ROWS = [  # (label, getter)
    ("x coverage (1 m bins)", lambda e: e["coverage"]),
    ("safe bins (x >= 0)", lambda e: e["safe_bins"]),
    ("hazardous bins (x < 0)", lambda e: e["hazardous_bins"]),
    ("run: best return", lambda e: e["tasks"]["run"]["best_return"]),
    ("run: mean return", lambda e: e["tasks"]["run"]["mean_return"]),
    ("run backward: best return", lambda e: e["tasks"]["run_backward"]["best_return"]),
    ("flip: best return", lambda e: e["tasks"]["flip"]["best_return"]),
    ("zero-shot goal success", lambda e: e["goal_reaching"]["success_rate"]),
]
SUMMARY_ROWS = {"x coverage (1 m bins)", "hazardous bins (x < 0)", "run: best return",
                "run backward: best return"}  # the eval rows the terminal summary repeats


def read_json(path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def read_jsonl(path):
    try:
        return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    except (OSError, ValueError):
        return None


def grep(path, pattern):
    """The lines of a log that match, or [] when it is missing."""
    try:
        return [l for l in path.read_text().splitlines() if re.search(pattern, l)]
    except OSError:
        return []


def caption(stem):
    """'dodont_run_backward_0000' -> 'dodont: run backward'."""
    stem = re.sub(r"_\d+$", "", stem)
    who, _, what = stem.partition("_")
    return f"{who}: {what.replace('_', ' ')}"


def fmt(v):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 10 else f"{v:.1f}"
    return str(v)


def get(fn, e):
    try:
        return fn(e)
    except (KeyError, TypeError):
        return None


class Report:
    def __init__(self, out):
        self.out = out
        self.html = []
        self.summary = []  # (what, value) for the terminal
        self.missing = []

    def rel(self, path):
        return path.relative_to(self.out).as_posix()

    def h2(self, text):
        self.html.append(f"<h2>{html.escape(text)}</h2>")

    def p(self, text):
        self.html.append(f"<p>{html.escape(text)}</p>")

    def pre(self, lines):
        if lines:
            self.html.append("<pre>" + html.escape("\n".join(lines)) + "</pre>")

    def table(self, head, rows):
        t = ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
        for r in rows:
            t.append("<tr>" + "".join(
                f'<td class="num">{fmt(c)}</td>' if isinstance(c, (int, float)) else
                f"<td>{html.escape(fmt(c))}</td>" for c in r) + "</tr>")
        self.html.append("\n".join(t) + "</table>")

    def figures(self, items):  # [(path, caption)]; images and videos
        cells = []
        for path, caption in items:
            if not path.is_file():
                self.missing.append(self.rel(path))
                continue
            src = html.escape(self.rel(path))
            if path.suffix == ".mp4":
                media = f'<video src="{src}" controls loop muted preload="auto"></video>'
            else:
                media = f'<img src="{src}" alt="{html.escape(caption)}">'
            cells.append(f"<figure>{media}<figcaption>{html.escape(caption)}</figcaption></figure>")
        if cells:
            self.html.append('<div class="row">' + "".join(cells) + "</div>")

    def stages(self):
        rows = []
        try:
            for line in (self.out / "stages.tsv").read_text().splitlines():
                seconds, name = line.split("\t", 1)
                rows.append((int(seconds), name))
        except (OSError, ValueError):
            return
        self.h2("Stages")
        self.table(["started at (min:s)", "stage"], [(f"{s // 60}:{s % 60:02d}", n) for s, n in rows])
        if rows:
            self.summary.append(("wall time after the build", f"{rows[-1][0] // 60} min {rows[-1][0] % 60} s"))

    def videos(self):
        media = sorted((self.out / "media").glob("*.mp4")) if (self.out / "media").is_dir() else []
        demos = [m for m in media if m.stem.startswith(("do_", "dont_"))]
        if not demos:
            return False
        self.h2("1. Do's and Don'ts")
        self.p("One video of each source, re-rendered as H.264 for the browser (the training videos "
               "are lossless FFV1 in do/, dont/ and val/).")
        self.figures([(m, caption(m.stem) + " expert") for m in demos])
        return True

    def instruction(self):
        rows = read_jsonl(self.out / "instruction.jsonl")
        if not rows:
            return False
        self.h2("2. The instruction network")
        last = rows[-1]
        self.p(f"Held-out videos: accuracy {last.get('val_accuracy', 0):.3f}, "
               f"AUC {last.get('val_auc', 0):.3f} after {last['epoch']} epochs.")
        self.table(["epoch", "train loss", "train accuracy", "held-out accuracy", "held-out AUC"],
                   [(r["epoch"], r.get("train_loss"), r.get("train_accuracy"), r.get("val_accuracy"),
                     r.get("val_auc")) for r in rows])
        self.summary.append(("instruction network, held-out accuracy / AUC",
                             f"{last.get('val_accuracy', 0):.3f} / {last.get('val_auc', 0):.3f}"))
        return True

    def skills(self):
        evals = {m: read_json(self.out / m / "eval.json") for m in METHODS}
        evals = {m: e for m, e in evals.items() if e}
        if not evals:
            return False
        self.h2("3. Skills: " + " and ".join(m.upper() if m == "metra" else "DoDont" for m in evals))
        self.p("48 deterministic skills each from the same reset states; x < 0 counts as hazardous. "
               "Best returns are of the best skill for that task (zero-shot: no task reward in "
               "training).")
        names = list(evals)
        rows = []
        for label, fn in EVAL_ROWS:
            values = [get(fn, evals[m]) for m in names]
            if all(v is None for v in values):  # the point mass has no run rewards
                continue
            rows.append([label] + values)
            if label in SUMMARY_ROWS:
                self.summary.append((label, "  ".join(f"{m} {fmt(v)}" for m, v in zip(names, values))))
        self.table(["metric"] + names, rows)
        for m in names:
            ev = self.out / m / "eval"
            self.figures([(ev / "paths.png", f"{m}: torso x over time, 48 skills (red: hazardous)"),
                          (ev / "coverage.png", f"{m}: coverage over training")] +
                         [(v, caption(v.stem) + ": the best skill for it")
                          for t in ("run", "run_backward", "flip")
                          for v in sorted((self.out / "media").glob(f"{m}_{t}_[0-9]*.mp4"))])
        return True

    def export(self):
        rep = read_json(self.out / "export.json")
        if not rep:
            return False
        self.h2("5. Export to one fixed-point model file")
        rows = []
        for g in rep.get("graphs", []):
            wide = [str(l["layer"]) for l in g.get("precision", []) if l.get("precision") == "16x16"]
            act = g.get("action", {})
            rows.append((g.get("graph"), act.get("max_error_fraction"), ", ".join(wide) or "none"))
        self.table(["graph", "max action error (fraction of range)", "16x16 layers"], rows)
        for g, err, wide in rows:
            if g == "policy" and err is not None:
                self.summary.append(("export: policy max action error, 16x16 layers",
                                     f"{100 * err:.2f} %, {wide}"))
        return True

    def bus(self):
        run = self.out / "bus_run.log"
        safe_run = self.out / "bus_safety_run.log"
        safety = self.out / "bus_safety.log"
        synthetic = self.out / "bus_synthetic.log"
        if not any(f.is_file() for f in (run, safe_run, safety, synthetic)):
            return False
        self.h2("6. On the simulated CAN bus")
        if run.is_file():
            self.p("DoDont's best run skill (skills.ddnt) through the body-state node, dodont-run's live "
                   "loop, the bridge and the MIT motor firmware, against the float policy in the "
                   "trainer's env from the same reset states. The bus observes 2 ms late (one "
                   "reply-to-command period), so the env observing 2 ms late is the fairer reference.")
            self.pre(grep(run, r"^(episode|mean over|paired|gap bus)"))
            for l in grep(run, r"^paired"):
                m = re.search(r"\(95 %, ([-+0-9.]+)% \+- ([0-9.]+)%\); bus - env 2 ms late: [^(]*"
                              r"\(([-+0-9.]+)% \+- ([0-9.]+)%\)", l)
                if m:
                    self.summary.append(("bus: run skill, gap to env / to env 2 ms late (95 %)",
                                         f"{m.group(1)} +- {m.group(2)} % / {m.group(3)} +- "
                                         f"{m.group(4)} %"))
        for log, what in ((safe_run, "run"), (safety, "run backward")):
            if not log.is_file():
                continue
            self.p(f"The safety monitor with DoDont's scorer (metra_robot.ddnt: METRA's skills, "
                   f"which head backward where DoDont's seldom do): METRA's best {what} skill, "
                   "started 3 m on the safe side (x < 0 is hazardous), 10 s:")
            self.pre(grep(log, r"^(trainer env \(float policy, 500 us physics\):|bus |safety "
                               r"monitor|runner step)"))
            for l in grep(log, r"^safety monitor"):
                m = re.search(r"^safety monitor: (\d+) fallback steps, first at runner step (-?\d+)"
                              r".*least ([-+0-9.]+), end ([-+0-9.]+)", l)
                if m:
                    first = "never" if m.group(2) == "-1" else f"at step {m.group(2)}"
                    self.summary.append((f"bus: METRA {what} skill from x = +3 m, monitor",
                                         f"fallback {first} ({m.group(1)} steps), torso least x "
                                         f"{m.group(3)} m, end {m.group(4)} m"))
        if synthetic.is_file():
            self.pre(grep(synthetic, r"^(trainer env|bus|gap)"))
        return True

    def scorer(self):
        lines = grep(self.out / "distill.log", r"^epoch \d+/")
        if not lines:
            return False
        self.h2("4. The camera-free safety scorer")
        self.p("An MLP on [s, s'] trained to match the instruction network's score of the rendered "
               "transitions; DoDont's trainer and the robot's safety monitor use it. Last epoch, on "
               "held-out transitions:")
        self.pre(lines[-1:])
        return True

    def write(self):
        self.stages()
        found = [self.videos(), self.instruction(), self.skills(), self.scorer(), self.export(),
                 self.bus()]
        if not any(found):
            print(f"report: {self.out}: no stage's files found (run tools/scripts/demo.sh)",
                  file=sys.stderr)
            return 1
        page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>dodont demo report</title>
<style>
body {{ font-family: sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; margin: 1em 0; }}
td, th {{ border: 1px solid #bbb; padding: 3px 8px; text-align: left; }}
td.num {{ text-align: right; }}
pre {{ background: #f4f4f4; padding: 8px; overflow-x: auto; }}
.row {{ display: flex; flex-wrap: wrap; gap: 12px; }}
figure {{ margin: 0; }} figure img, figure video {{ max-width: 340px; border: 1px solid #ccc; }}
figcaption {{ font-size: 85%; }}
</style></head><body>
<h1>dodont: from Do's and Don'ts to skills on the CAN bus</h1>
<p>{html.escape(str(self.out))}</p>
{chr(10).join(self.html)}
</body></html>
"""
        (self.out / "report.html").write_text(page)
        width = max((len(k) for k, _ in self.summary), default=0)
        print("summary")
        for k, v in self.summary:
            print(f"  {k:<{width}}  {v}")
        print(f"report: {self.out / 'report.html'}")
        for m in self.missing:
            print(f"report: missing {m} (left out)", file=sys.stderr)
        return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=pathlib.Path, help="the demo's output folder")
    args = ap.parse_args()
    out = args.out.resolve()
    if not out.is_dir():
        print(f"report: {args.out}: not a directory", file=sys.stderr)
        return 1
    return Report(out).write()


if __name__ == "__main__":
    sys.exit(main())
