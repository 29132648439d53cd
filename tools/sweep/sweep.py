#!/usr/bin/env python3
"""Experiment sweeps: the runs of a study (robots x methods x scenarios x seeds x budgets) from one
small file, on this machine or as a Slurm job array, with the same files either way.

    tools/sweep/sweep.py run SWEEP [--backend local|slurm] [--out DIR] [--jobs N] [--set NAME=VALUE]
    tools/sweep/sweep.py status SWEEP [--out DIR] [--set NAME=VALUE]
    tools/sweep/sweep.py collect SWEEP [--out DIR] [--set NAME=VALUE]
    tools/sweep/sweep.py task PLAN [INDEX|setup]      (what the Slurm scripts run)

The sweep file (TOML) and the layout of OUT are described in tools/sweep/README.md. Standard
library only (Python 3.11, for tomllib). Errors are one line on stderr and a non-zero exit.
"""
import argparse
import concurrent.futures
import errno
import fcntl
import itertools
import json
import os
import pathlib
import re
import shlex
import shutil
import signal
import socket
import string
import subprocess
import sys
import threading
import time

SRC = pathlib.Path(__file__).resolve().parents[2]  # the repository: {src} in sweep files
SELF = pathlib.Path(__file__).resolve()


class Error(Exception):
    """A user's error: printed as one line, `sweep: MESSAGE`, and the exit code."""

    def __init__(self, message, code=1):
        super().__init__(message)
        self.code = code


# ---------------------------------------------------------------------------------------------
# The sweep file, expanded into a plan: every run with its directory and its commands.

TOP_KEYS = {"name", "out", "vars", "axes", "derived", "setup", "run", "collect", "slurm"}
STEP_KEYS = {"name", "command", "resume", "epoch_log", "stdout"}
SLURM_KEYS = {"cpus_per_task", "mem", "time", "partition", "max_running", "extra", "setup"}


def expand(template, names, where):
    """str.format over the sweep's names; an unknown name is the user's typo, said in one line."""
    try:
        fields = [f for _, f, _, _ in string.Formatter().parse(str(template)) if f is not None]
    except ValueError as e:
        raise Error(f"{where}: {e} in '{template}'")
    for f in fields:
        if f not in names:
            raise Error(f"{where}: unknown name {{{f}}} in '{template}' "
                        f"(known: {', '.join(sorted(names))})")
    return str(template).format_map(names)


def check_keys(table, allowed, where):
    if not isinstance(table, dict):
        raise Error(f"{where}: must be a table")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise Error(f"{where}: unknown key '{unknown[0]}' (known: {', '.join(sorted(allowed))})")


def words(command, names, where):
    """A command template as argv. No shell: each word is one argument; an empty expansion
    (a derived value of "") simply vanishes."""
    text = expand(command, names, where)
    try:
        return shlex.split(text)
    except ValueError as e:
        raise Error(f"{where}: {e} in '{text}'")


def load_step(spec, names, where, marker, log):
    check_keys(spec, STEP_KEYS, where)

    def at_out(p):  # commands run in OUT: a relative path in a step is a file in OUT
        return os.path.join(names["out"], p)

    if "name" not in spec or "command" not in spec:
        raise Error(f"{where}: a step needs a name and a command")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", str(spec["name"])):
        raise Error(f"{where}: the name '{spec['name']}' must be letters, digits, '_', '.' or '-'")
    step = {"name": spec["name"], "argv": words(spec["command"], names, where + ".command"),
            "marker": str(marker), "log": str(log), "resume": None, "epoch_log": None,
            "stdout": None}
    if not step["argv"]:
        raise Error(f"{where}: the command is empty")
    if "resume" in spec:
        r = spec["resume"]
        check_keys(r, {"if_exists", "add"}, where + ".resume")
        step["resume"] = {"if_exists": at_out(expand(r["if_exists"], names, where + ".resume")),
                          "add": words(r.get("add", ""), names, where + ".resume")}
    if "epoch_log" in spec:
        e = spec["epoch_log"]
        check_keys(e, {"path", "last"}, where + ".epoch_log")
        last = expand(e["last"], names, where + ".epoch_log")
        if not last.isdigit():
            raise Error(f"{where}.epoch_log: last must be a number of epochs, not '{last}'")
        step["epoch_log"] = {"path": at_out(expand(e["path"], names, where + ".epoch_log")),
                             "last": int(last)}
    if "stdout" in spec:
        step["stdout"] = at_out(expand(spec["stdout"], names, where + ".stdout"))
    return step


