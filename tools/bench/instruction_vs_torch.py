#!/usr/bin/python3
"""Instruction-network throughput, dodont against PyTorch in one run.

Alternates the two programs per thread count and round (so both see the same machine load):
  dodont: the dodont_instruction_bench binary (trainer/instruction/bench/instruction_bench.cc)
  torch:  tools/bench/instruction_torch_peer.py (Debian's python3-torch)
and prints, per thread count, the best of the rounds for training pairs/s (batch 256, random shift
included) and scoring pairs/s (chunks of 256), and dodont / torch.

usage: /usr/bin/python3 tools/bench/instruction_vs_torch.py BUILD/bin/dodont_instruction_bench
       [--rounds 2] [--threads 1,2]
"""
import argparse
import os
import re
import subprocess
import sys

LINE = re.compile(r"threads (\d+): training (\d+) pairs/s.*scoring (\d+) pairs/s")


def run(cmd):
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit("instruction_vs_torch: %s failed: %s" % (cmd[0], out.stderr.strip()))
    m = LINE.search(out.stdout)
    if not m:
        sys.exit("instruction_vs_torch: no figures in the output of %s" % cmd[0])
    return float(m.group(2)), float(m.group(3))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bench", help="the dodont_instruction_bench binary")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--threads", default="1,2")
    a = ap.parse_args()
    peer = os.path.join(os.path.dirname(os.path.abspath(__file__)), "instruction_torch_peer.py")
    threads = [int(t) for t in a.threads.split(",")]
    best = {}
    for r in range(a.rounds):
        for t in threads:
            for name, cmd in (("dodont", [a.bench, str(t)]),
                              ("torch", [sys.executable, peer, "--threads", str(t)])):
                train, score = run(cmd)
                print("round %d %-6s threads %d: training %5.0f pairs/s, scoring %5.0f pairs/s"
                      % (r + 1, name, t, train, score), flush=True)
                b = best.setdefault((name, t), [0.0, 0.0])
                b[0], b[1] = max(b[0], train), max(b[1], score)
    print("best of %d rounds (pairs/s)      dodont   torch   dodont/torch" % a.rounds)
    for t in threads:
        d, p = best[("dodont", t)], best[("torch", t)]
        print("threads %d training (shift)  %7.0f %7.0f   %.2f" % (t, d[0], p[0], d[0] / p[0]))
        print("threads %d scoring           %7.0f %7.0f   %.2f" % (t, d[1], p[1], d[1] / p[1]))


if __name__ == "__main__":
    main()
