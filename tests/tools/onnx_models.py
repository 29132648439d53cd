#!/usr/bin/python3
"""PyTorch models exported to ONNX, their calibration inputs as .npy and PyTorch's own outputs on
them: the independent peer that onnx_import_test checks dodont's import against.

    onnx_models.py OUT_DIR
"""
import pathlib
import sys

import numpy as np
import torch
from torch import nn

out = pathlib.Path(sys.argv[1])
out.mkdir(parents=True, exist_ok=True)
torch.manual_seed(0)
rng = np.random.default_rng(0)


def export(model, args, name, input_names, dynamic=None):
    model.eval()
    torch.onnx.export(model, args, str(out / f"{name}.onnx"), input_names=input_names,
                      output_names=["out"], dynamic_axes=dynamic)


def save(name, array):
    np.save(out / f"{name}.npy", array)


class Policy(nn.Module):
    """obs ++ z -> tanh MLP -> tanh actions, as a METRA policy's mean (Gemm with transB = 1)."""

    def __init__(self):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(19, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh(),
                                 nn.Linear(64, 6), nn.Tanh())

    def forward(self, obs, z):
        return self.net(torch.cat([obs, z], dim=-1))


class Scorer(nn.Module):
    """Two padded, strided convolutions on an NCHW frame pair, flatten, dense, sigmoid."""

    def __init__(self):
        super().__init__()
        self.net = nn.Sequential(nn.Conv2d(6, 8, 4, stride=2, padding=1), nn.ReLU(),
                                 nn.Conv2d(8, 16, 3, stride=2), nn.ReLU(), nn.Flatten(),
                                 nn.Linear(16 * 7 * 7, 32), nn.ReLU(), nn.Linear(32, 1),
                                 nn.Sigmoid())

    def forward(self, x):
        return self.net(x)


# 1. The policy, batch symbolic (dynamic_axes), two inputs.
policy = Policy()
obs = rng.normal(size=(200, 17)).astype(np.float32) * np.linspace(0.2, 3.0, 17, dtype=np.float32)
z = rng.normal(size=(200, 2)).astype(np.float32)
z /= np.linalg.norm(z, axis=1, keepdims=True)
export(policy, (torch.zeros(1, 17), torch.zeros(1, 2)), "policy", ["obs", "z"],
       {"obs": {0: "batch"}, "z": {0: "batch"}, "out": {0: "batch"}})
save("obs", obs)
save("z", z)
with torch.no_grad():
    save("policy_out", policy(torch.from_numpy(obs), torch.from_numpy(z)).numpy())

# 2. The scorer on 6 x 32 x 32 frames in [0, 1].
scorer = Scorer()
with torch.no_grad():  # a larger last layer, so p spreads over (0, 1)
    scorer.net[7].weight.mul_(8.0)
frames = rng.uniform(size=(64, 6, 32, 32)).astype(np.float32)
export(scorer, (torch.zeros(1, 6, 32, 32),), "scorer", ["frames"])
save("frames", frames)
with torch.no_grad():
    save("scorer_out", scorer(torch.from_numpy(frames)).numpy())

# 3. A 1-D input: torch writes MatMul + Add(bias, product); ELU; float64 calibration rows.
vec = nn.Sequential(nn.Linear(9, 16), nn.ELU(), nn.Linear(16, 3))
x = rng.normal(size=(100, 9))
export(vec, (torch.zeros(9),), "vector", ["x"])
save("x", x)
with torch.no_grad():
    save("vector_out", vec(torch.from_numpy(x.astype(np.float32))).numpy())

# 4. A cheetah policy as torch users write one: its own normaliser ((x - mean) / std, Sub and Div
# by constants) on obs ++ z, the trainer's layout of the cheetah (18 observations, 2 skill values).
class CheetahPolicy(nn.Module):
    def __init__(self, std):
        super().__init__()
        self.register_buffer("mean", torch.linspace(-0.1, 0.1, 20))
        self.register_buffer("std", torch.from_numpy(std))
        self.net = nn.Sequential(nn.Linear(20, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh(),
                                 nn.Linear(64, 6), nn.Tanh())

    def forward(self, x):
        return self.net((x - self.mean) / self.std)


spread = np.array([3, .1, .3, .4, .5, .5, .4, .5, .4, 3, 1, 3, 8, 10, 12, 8, 10, 12, 1, 1],
                  np.float32)
cheetah = CheetahPolicy(spread)
obs_z = (rng.normal(size=(2000, 20)) * spread).astype(np.float32)
obs_z[:, 18:] = [0.6, -0.8]
export(cheetah, (torch.zeros(1, 20),), "cheetah", ["obs_z"])
save("obs_z", obs_z)
with torch.no_grad():
    save("cheetah_out", cheetah(torch.from_numpy(obs_z)).numpy())

# 5. What the import refuses: an op it does not have, a symbolic feature dimension.
export(nn.Sequential(nn.Linear(4, 4), nn.Softplus()), (torch.zeros(1, 4),), "softplus", ["x"])
export(nn.Sequential(nn.Linear(4, 4)), (torch.zeros(1, 4),), "dynamic", ["x"],
       {"x": {0: "batch", 1: "width"}})
export(nn.Sequential(nn.Linear(4, 4), nn.ELU(alpha=0.5)), (torch.zeros(1, 4),), "elu_alpha", ["x"])
print(f"onnx_models.py: wrote {out}")