def load(path, out=None, sets=()):
    try:
        import tomllib
    except ImportError:
        raise Error("needs Python 3.11 or newer (tomllib)")
    path = pathlib.Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as e:
        raise Error(f"{path}: {e.strerror}")
    except tomllib.TOMLDecodeError as e:
        raise Error(f"{path}: {e}")
    check_keys(doc, TOP_KEYS, str(path))
    name = doc.get("name", path.stem)
    names = {"src": str(SRC), "name": name}
    # [vars]: settings every command may use; --set overrides one (only a declared one, so a
    # typo on the command line is an error, not a silently unused value).
    given = {}
    for s in sets:
        key, eq, value = s.partition("=")
        if not eq or key not in doc.get("vars", {}):
            raise Error(f"--set {s}: not NAME=VALUE with NAME in [vars] "
                        f"({', '.join(doc.get('vars', {})) or 'none'})")
        given[key] = value
    for key, value in doc.get("vars", {}).items():
        names[key] = given[key] if key in given else expand(value, names, f"vars.{key}")
    out = pathlib.Path(out) if out else pathlib.Path(
        expand(doc.get("out", "{src}/out/sweep/{name}"), names, "out"))
    out = out.absolute()
    if any(c.isspace() for c in str(out)):
        raise Error(f"{out}: the output directory must not contain white space")
    names["out"] = str(out)
    state = out / ".sweep"

    axes = doc.get("axes", {})
    if not axes or not all(isinstance(v, list) and v for v in axes.values()):
        raise Error(f"{path}: [axes] must give each axis a non-empty list of values")
    for axis in axes:
        if axis in names:
            raise Error(f"{path}: axis '{axis}' has the name of a var or of a built-in name")
    derived = doc.get("derived", {})
    for axis, table in derived.items():
        if axis not in axes:
            raise Error(f"derived.{axis}: not an axis")
        for value in axes[axis]:
            if str(value) not in table:
                raise Error(f"derived.{axis}: no entry for the value '{value}'")

    plan = {"name": name, "sweep": str(path.absolute()), "out": str(out), "setup": [], "runs": [],
            "slurm": doc.get("slurm", {})}
    check_keys(plan["slurm"], SLURM_KEYS, "slurm")
    check_keys(plan["slurm"].get("setup", {}), SLURM_KEYS - {"setup", "max_running"}, "slurm.setup")
    seen = set()
    for i, spec in enumerate(doc.get("setup", [])):
        where = f"setup[{i}]"
        step = load_step(spec, names, where, state / "done" / "setup" / str(spec.get("name")),
                         out / "logs" / f"setup.{spec.get('name')}.log")
        if step["name"] in seen:
            raise Error(f"{where}: a second setup step named '{step['name']}'")
        seen.add(step["name"])
        plan["setup"].append(step)

    run_spec = doc.get("run", {})
    check_keys(run_spec, {"dir", "step"}, "run")
    if not run_spec.get("step"):
        raise Error(f"{path}: [[run.step]]: a run needs at least one step")
    collect = doc.get("collect", {})
    dirs, dests = {}, {}
    for index, values in enumerate(itertools.product(*axes.values())):
        run_names = dict(names, **{a: str(v) for a, v in zip(axes, values)})
        # A run's directory follows from its axis values alone, so both backends (and a rerun
        # after editing the sweep) find the same run in the same place.
        rel = expand(run_spec.get("dir", "_".join(f"{{{a}}}" for a in axes)), run_names, "run.dir")
        if rel.startswith("/") or ".." in rel.split("/") or not rel.strip("/"):
            raise Error(f"run.dir: '{rel}' must be a path inside OUT")
        if rel in dirs:
            raise Error(f"run.dir: runs {dirs[rel]} and {index} both get '{rel}' "
                        "(the directory must name every axis that varies)")
        dirs[rel] = index
        run_name = rel.strip("/").replace("/", "+")
        run_names.update(dir=str(out / rel), run=run_name, index=str(index))
        for axis, table in derived.items():
            for key, value in table[run_names[axis]].items():
                if key in run_names:
                    raise Error(f"derived.{axis}.{run_names[axis]}.{key}: already a name (of a "
                                "var, an axis, another derived value or a built-in)")
                run_names[key] = expand(value, run_names, f"derived.{axis}.{run_names[axis]}.{key}")
        steps = []
        for k, spec in enumerate(run_spec["step"]):
            sname = spec.get("name") if isinstance(spec, dict) else None
            steps.append(load_step(spec, run_names, f"run.step[{k}]",
                                   state / "done" / "runs" / f"{run_name}.{sname}",
                                   out / "logs" / f"{run_name}.{sname}.log"))
        if len({s["name"] for s in steps}) != len(steps):
            raise Error("run.step: two steps have the same name")
        files = []
        for dest, source in collect.items():
            d = expand(dest, run_names, "collect")
            if d in dests:
                raise Error(f"collect: runs {dests[d]} and {index} both write '{d}'")
            dests[d] = index
            files.append([str(out / d), str(out / expand(source, run_names, f"collect.{dest}"))])
        plan["runs"].append({"index": index, "name": run_name, "dir": str(out / rel),
                             "axes": {a: str(v) for a, v in zip(axes, values)}, "steps": steps,
                             "collect": files})
    return plan


