#!/usr/bin/env python3
"""tools/sweep/sweep.py without a cluster and without the trainer: the errors a user meets (no
sbatch on PATH, a rejected submission, a failing task, a partial collect, a bad sweep file) each
give one clear line and a non-zero exit, and nothing finished runs again; a killed or signalled
run never looks finished and resumes. Fake sbatch/scancel scripts record what would be submitted,
fake_trainer.py stands in for dodont-train (slurm_sweep_test.sh runs the real ones).

    sweep_cli_test.py SRC_DIR
"""
import json
import os
import pathlib
import shlex
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
import unittest

SRC = pathlib.Path(sys.argv.pop(1) if len(sys.argv) > 1 else pathlib.Path(__file__).parents[3])
SWEEP_PY = SRC / "tools" / "sweep" / "sweep.py"
FAKE = pathlib.Path(__file__).resolve().parent / "fake_trainer.py"
PY = shlex.quote(sys.executable)

SWEEP = textwrap.dedent(f"""\
    name = "t"
    [vars]
    sleep = "0"
    last = "6"
    [axes]
    x = [1, 2, 3]
    [[setup]]
    name = "prep"
    command = "{PY} {FAKE} --out {{out}}/prep --epochs 1 --fail-if {{out}}/fail-prep"
    [run]
    dir = "x{{x}}"
    [[run.step]]
    name = "train"
    command = "{PY} {FAKE} --out {{dir}} --epochs 6 --every 2 --sleep {{sleep}} --fail-if {{out}}/fail-{{x}}"
    resume = {{ if_exists = "{{dir}}/checkpoint", add = "--resume" }}
    epoch_log = {{ path = "{{dir}}/metrics.jsonl", last = "{{last}}" }}
    [[run.step]]
    name = "report"
    command = '{PY} -c "import sys; print(open(sys.argv[1]).read().count(chr(10)))" {{dir}}/metrics.jsonl'
    stdout = "{{dir}}/report.txt"
    [collect]
    "results/x{{x}}.txt" = "{{dir}}/report.txt"
    [slurm]
    cpus_per_task = 1
    mem = "100M"
    time = "0:05:00"
    """)


def err_lines(p):
    return [l for l in p.stderr.splitlines() if l.strip()]


class SweepTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = pathlib.Path(self.tmp.name)
        self.sweep = self.dir / "t.sweep"
        self.sweep.write_text(SWEEP)
        self.out = self.dir / "out"
        self.out.mkdir()
        self.env = dict(os.environ)

    def tearDown(self):
        self.tmp.cleanup()

    def sweep_cmd(self, *args, env=None, **kw):
        return subprocess.run([sys.executable, str(SWEEP_PY), *args], capture_output=True,
                              text=True, env=env or self.env, timeout=120, **kw)

    def run_local(self, *extra):
        return self.sweep_cmd("run", str(self.sweep), "--out", str(self.out), "--jobs", "2", *extra)

    def fake_bin(self, sbatch_body):
        """A directory with fake sbatch and scancel first on PATH; both log their arguments."""
        b = self.dir / "bin"
        b.mkdir(exist_ok=True)
        (b / "sbatch").write_text("#!/bin/sh\necho \"$@\" >> \"$(dirname \"$0\")/sbatch.calls\"\n"
                                  + sbatch_body)
        (b / "scancel").write_text("#!/bin/sh\necho \"$@\" >> \"$(dirname \"$0\")/scancel.calls\"\n")
        for f in ("sbatch", "scancel"):
            (b / f).chmod(0o755)
        self.env["PATH"] = f"{b}:{os.environ['PATH']}"
        return b

    def marker(self, run, step="train"):
        return self.out / ".sweep" / "done" / "runs" / f"{run}.{step}"

    def ran(self, run):
        return (self.out / run / "ran").read_text().split()

    # -- local backend, failures, partial collect ---------------------------------------------

    def test_failing_run_partial_collect_and_rerun(self):
        (self.out / "fail-2").touch()
        p = self.run_local()
        self.assertEqual(p.returncode, 1, p.stderr)
        lines = err_lines(p)
        self.assertEqual(len(lines), 2, lines)  # the run's own line and the summary
        self.assertRegex(lines[0], r"^sweep: run x2 failed: step train exited 3: "
                                   r"fake_trainer: fail-2 says this run is broken \(log .*x2\.train\.log\)$")
        self.assertRegex(lines[1], r"^sweep: 1 of 3 runs did not finish \(x2\)")
        self.assertTrue(self.marker("x1").exists() and self.marker("x3", "report").exists())
        self.assertFalse(self.marker("x2").exists())

        p = self.sweep_cmd("collect", str(self.sweep), "--out", str(self.out))
        self.assertEqual(p.returncode, 1)
        lines = err_lines(p)
        self.assertEqual(len(lines), 1, lines)
        self.assertRegex(lines[0], r"^sweep: partial collect: 1 of 3 runs are not finished: x2 "
                                   r"\(failed: step train exited 3: fake_trainer: fail-2 says")
        self.assertEqual(sorted(os.listdir(self.out / "results")), ["x1.txt", "x3.txt"])
        p = self.sweep_cmd("status", str(self.sweep), "--out", str(self.out))
        self.assertRegex(p.stdout, r"x2 +failed: step train exited 3")
        self.assertIn("2 of 3 runs done", p.stdout)

        (self.out / "fail-2").unlink()
        p = self.run_local()
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("3 runs, 2 already done, 1 to run", p.stdout)
        self.assertEqual(self.ran("x1"), ["start"])  # nothing finished runs again
        self.assertEqual(self.ran("x2"), ["start", "start"])
        self.assertEqual(self.ran("prep"), ["start"])  # the setup ran once
        p = self.sweep_cmd("collect", str(self.sweep), "--out", str(self.out))
        self.assertEqual(p.returncode, 0, p.stderr)
        for x in (1, 2, 3):
            self.assertEqual((self.out / "results" / f"x{x}.txt").read_text(), "6\n")

    def test_failing_setup_runs_nothing(self):
        (self.out / "fail-prep").touch()
        p = self.run_local()
        self.assertEqual(p.returncode, 1)
        self.assertEqual(len(err_lines(p)), 1, p.stderr)
        self.assertRegex(err_lines(p)[0], r"^sweep: setup failed: step prep exited 3: "
                                          r"fake_trainer: fail-prep says this run is broken")
        self.assertFalse((self.out / "x1").exists())
        p = self.sweep_cmd("status", str(self.sweep), "--out", str(self.out))
        self.assertRegex(p.stdout, r"setup +failed: step prep exited 3")
        (self.out / "fail-prep").unlink()
        self.assertEqual(self.run_local().returncode, 0)
        self.assertEqual(self.ran("prep"), ["start", "start"])

    def test_signal_leaves_runs_unfinished_and_they_resume(self):
        # SIGTERM to the runner: it forwards it, the trainer checkpoints and exits 0 -- and the
        # runner must not take that exit for the end of the run.
        runner = subprocess.Popen([sys.executable, str(SWEEP_PY), "run", str(self.sweep), "--out",
                                   str(self.out), "--jobs", "3", "--set", "sleep=0.3"],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.wait_for(self.out / "x1" / "checkpoint")
        runner.send_signal(signal.SIGTERM)
        _, stderr = runner.communicate(timeout=30)
        self.assertEqual(runner.returncode, 128 + signal.SIGTERM)
        self.assertIn("sweep: interrupted: 3 of 3 runs unfinished", stderr)
        self.assertFalse(any(self.marker(f"x{x}").exists() for x in (1, 2, 3)))
        self.assertLess(int((self.out / "x1" / "checkpoint").read_text()), 6)
        p = self.run_local()
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("sweep: step train resumes", p.stdout)
        self.assertEqual(self.ran("x1"), ["start", "resume"])
        self.assertEqual(self.epochs("x1"), [1, 2, 3, 4, 5, 6])

    def test_killed_run_never_looks_finished(self):
        # SIGKILL of the runner and its trainer (a lost node): no marker, no half-written stdout
        # file; the log has epochs past the checkpoint and a torn last line, and the resumed run
        # ends with each epoch once.
        runner = subprocess.Popen([sys.executable, str(SWEEP_PY), "run", str(self.sweep), "--out",
                                   str(self.out), "--jobs", "1", "--set", "sleep=0.25"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  start_new_session=True)
        self.wait_for(self.out / "x1" / "checkpoint", lambda: len(self.epochs("x1")) >= 3)
        os.killpg(runner.pid, signal.SIGKILL)
        runner.wait()
        with open(self.out / "x1" / "metrics.jsonl", "a") as f:
            f.write('{"epoch": 9, "val')
        self.assertFalse(self.marker("x1").exists())
        self.assertFalse((self.out / "x1" / "report.txt").exists())
        p = self.sweep_cmd("status", str(self.sweep), "--out", str(self.out))
        self.assertRegex(p.stdout, r"x1 +unfinished")
        p = self.run_local()
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(self.ran("x1"), ["start", "resume"])
        self.assertEqual(self.epochs("x1"), [1, 2, 3, 4, 5, 6])
        self.assertEqual((self.out / "x1" / "report.txt").read_text(), "6\n")

    def test_early_exit_zero_is_not_done(self):
        p = self.run_local("--set", "last=7")
        self.assertEqual(p.returncode, 1)
        lines = err_lines(p)
        self.assertEqual(len(lines), 4, lines)
        self.assertRegex(lines[0], r"^sweep: run x\d failed: step train exited 0 at epoch 6 of 7 ")
        self.assertFalse(self.marker("x1").exists())

    # -- the Slurm backend's submission, with fake sbatch -------------------------------------

    def test_no_sbatch_on_path(self):
        empty = self.dir / "empty"
        empty.mkdir()
        p = self.sweep_cmd("run", str(self.sweep), "--out", str(self.out), "--backend", "slurm",
                           env=dict(self.env, PATH=str(empty)))
        self.assertEqual(p.returncode, 2)
        lines = err_lines(p)
        self.assertEqual(len(lines), 1, lines)
        self.assertRegex(lines[0], r"^sweep: sbatch not found on PATH")
        self.assertFalse((self.out / ".sweep").exists())

    def test_rejected_submission(self):
        b = self.fake_bin('echo "sbatch: error: Batch job submission failed: Invalid partition '
                          'name specified" >&2\nexit 1\n')
        p = self.sweep_cmd("run", str(self.sweep), "--out", str(self.out), "--backend", "slurm",
                           env=self.env)
        self.assertEqual(p.returncode, 1)
        lines = err_lines(p)
        self.assertEqual(len(lines), 1, lines)
        self.assertEqual(lines[0], "sweep: sbatch rejected the setup job (exit 1): sbatch: error: "
                                   "Batch job submission failed: Invalid partition name specified")
        self.assertFalse((self.out / ".sweep" / "jobs.json").exists())
        # The setup accepted, the array refused: the setup job is cancelled, not left behind.
        (b / "sbatch.calls").unlink()
        self.fake_bin('case "$*" in *--array*) echo "sbatch: error: QOSMaxSubmitJobPerUserLimit" >&2; '
                      'exit 1;; esac\necho 77\n')
        p = self.sweep_cmd("run", str(self.sweep), "--out", str(self.out), "--backend", "slurm")
        self.assertEqual(p.returncode, 1)
        self.assertEqual(err_lines(p), ["sweep: sbatch rejected the job array (exit 1): sbatch: "
                                        "error: QOSMaxSubmitJobPerUserLimit"])
        self.assertEqual((b / "scancel.calls").read_text(), "77\n")

    def test_submission_runs_only_unfinished_and_tasks_run_as_slurm_would(self):
        b = self.fake_bin('n=$(cat "$(dirname "$0")/sbatch.calls" | wc -l)\necho "$((40 + n));c1"\n')
        p = self.sweep_cmd("run", str(self.sweep), "--out", str(self.out), "--backend", "slurm")
        self.assertEqual(p.returncode, 0, p.stderr)
        calls = (b / "sbatch.calls").read_text().splitlines()
        self.assertEqual(len(calls), 2)
        self.assertRegex(calls[0], r"^--parsable .*/submit-1/setup\.sh$")
        self.assertRegex(calls[1], r"^--parsable --array=0-2 --dependency=afterok:41 "
                                   r"--kill-on-invalid-dep=yes .*/submit-1/array\.sh$")
        script = (self.out / ".sweep" / "submit-1" / "array.sh").read_text()
        for line in ("#SBATCH --cpus-per-task=1", "#SBATCH --mem=100M", "#SBATCH --time=0:05:00",
                     "#SBATCH --requeue", "#SBATCH --open-mode=append",
                     f"#SBATCH --output={self.out}/logs/slurm-%A_%a.out"):
            self.assertIn(line + "\n", script)
        jobs = json.loads((self.out / ".sweep" / "jobs.json").read_text())
        self.assertEqual([(j["job"], j["what"]) for j in jobs], [("41", "setup"), ("42", "array")])

        # The scripts, run as Slurm runs them: the setup, then task 1 failing, then succeeding.
        sub = self.out / ".sweep" / "submit-1"
        p = subprocess.run(["bash", str(sub / "setup.sh")], capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        (self.out / "fail-2").touch()
        task = dict(os.environ, SLURM_ARRAY_TASK_ID="1")
        p = subprocess.run(["bash", str(sub / "array.sh")], capture_output=True, text=True, env=task)
        self.assertEqual(p.returncode, 1)
        self.assertEqual(len(err_lines(p)), 1, p.stderr)
        self.assertRegex(err_lines(p)[0], r"^sweep: run x2 failed: step train exited 3: fake_trainer")
        (self.out / "fail-2").unlink()
        p = subprocess.run(["bash", str(sub / "array.sh")], capture_output=True, text=True,
                           env=dict(task, SLURM_RESTART_COUNT="1"))
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("task 1: run x2 on", p.stdout)
        self.assertIn("attempt 2", p.stdout)
        self.assertTrue(self.marker("x2", "report").exists())

        # Resubmitted: only the two unfinished runs, and no setup job (its step is done).
        p = self.sweep_cmd("run", str(self.sweep), "--out", str(self.out), "--backend", "slurm")
        self.assertEqual(p.returncode, 0, p.stderr)
        calls = (b / "sbatch.calls").read_text().splitlines()
        self.assertEqual(len(calls), 3)
        self.assertRegex(calls[2], r"^--parsable --array=0,2 .*/submit-2/array\.sh$")
        for i in (0, 2):
            p = subprocess.run(["bash", str(self.out / ".sweep" / "submit-2" / "array.sh")],
                               capture_output=True, text=True,
                               env=dict(os.environ, SLURM_ARRAY_TASK_ID=str(i)))
            self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(self.ran("x2"), ["start", "start"])  # not run a third time
        p = self.sweep_cmd("run", str(self.sweep), "--out", str(self.out), "--backend", "slurm")
        self.assertIn("nothing to submit", p.stdout)
        self.assertEqual(len((b / "sbatch.calls").read_text().splitlines()), 3)
        p = self.sweep_cmd("collect", str(self.sweep), "--out", str(self.out))
        self.assertEqual(p.returncode, 0, p.stderr)

    # -- the sweep file -----------------------------------------------------------------------

    def test_bad_sweep_files(self):
        cases = [
            (SWEEP.replace("--every 2", "--every {nope}"), r"unknown name \{nope\}"),
            (SWEEP.replace('dir = "x{x}"', 'dir = "same"'), r"runs 0 and 1 both get 'same'"),
            (SWEEP.replace("[slurm]", "[slurm]\ncpus = 2"), r"slurm: unknown key 'cpus'"),
            (SWEEP + '[derived.x.1]\nflag = ""\n', r"derived.x: no entry for the value '2'"),
            ("axes = [", r"t\.sweep: .*"),
        ]
        for text, message in cases:
            self.sweep.write_text(text)
            p = self.sweep_cmd("status", str(self.sweep), "--out", str(self.out))
            self.assertEqual(p.returncode, 1, text)
            self.assertEqual(len(err_lines(p)), 1, p.stderr)
            self.assertRegex(err_lines(p)[0], "^sweep: .*" + message)
        self.sweep.write_text(SWEEP)
        p = self.sweep_cmd("status", str(self.sweep), "--out", str(self.out), "--set", "bogus=1")
        self.assertEqual(err_lines(p), ["sweep: --set bogus=1: not NAME=VALUE with NAME in [vars] "
                                        "(sleep, last)"])

    # -- helpers ------------------------------------------------------------------------------

    def epochs(self, run):
        lines = (self.out / run / "metrics.jsonl").read_text().splitlines()
        return [json.loads(l)["epoch"] for l in lines if l.endswith("}")]

    def wait_for(self, path, also=lambda: True):
        for _ in range(300):
            if path.exists() and also():
                return
            time.sleep(0.05)
        self.fail(f"{path} did not appear")


if __name__ == "__main__":
    unittest.main(verbosity=2)
