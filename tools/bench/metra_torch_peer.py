#!/usr/bin/python3
"""The SAC + METRA gradient step of trainer/metra written in PyTorch: the peer for
dodont_metra_bench. Same sizes (cheetah: obs 18, action 6, skill 4; batch 256), same networks
(policy tanh MLP -> [mean, log sigma], twin ReLU critics with targets, ReLU phi), same order
(phi step, dual step, rewards recomputed, critics, policy, alpha, Polyak), Adam lr 1e-4. Written
the way a careful PyTorch user would, at its best: OpenBLAS, foreach Adam, critics frozen for the
policy loss (our step skips those gradients too), Polyak with torch._foreach ops.

Run with Debian's python (/usr/bin/python3 sees python3-torch). Threads are fixed before torch
loads, so one process measures one thread count. Prints one JSON line per width.

  /usr/bin/python3 tools/bench/metra_torch_peer.py --width 256 --threads 1 --steps 60
"""
import argparse
import json
import os
import sys
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--width", type=int, nargs="+", default=[256, 1024])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=60, help="steps at width 256 (1024: steps/6+1)")
    args = ap.parse_args()
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, str(args.threads))
    # Idle OpenMP workers spin by default; on a shared machine that stalls every parallel region
    # (measured: 1.6 steps/s instead of 18-30 at width 256). Sleeping waits are PyTorch at its best.
    if args.threads > 1:
        os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import torch  # after the thread variables: OpenBLAS and OpenMP read them at load

    torch.set_num_threads(args.threads)
    torch.manual_seed(1)
    for width in args.width:
        steps = args.steps if width == 256 else args.steps // 6 + 1
        rate, cpu_rate = measure(torch, width, steps)
        print(json.dumps({"peer": "pytorch", "torch": torch.__version__, "width": width,
                          "threads": args.threads, "steps": steps, "steps_per_s": rate,
                          "steps_per_cpu_s": cpu_rate,
                          "openblas_threads": int(os.environ["OPENBLAS_NUM_THREADS"])}))
        sys.stdout.flush()


def measure(torch, width, steps):
    nn = torch.nn
    O, A, D, B = 18, 6, 4, 256
    gamma, tau, eps, log_std_min, log_std_max = 0.99, 0.005, 1e-3, -13.815511, 2.0
    target_entropy = -0.5 * A

    def mlp(i, o, act):
        return nn.Sequential(nn.Linear(i, width), act(), nn.Linear(width, width), act(),
                             nn.Linear(width, o))

    policy = mlp(O + D, 2 * A, nn.Tanh)
    q1, q2 = mlp(O + D + A, 1, nn.ReLU), mlp(O + D + A, 1, nn.ReLU)
    q1t, q2t = mlp(O + D + A, 1, nn.ReLU), mlp(O + D + A, 1, nn.ReLU)
    q1t.load_state_dict(q1.state_dict())
    q2t.load_state_dict(q2.state_dict())
    phi = mlp(O, D, nn.ReLU)
    log_alpha = torch.tensor(float(torch.log(torch.tensor(0.01))), requires_grad=True)
    log_lam = torch.tensor(float(torch.log(torch.tensor(30.0))), requires_grad=True)
    adam = lambda ps: torch.optim.Adam(ps, lr=1e-4, foreach=True)
    p_opt, q_opt = adam(policy.parameters()), adam(list(q1.parameters()) + list(q2.parameters()))
    a_opt, phi_opt, dual_opt = adam([log_alpha]), adam(phi.parameters()), adam([log_lam])
    q_params = list(q1.parameters()) + list(q2.parameters())
    qt_params = list(q1t.parameters()) + list(q2t.parameters())

    # A replay buffer of 4096 random transitions, sampled with replacement like ours.
    N = 4096
    buf_obs, buf_next = torch.randn(N, O), torch.randn(N, O)
    buf_act = torch.rand(N, A) * 2 - 1
    z = torch.randn(N, D)
    buf_z = z / z.norm(dim=1, keepdim=True)
    buf_done = (torch.arange(N) % 200 == 199).float()

    def sample_action(out):
        mean, log_std = out[:, :A], out[:, A:].clamp(log_std_min, log_std_max)
        std = log_std.exp()
        e = torch.randn_like(mean)
        u = mean + std * e
        a = torch.tanh(u)
        logp = (-0.5 * e * e - log_std - 0.91893853320467274
                - torch.log(1 - a * a + 1e-6)).sum(1)
        return a, logp

    def step():
        idx = torch.randint(0, N, (B,))
        obs, nxt, act, sk, done = buf_obs[idx], buf_next[idx], buf_act[idx], buf_z[idx], buf_done[idx]
        # phi and the dual variable
        both = torch.cat([obs, nxt])
        f = phi(both)
        d = f[B:] - f[:B]
        pen = torch.clamp(1.0 - (d * d).mean(1), max=eps)
        lam = log_lam.exp().detach()
        phi_loss = -((d * sk).sum(1) + lam * pen).mean()
        phi_opt.zero_grad(set_to_none=True)
        phi_loss.backward()
        phi_opt.step()
        dual_loss = log_lam * pen.detach().mean()
        dual_opt.zero_grad(set_to_none=True)
        dual_loss.backward()
        dual_opt.step()
        with torch.no_grad():
            f = phi(both)
            r = ((f[B:] - f[:B]) * sk).sum(1)
        # SAC on concat(obs, z)
        inp, ninp = torch.cat([obs, sk], 1), torch.cat([nxt, sk], 1)
        alpha = log_alpha.exp().detach()
        with torch.no_grad():
            a2, logp2 = sample_action(policy(ninp))
            tin = torch.cat([ninp, a2], 1)
            v = torch.min(q1t(tin), q2t(tin)).squeeze(1) - alpha * logp2
            y = r + gamma * (1 - done) * v
        cin = torch.cat([inp, act], 1)
        q_loss = 0.5 * ((q1(cin).squeeze(1) - y) ** 2).mean() + \
            0.5 * ((q2(cin).squeeze(1) - y) ** 2).mean()
        q_opt.zero_grad(set_to_none=True)
        q_loss.backward()
        q_opt.step()
        for p in q_params:
            p.requires_grad_(False)
        a, logp = sample_action(policy(inp))
        pin = torch.cat([inp, a], 1)
        p_loss = (alpha * logp - torch.min(q1(pin), q2(pin)).squeeze(1)).mean()
        p_opt.zero_grad(set_to_none=True)
        p_loss.backward()
        p_opt.step()
        for p in q_params:
            p.requires_grad_(True)
        a_loss = -(log_alpha * (logp.detach() + target_entropy)).mean()
        a_opt.zero_grad(set_to_none=True)
        a_loss.backward()
        a_opt.step()
        with torch.no_grad():
            torch._foreach_mul_(qt_params, 1 - tau)
            torch._foreach_add_(qt_params, q_params, alpha=tau)

    for _ in range(3):
        step()
    c0, t0 = time.process_time(), time.perf_counter()
    for _ in range(steps):
        step()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return steps / wall, steps / cpu


if __name__ == "__main__":
    main()