# ---------------------------------------------------------------------------------------------
# Running a step, a run, the setup: what both backends do, so their files are the same.

STOP = threading.Event()  # set by SIGINT / SIGTERM: stop after the current steps checkpoint
CHILDREN = set()
CHILDREN_LOCK = threading.RLock()  # re-entrant: the handler may run while its thread holds it
STOP_SIGNAL = [0]


def on_signal(signum, _frame):
    # Slurm (requeue, preemption, time limit, scancel) sends SIGTERM to every process of the job
    # and Ctrl-C sends SIGINT to the whole process group; forwarding it covers a signal sent to
    # this process alone. dodont-train then writes a checkpoint and exits 0 -- which is why a
    # step that ran while STOP was set is never marked done.
    STOP.set()
    STOP_SIGNAL[0] = signum
    with CHILDREN_LOCK:
        for child in CHILDREN:
            try:
                child.send_signal(signum)
            except OSError:
                pass


def atomic_write(path, data):
    """Write a file so that it is never seen half-written: a killed task never looks finished."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def cut_partial_line(path):
    """A process killed in the middle of a line leaves it unterminated; the resumed one would
    append to it. Keep the complete lines only."""
    try:
        data = pathlib.Path(path).read_bytes()
    except FileNotFoundError:
        return
    if data and not data.endswith(b"\n"):
        atomic_write(path, data[: data.rfind(b"\n") + 1])


def settle_epoch_log(path):
    """A run killed after its last checkpoint redoes the epochs since then and appends their lines
    a second time: keep the later line of each epoch, so the log reads as one uninterrupted run.
    Returns the last epoch."""
    kept = []
    changed = False
    for n, line in enumerate(pathlib.Path(path).read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            epoch = int(json.loads(line)["epoch"])
        except (ValueError, KeyError, TypeError):
            raise Error(f"{path}:{n}: not a JSON line with an epoch")
        while kept and kept[-1][0] >= epoch:
            kept.pop()
            changed = True
        kept.append((epoch, line))
    if changed:
        atomic_write(path, "".join(line + "\n" for _, line in kept))
    return kept[-1][0] if kept else 0


def last_line(path, offset):
    try:
        with open(path, "rb") as f:
            f.seek(offset)
            lines = [l.strip() for l in f.read().decode(errors="replace").splitlines() if l.strip()]
    except OSError:
        return ""
    return lines[-1][:300] if lines else ""


def start(argv, cwd, stdout, stderr):
    """Popen, registered for on_signal; None when a stop came first."""
    with CHILDREN_LOCK:
        if STOP.is_set():
            return None
        child = subprocess.Popen(argv, cwd=cwd, stdin=subprocess.DEVNULL, stdout=stdout,
                                 stderr=stderr)
        CHILDREN.add(child)
    return child


def run_step(step, cwd):
    """Runs one step unless its marker says it is done. Returns None when done, or why not:
    ("failed", message) or ("stopped", message)."""
    if os.path.exists(step["marker"]):
        return None
    argv = list(step["argv"])
    if step["resume"] and os.path.exists(step["resume"]["if_exists"]):
        argv += step["resume"]["add"]
        if step["epoch_log"]:
            cut_partial_line(step["epoch_log"]["path"])
        print(f"sweep: step {step['name']} resumes: {shlex.join(argv)}", flush=True)
    log = pathlib.Path(step["log"])
    log.parent.mkdir(parents=True, exist_ok=True)
    # A step's stdout (stdout = FILE) goes to a temporary file renamed on success, so the file
    # exists only complete.
    tmp = None
    if step["stdout"]:
        target = pathlib.Path(step["stdout"])
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(f".{target.name}.tmp{os.getpid()}")
    with open(log, "ab") as logf:  # appended: a resumed step keeps the earlier attempts' lines
        logf.write(f"== {time.strftime('%Y-%m-%d %H:%M:%S')} {socket.gethostname()}: "
                   f"{shlex.join(argv)}\n".encode())
        logf.flush()
        offset = logf.tell()
        out = open(tmp, "wb") if tmp else logf
        try:
            child = start(argv, cwd, out, logf)
            rc = child.wait() if child else None
        except OSError as e:
            child, rc = None, f"cannot run '{argv[0]}': {e.strerror}"
        finally:
            with CHILDREN_LOCK:
                CHILDREN.discard(child)
            if tmp:
                out.close()
    if tmp and (rc != 0 or STOP.is_set()):
        tmp.unlink(missing_ok=True)
    if isinstance(rc, str):
        return ("failed", f"step {step['name']}: {rc}")
    if STOP.is_set():
        return ("stopped", f"step {step['name']} interrupted (a rerun resumes it)")
    if rc != 0:
        how = f"was killed by signal {-rc}" if rc < 0 else f"exited {rc}"
        detail = last_line(log, offset)
        return ("failed", f"step {step['name']} {how}" + (f": {detail}" if detail else "") +
                f" (log {log})")
    if step["epoch_log"]:
        e = step["epoch_log"]
        if not os.path.exists(e["path"]):
            return ("failed", f"step {step['name']}: {e['path']} was not written (log {log})")
        reached = settle_epoch_log(e["path"])
        if reached != e["last"]:
            # dodont-train exits 0 when a signal stops it early (after its checkpoint): only the
            # log tells an early stop from the end.
            return ("failed", f"step {step['name']} exited 0 at epoch {reached} of {e['last']} "
                              "(a signal stops the trainer early; a rerun resumes it)")
    if tmp:
        os.replace(tmp, step["stdout"])
    atomic_write(step["marker"], shlex.join(argv) + "\n")
    return None


def run_done(run):
    return all(os.path.exists(s["marker"]) for s in run["steps"])


def failed_record(plan, run):
    return pathlib.Path(plan["out"]) / ".sweep" / "failed" / run["name"]


def run_one(plan, run):
    """One run, start to end (skipping the steps already done). Returns (state, message) with
    state done, failed, stopped or busy."""
    if run_done(run):
        return ("done", "already done")
    if STOP.is_set():
        return ("stopped", "not started")
    lock_path = pathlib.Path(plan["out"]) / ".sweep" / "lock" / run["name"]
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path, "a") as lock:
        # Two tasks on one run (a second sweep over the same OUT, a task requeued while its old
        # attempt still ends) would write the same checkpoint: the second one stays out.
        try:
            fcntl.lockf(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            if e.errno in (errno.EAGAIN, errno.EACCES):  # held by another process
                return ("busy", "being run by another task (its lock is held); skipped")
            # A shared file system without locks: go on unlocked.
        pathlib.Path(run["dir"]).mkdir(parents=True, exist_ok=True)
        record = failed_record(plan, run)
        record.unlink(missing_ok=True)
        for step in run["steps"]:
            why = run_step(step, plan["out"])
            if why:
                if why[0] == "failed":
                    atomic_write(record, why[1] + "\n")
                return why
    return ("done", "done")


def setup_record(plan):
    return pathlib.Path(plan["out"]) / ".sweep" / "failed-setup"


def run_setup(plan):
    setup_record(plan).unlink(missing_ok=True)
    for step in plan["setup"]:
        why = run_step(step, plan["out"])
        if why:
            if why[0] == "failed":
                atomic_write(setup_record(plan), why[1] + "\n")
            return why
    return None


def install_signals():
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)


def stopped_exit():
    return 128 + (STOP_SIGNAL[0] or signal.SIGTERM)


# ---------------------------------------------------------------------------------------------
# Backends.

def stamp():
    return time.strftime("%H:%M:%S")


def backend_local(plan, jobs):
    out = pathlib.Path(plan["out"])
    out.mkdir(parents=True, exist_ok=True)
    install_signals()
    why = run_setup(plan)
    if why:
        if why[0] == "stopped":
            print("sweep: interrupted in the setup; the same command resumes", file=sys.stderr)
            return stopped_exit()
        raise Error(f"setup failed: {why[1]}")
    todo = [r for r in plan["runs"] if not run_done(r)]
    print(f"[{stamp()}] sweep: {plan['name']}: {len(plan['runs'])} runs, "
          f"{len(plan['runs']) - len(todo)} already done, {len(todo)} to run, {jobs} at a time",
          flush=True)
    results = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        pending = {pool.submit(run_one, plan, r): r for r in todo}
        while pending:  # a wait with a timeout, so that signals reach the handler promptly
            done, _ = concurrent.futures.wait(pending, timeout=0.5,
                                              return_when=concurrent.futures.FIRST_COMPLETED)
            for f in done:
                r = pending.pop(f)
                state, message = f.result()
                results[r["name"]] = state
                if state == "done":
                    print(f"[{stamp()}] sweep: {r['name']} done", flush=True)
                elif state != "stopped":
                    print(f"sweep: run {r['name']} {state}: {message}", file=sys.stderr, flush=True)
    failed = sorted(n for n, s in results.items() if s in ("failed", "busy"))
    stopped = [n for n, s in results.items() if s == "stopped"]
    if stopped:
        print(f"sweep: interrupted: {len(stopped)} of {len(todo)} runs unfinished (each stopped "
              "at its last checkpoint or not started); the same command resumes them",
              file=sys.stderr)
        return stopped_exit()
    if failed:
        raise Error(f"{len(failed)} of {len(todo)} runs did not finish ({', '.join(failed)}); "
                    "the others are done, and a rerun runs only these")
    print(f"[{stamp()}] sweep: all {len(plan['runs'])} runs done: {plan['out']}")
    return 0


def index_ranges(indices):
    """[0, 1, 2, 5, 7, 8] -> '0-2,5,7-8', sbatch's --array syntax."""
    parts = []
    for _, group in itertools.groupby(enumerate(indices), lambda p: p[1] - p[0]):
        g = [i for _, i in group]
        parts.append(str(g[0]) if len(g) == 1 else f"{g[0]}-{g[-1]}")
    return ",".join(parts)


