#!/usr/bin/python3
"""PyTorch peer of dodont's instruction-network benchmark (trainer/instruction/bench).

The same network, data and step as `dodont_instruction_bench`: two stacked 64x64 RGB frames
(6 channels), conv 4x4 stride 2 with 32-64-128-256 channels + ReLU, fc 1024-256-256-1 (ReLU),
tanh mapped to [0, 1]; a training step draws a class-balanced batch of 256 pairs from uint8
videos, shifts each by its own random offset of +-4 pixels (edges repeated, both frames alike),
scales to [0, 1], then forward, BCE, backward and Adam (lr 1e-4). Scoring runs every adjacent pair
of the videos through the network in chunks of 256 without gradients.

Prints one line per thread count:
  torch threads N: training T pairs/s (batch 256, incl. shift), scoring S pairs/s (chunks of 256)

Run with Debian's python3-torch: /usr/bin/python3 tools/bench/instruction_torch_peer.py
"""
import argparse
import os
import time


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    ap.add_argument("--steps", type=int, default=10, help="measured training steps of 256")
    ap.add_argument("--warmup", type=int, default=3, help="training steps before timing")
    return ap.parse_args()


ARGS = parse_args()
THREADS = [int(t) for t in ARGS.threads.split(",")]
# Before torch loads (OpenMP and OpenBLAS read these at load): one thread count sets every pool;
# idle OpenMP workers spin by default, which stalls parallel regions on a shared machine, so
# sleeping waits (PyTorch at its best there).
if len(THREADS) == 1:
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, str(THREADS[0]))
if max(THREADS) > 1:
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import torch  # noqa: E402
import torch.nn as nn  # noqa: E402
import torch.nn.functional as F  # noqa: E402


def make_net(channels=(32, 64, 128, 256), hidden=(256, 256), size=64):
    layers, cin = [], 6
    for cout in channels:
        layers += [nn.Conv2d(cin, cout, 4, stride=2), nn.ReLU()]
        cin = cout
        size = (size - 4) // 2 + 1
    layers.append(nn.Flatten())
    fin = cin * size * size
    for h in hidden:
        layers += [nn.Linear(fin, h), nn.ReLU()]
        fin = h
    layers += [nn.Linear(fin, 1), nn.Tanh()]
    return nn.Sequential(*layers)


def pad_videos(videos, pad):
    """[V, F, H, W, 3] uint8 -> [V, F, 3, H + 2 pad, W + 2 pad] uint8, edges repeated (once, so
    each batch only slices: the random shift at its cheapest)."""
    v, f, h, w, _ = videos.shape
    x = videos.reshape(v * f, h, w, 3).permute(0, 3, 1, 2).float()
    x = F.pad(x, (pad, pad, pad, pad), mode="replicate").to(torch.uint8)
    return x.reshape(v, f, 3, h + 2 * pad, w + 2 * pad)


def make_batch(padded, labels, batch, pad, gen):
    """Class-balanced pairs (half Do, half Don't), each with its own random shift (both frames
    alike), as [B, 6, H, W] floats in [0, 1] (channels-last memory, mkldnn's fastest)."""
    n_frames = padded.shape[1]
    h, w = padded.shape[3] - 2 * pad, padded.shape[4] - 2 * pad
    half = batch // 2
    do_ids = [i for i, l in enumerate(labels) if l == 1]
    dont_ids = [i for i, l in enumerate(labels) if l == 0]
    vid = torch.cat([
        torch.tensor(do_ids)[torch.randint(len(do_ids), (batch - half,), generator=gen)],
        torch.tensor(dont_ids)[torch.randint(len(dont_ids), (half,), generator=gen)]]).tolist()
    frame = torch.randint(n_frames - 1, (batch,), generator=gen).tolist()
    off = torch.randint(2 * pad + 1, (batch, 2), generator=gen).tolist()
    xs = torch.stack([padded[v, f:f + 2, :, dy:dy + h, dx:dx + w].reshape(6, h, w)
                      for v, f, (dy, dx) in zip(vid, frame, off)])
    x = xs.float().div_(255.0).contiguous(memory_format=torch.channels_last)
    y = torch.cat([torch.ones(batch - half), torch.zeros(half)]).unsqueeze(1)
    return x, y


def bench(threads, steps, warmup, videos, labels):
    torch.set_num_threads(threads)
    torch.manual_seed(1)
    gen = torch.Generator().manual_seed(2)
    net = make_net().to(memory_format=torch.channels_last)
    padded = pad_videos(videos, 4)
    opt = torch.optim.Adam(net.parameters(), lr=1e-4)

    def train_step():
        x, y = make_batch(padded, labels, 256, 4, gen)
        p = (net(x) + 1) * 0.5
        loss = F.binary_cross_entropy(p.clamp(1e-7, 1 - 1e-7), y)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    for _ in range(warmup):
        train_step()
    t0 = time.perf_counter()
    for _ in range(steps):
        train_step()
    train_rate = steps * 256 / (time.perf_counter() - t0)

    # Scoring: every adjacent pair, chunks of 256, no shift.
    v, f = videos.shape[0], videos.shape[1]
    pairs = [(i, j) for i in range(v) for j in range(f - 1)]

    def score_all():
        with torch.no_grad():
            for k in range(0, len(pairs), 256):
                chunk = pairs[k:k + 256]
                vi = torch.tensor([p[0] for p in chunk])
                fi = torch.tensor([p[1] for p in chunk])
                pair = torch.stack([videos[vi, fi], videos[vi, fi + 1]], dim=1)
                b, _, h, w, _ = pair.shape
                x = pair.permute(0, 1, 4, 2, 3).reshape(b, 6, h, w).float().div_(255.0)
                (net(x.contiguous(memory_format=torch.channels_last)) + 1) * 0.5

    net.eval()
    score_all()
    t0 = time.perf_counter()
    score_all()
    score_rate = len(pairs) / (time.perf_counter() - t0)
    return train_rate, score_rate


def main():
    a = ARGS
    # Synthetic videos as in the C++ bench (the cost does not depend on the pixels): 4 videos of
    # 300 frames, 2 Do and 2 Don't.
    g = torch.Generator().manual_seed(7)
    videos = torch.randint(0, 256, (4, 300, 64, 64, 3), dtype=torch.uint8, generator=g)
    labels = [0, 1, 0, 1]
    for t in THREADS:
        train_rate, score_rate = bench(t, a.steps, a.warmup, videos, labels)
        print("torch threads %d: training %.0f pairs/s (batch 256, incl. shift), scoring %.0f "
              "pairs/s (chunks of 256)" % (t, train_rate, score_rate), flush=True)


if __name__ == "__main__":
    main()
