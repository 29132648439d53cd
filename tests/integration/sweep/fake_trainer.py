#!/usr/bin/env python3
"""A stand-in for `dodont-train skills` in sweep_cli_test.py, with the behaviours the runner relies
on and nothing else: one metrics.jsonl line per epoch, a checkpoint every `--every` epochs (the
epoch number, written atomically), --resume continues after the checkpoint's epoch (appending to
the log, so epochs after the checkpoint appear twice after a kill), and SIGTERM stops it after the
current epoch with a checkpoint and exit 0, as the trainer does.

    fake_trainer.py --out DIR --epochs N [--every K] [--resume] [--sleep S] [--fail-if FILE]
"""
import argparse
import json
import os
import pathlib
import signal
import sys
import time

stop = False


def on_term(*_):
    global stop
    stop = True


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True, type=pathlib.Path)
    ap.add_argument("--epochs", required=True, type=int)
    ap.add_argument("--every", type=int, default=2)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--sleep", type=float, default=0.0)
    ap.add_argument("--fail-if", type=pathlib.Path)
    a = ap.parse_args()
    signal.signal(signal.SIGTERM, on_term)
    a.out.mkdir(parents=True, exist_ok=True)
    with open(a.out / "ran", "a") as f:  # how often it was started, for the tests
        f.write("resume\n" if a.resume else "start\n")
    if a.fail_if and a.fail_if.exists():
        print(f"fake_trainer: {a.fail_if.name} says this run is broken", file=sys.stderr)
        return 3
    ckpt = a.out / "checkpoint"
    epoch = int(ckpt.read_text()) if a.resume else 0
    with open(a.out / "metrics.jsonl", "a" if a.resume else "w") as log:
        while epoch < a.epochs:
            time.sleep(a.sleep)
            epoch += 1
            log.write(json.dumps({"epoch": epoch, "value": epoch * epoch}) + "\n")
            log.flush()
            if epoch % a.every == 0 or epoch == a.epochs or stop:
                tmp = a.out / "checkpoint.tmp"
                tmp.write_text(str(epoch))
                os.replace(tmp, ckpt)
            if stop:
                break
    return 0


if __name__ == "__main__":
    sys.exit(main())