def batch_script(plan, plan_path, resources, what, output, argument):
    lines = ["#!/bin/bash",
             f"# {what} of the sweep '{plan['name']}' ({plan['sweep']}),",
             "# written by tools/sweep/sweep.py run --backend slurm.",
             f"#SBATCH --job-name={plan['name']}",
             f"#SBATCH --output={output}",
             # A requeued or preempted task starts this script again: it appends to its log and
             # resumes its run from the checkpoint (finished steps are skipped).
             "#SBATCH --open-mode=append",
             "#SBATCH --requeue",
             f"#SBATCH --cpus-per-task={int(resources.get('cpus_per_task', 1))}"]
    for key in ("mem", "time", "partition"):
        if resources.get(key):
            lines.append(f"#SBATCH --{key}={resources[key]}")
    for extra in resources.get("extra", []):
        lines.append(f"#SBATCH {extra}")
    lines.append(f"exec python3 {shlex.quote(str(SELF))} task {shlex.quote(str(plan_path))} "
                 f"{argument}")
    return "\n".join(lines) + "\n"


def sbatch(command, args, what):
    try:
        p = subprocess.run([command] + args, capture_output=True, text=True)
    except OSError as e:
        raise Error(f"cannot run {command}: {e.strerror}")
    if p.returncode != 0:
        said = [l.strip() for l in (p.stderr + p.stdout).splitlines() if l.strip()]
        raise Error(f"sbatch rejected the {what} (exit {p.returncode})" +
                    (f": {said[-1]}" if said else ""))
    job = p.stdout.strip().split(";")[0]
    if not job.isdigit():
        raise Error(f"sbatch printed no job id for the {what}: '{p.stdout.strip()[:200]}'")
    return job


