#!/usr/bin/python3
"""SAC + METRA gradient steps per second, ours (dodont_metra_bench) against PyTorch
(metra_torch_peer.py) in one run: batch 256, cheetah sizes, widths 256 and 1024, 1 and 2 threads.
Each configuration alternates ours and theirs for --rounds rounds (so a change in the machine's
load hits both) and keeps each side's best round. Prints wall-clock steps/s, steps per CPU
second (the whole process: a shared machine's other jobs do not count), our/their ratios, and
the cores each process got (CPU seconds per wall second: on a machine whose cores other jobs
hold, 2 threads cannot beat 1 and this column shows why).

  /usr/bin/python3 tools/bench/metra_vs_torch.py build/bin/dodont_metra_bench --steps 60
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def ours(binary, steps, width, threads):
    out = subprocess.run([binary, str(steps), str(width), str(threads)], check=True,
                         capture_output=True, text=True).stdout
    for line in out.splitlines():
        f = line.split()
        if len(f) == 6 and f[0] == str(width) and f[1] == str(threads):
            return float(f[3]), float(f[5])
    raise RuntimeError("dodont_metra_bench printed no row for width %d threads %d:\n%s"
                       % (width, threads, out))


def theirs(steps, width, threads):
    """PyTorch's best of its thread layouts: with 2 threads both OpenMP + OpenBLAS on 2, and
    OpenMP on 2 with OpenBLAS on 1 (either wins, depending on the width and the load)."""
    best = None
    for blas in sorted({threads, 1}, reverse=True):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=str(blas))
        out = subprocess.run([sys.executable, os.path.join(HERE, "metra_torch_peer.py"),
                              "--width", str(width), "--threads", str(threads), "--steps",
                              str(steps)], check=True, capture_output=True, text=True,
                             env=env).stdout
        r = json.loads(out.splitlines()[-1])
        if best is None or r["steps_per_s"] > best["steps_per_s"]:
            best = r
    return best["steps_per_s"], best["steps_per_cpu_s"], best["torch"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("binary", help="dodont_metra_bench")
    ap.add_argument("--steps", type=int, default=60, help="steps per round at width 256")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--width", type=int, nargs="+", default=[256, 1024])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    try:
        import torch  # noqa: F401  (only to fail early with a clear line)
    except ImportError:
        sys.exit("metra_vs_torch: no torch for %s (Debian: apt-get install python3-torch "
                 "libopenblas0-pthread; run with /usr/bin/python3)" % sys.executable)
    rows = []
    for width in args.width:
        for threads in args.threads:
            o_wall = o_cpu = t_wall = t_cpu = 0.0
            version = "?"
            for _ in range(args.rounds):
                w, c = ours(args.binary, args.steps, width, threads)
                o_wall, o_cpu = max(o_wall, w), max(o_cpu, c)
                w, c, version = theirs(args.steps, width, threads)
                t_wall, t_cpu = max(t_wall, w), max(t_cpu, c)
            rows.append((width, threads, o_wall, t_wall, o_cpu, t_cpu))
            print("width %4d threads %d: ours %.1f steps/s (%.1f per CPU s), pytorch %s %.1f "
                  "(%.1f)" % (width, threads, o_wall, o_cpu, version, t_wall, t_cpu), flush=True)
    print()
    print("SAC+METRA gradient step, batch 256, obs 18, action 6, skill 4; best of %d rounds"
          % args.rounds)
    print("%6s %7s | %10s %10s %7s | %12s %12s %7s | %11s %11s"
          % ("width", "threads", "ours/s", "torch/s", "ratio", "ours/CPU-s", "torch/CPU-s",
             "ratio", "ours cores", "torch cores"))
    for width, threads, ow, tw, oc, tc in rows:
        print("%6d %7d | %10.1f %10.1f %7.2f | %12.1f %12.1f %7.2f | %11.2f %11.2f"
              % (width, threads, ow, tw, ow / tw, oc, tc, oc / tc, ow / oc, tw / tc))


if __name__ == "__main__":
    main()