def backend_slurm(plan):
    command = shutil.which("sbatch")
    if not command:
        raise Error("sbatch not found on PATH: submit from a machine of the Slurm cluster "
                    "(or run here with --backend local)", code=2)
    out = pathlib.Path(plan["out"])
    setup_todo = [s for s in plan["setup"] if not os.path.exists(s["marker"])]
    todo = [r["index"] for r in plan["runs"] if not run_done(r)]
    if not todo and not setup_todo:
        print(f"sweep: {plan['name']}: all {len(plan['runs'])} runs are done; nothing to submit")
        return 0
    # Each submission keeps its own copy of the plan, so tasks still queued from an earlier one
    # run the commands they were submitted with even after the sweep file changed.
    state = out / ".sweep"
    k = 1
    while (state / f"submit-{k}").exists():
        k += 1
    sub = state / f"submit-{k}"
    sub.mkdir(parents=True)
    (out / "logs").mkdir(exist_ok=True)
    plan_path = sub / "plan.json"
    atomic_write(plan_path, json.dumps(plan, indent=1) + "\n")
    resources = plan["slurm"]
    jobs = []
    after = []
    if setup_todo:
        script = sub / "setup.sh"
        setup_resources = dict(resources, **resources.get("setup", {}))
        atomic_write(script, batch_script(plan, plan_path, setup_resources, "The setup",
                                          out / "logs" / "slurm-setup-%j.out", "setup"))
        setup_job = sbatch(command, ["--parsable", str(script)], "setup job")
        jobs.append({"job": setup_job, "what": "setup"})
        # The array waits for the setup, and is dropped if the setup fails.
        after = [f"--dependency=afterok:{setup_job}", "--kill-on-invalid-dep=yes"]
    if todo:
        script = sub / "array.sh"
        atomic_write(script, batch_script(plan, plan_path, resources, "The runs",
                                          out / "logs" / "slurm-%A_%a.out",
                                          '"$SLURM_ARRAY_TASK_ID"'))
        spec = index_ranges(todo)
        if resources.get("max_running"):
            spec += f"%{int(resources['max_running'])}"
        try:
            array_job = sbatch(command, ["--parsable", f"--array={spec}"] + after + [str(script)],
                               "job array")
        except Error:
            if setup_todo:  # no setup job left behind for an array that never came
                subprocess.run(["scancel", jobs[0]["job"]], capture_output=True)
            raise
        jobs.append({"job": array_job, "what": "array", "indices": spec})
    record = state / "jobs.json"
    known = json.loads(record.read_text()) if record.exists() else []
    atomic_write(record, json.dumps(known + [dict(j, submit=k) for j in jobs], indent=1) + "\n")
    for j in jobs:
        if j["what"] == "setup":
            print(f"sweep: submitted setup job {j['job']} ({len(setup_todo)} steps)")
        else:
            print(f"sweep: submitted job array {j['job']}: {len(todo)} of {len(plan['runs'])} runs "
                  f"(indices {j['indices']})" + (" after the setup" if setup_todo else ""))
    print(f"sweep: logs in {out / 'logs'}; `sweep.py status` follows them, `sweep.py collect` "
          "gathers the results")
    return 0


# ---------------------------------------------------------------------------------------------
# Status and collect: read the files, whichever backend wrote them.

def describe_run(plan, run):
    if run_done(run):
        return "done"
    record = failed_record(plan, run)
    if record.exists():
        return "failed: " + record.read_text().strip()
    steps = [s["name"] for s in run["steps"] if os.path.exists(s["marker"])]
    started = [s for s in run["steps"] if os.path.exists(s["log"])]
    if steps:
        return f"unfinished (done: {', '.join(steps)})"
    return "unfinished (started)" if started else "not started"


def queue_summary(plan):
    record = pathlib.Path(plan["out"]) / ".sweep" / "jobs.json"
    if not record.exists() or not shutil.which("squeue"):
        return []
    lines = []
    for j in json.loads(record.read_text()):
        p = subprocess.run(["squeue", "-h", "-j", j["job"], "-o", "%T"], capture_output=True,
                           text=True)
        states = [l.strip() for l in p.stdout.splitlines() if l.strip()]
        if p.returncode == 0 and states:
            counts = {s: states.count(s) for s in sorted(set(states))}
            lines.append(f"slurm job {j['job']} ({j['what']}): " +
                         ", ".join(f"{n} {s.lower()}" for s, n in counts.items()))
    return lines


def status(plan):
    width = max(len(r["name"]) for r in plan["runs"])
    setup = [s["name"] for s in plan["setup"] if not os.path.exists(s["marker"])]
    if plan["setup"]:
        failed = setup_record(plan)
        if not setup:
            text = "done"
        elif failed.exists():
            text = "failed: " + failed.read_text().strip()
        else:
            text = f"to do: {', '.join(setup)}"
        print(f"{'setup':<{width}}  {text}")
    done = 0
    for r in plan["runs"]:
        d = describe_run(plan, r)
        done += d == "done"
        print(f"{r['name']:<{width}}  {d}")
    for line in queue_summary(plan):
        print(line)
    print(f"{done} of {len(plan['runs'])} runs done ({plan['out']})")
    return 0


def collect(plan):
    missing, collected = [], 0
    for r in plan["runs"]:
        if not run_done(r):
            missing.append(f"{r['name']} ({describe_run(plan, r)})")
            continue
        absent = [src for _, src in r["collect"] if not os.path.exists(src)]
        if absent:
            missing.append(f"{r['name']} (done, but {absent[0]} is missing)")
            continue
        for dest, src in r["collect"]:
            atomic_write(dest, pathlib.Path(src).read_bytes())
        collected += 1
    where = sorted({str(pathlib.Path(d).parent) for r in plan["runs"] for d, _ in r["collect"]})
    print(f"sweep: collected {collected} of {len(plan['runs'])} runs into {', '.join(where)}")
    if missing:
        raise Error(f"partial collect: {len(missing)} of {len(plan['runs'])} runs are not "
                    f"finished: {'; '.join(missing)}")
    return 0


def task(plan_path, index):
    """One Slurm task: the run at INDEX of the submitted plan, or its setup steps."""
    try:
        plan = json.loads(pathlib.Path(plan_path).read_text())
    except (OSError, ValueError) as e:
        raise Error(f"{plan_path}: cannot read the plan: {e}")
    if index is None:
        index = os.environ.get("SLURM_ARRAY_TASK_ID")
        if index is None:
            raise Error("task: no INDEX and no SLURM_ARRAY_TASK_ID")
    install_signals()
    attempt = int(os.environ.get("SLURM_RESTART_COUNT", "0")) + 1
    where = f"on {socket.gethostname()}, attempt {attempt}"
    if index == "setup":
        print(f"[{stamp()}] sweep: setup of {plan['name']} {where}", flush=True)
        why = run_setup(plan)
        if why:
            if why[0] == "stopped":
                print(f"sweep: setup interrupted: {why[1]}", flush=True)
                return stopped_exit()
            raise Error(f"setup failed: {why[1]}")
        print(f"[{stamp()}] sweep: setup done", flush=True)
        return 0
    if not str(index).isdigit() or int(index) >= len(plan["runs"]):
        raise Error(f"task: index {index} is not one of the plan's {len(plan['runs'])} runs")
    run = plan["runs"][int(index)]
    print(f"[{stamp()}] sweep: task {index}: run {run['name']} {where}", flush=True)
    state, message = run_one(plan, run)
    if state == "stopped":
        print(f"sweep: run {run['name']} {message}", flush=True)
        return stopped_exit()
    if state == "failed":
        raise Error(f"run {run['name']} failed: {message}")
    print(f"[{stamp()}] sweep: run {run['name']}: {message}", flush=True)
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="sweep.py", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    for name, text in (("run", "run the sweep's unfinished runs"),
                       ("status", "what is done, what failed, what is queued"),
                       ("collect", "gather the results of the finished runs")):
        p = sub.add_parser(name, help=text)
        p.add_argument("sweep", help="the sweep file (TOML)")
        p.add_argument("--out", help="output directory (default: the sweep file's `out`)")
        p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                       help="override one of the sweep file's [vars]")
        if name == "run":
            p.add_argument("--backend", choices=("local", "slurm"), default="local")
            p.add_argument("--jobs", type=int, default=len(os.sched_getaffinity(0)),
                           help="local: runs at once (default: the cores)")
    p = sub.add_parser("task", help="one Slurm task (the batch scripts call it)")
    p.add_argument("plan")
    p.add_argument("index", nargs="?", help="run index, or 'setup' (default: SLURM_ARRAY_TASK_ID)")
    a = ap.parse_args(argv)
    try:
        if a.command == "task":
            return task(a.plan, a.index)
        plan = load(a.sweep, a.out, a.set)
        if a.command == "run":
            if a.jobs < 1:
                raise Error("--jobs: must be at least 1")
            return backend_local(plan, a.jobs) if a.backend == "local" else backend_slurm(plan)
        return status(plan) if a.command == "status" else collect(plan)
    except Error as e:
        message = " ".join(str(e).splitlines())  # one line, even for a multi-line command
        print(f"sweep: {message}", file=sys.stderr)
        return e.code


if __name__ == "__main__":
    sys.exit(main())
