"""A plain single-file CleanRL-style DDPG+SMSE on Hopper-v4: the reference asymq's speed is
measured against (benchmarks/update_time.py, benchmarks/packing.py).

Same hyperparameters as ``algo=ddpg loss=smse env=hopper``: 256-256 MLPs (nn.Linear, ReLU), Adam
3e-4 (PyTorch's default implementation, as CleanRL uses), batch 256, γ 0.99, τ 0.005, actor and
targets every 2nd step, exploration noise N(0, 0.1), SMSE with T = 3 and the clip ±ln 2 (the
paper's Fig 7), a numpy replay buffer with a separate next-observation array. Threads are the
caller's choice (CleanRL leaves torch's default).
"""

from __future__ import annotations

import copy
import math
import time

import numpy as np
import torch


def cleanrl_style_sps(steps: int, warmup: int = 1000, T: float = 3.0, seed: int = 1) -> float:
    """Env steps/s of the reference after ``warmup`` random steps (timed from a fifth of the
    trained steps on, so allocator and kernel warm-up are excluded)."""
    import gymnasium as gym
    from torch import nn

    def mlp(n_in: int, n_out: int) -> nn.Sequential:
        return nn.Sequential(nn.Linear(n_in, 256), nn.ReLU(), nn.Linear(256, 256), nn.ReLU(), nn.Linear(256, n_out))

    torch.manual_seed(seed)
    np.random.seed(seed)
    env = gym.make("Hopper-v4")
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    od, ad = env.observation_space.shape[0], env.action_space.shape[0]
    actor, qf = mlp(od, ad), mlp(od + ad, 1)
    actor_t, qf_t = copy.deepcopy(actor), copy.deepcopy(qf)
    q_opt, a_opt = torch.optim.Adam(qf.parameters(), lr=3e-4), torch.optim.Adam(actor.parameters(), lr=3e-4)
    n = warmup + steps
    Obs, Obs2, A = np.zeros((n, od), np.float32), np.zeros((n, od), np.float32), np.zeros((n, ad), np.float32)
    R, D = np.zeros(n, np.float32), np.zeros(n, np.float32)
    t0 = time.perf_counter()
    for g in range(n):
        if g == warmup + steps // 5:
            t0 = time.perf_counter()
        if g < warmup:
            a = env.action_space.sample()
        else:
            with torch.no_grad():
                a = torch.tanh(actor(torch.Tensor(obs[None])))[0]
                a = (a + torch.normal(0.0, 0.1, size=a.shape)).clamp(-1, 1).numpy()
        o2, r, term, trunc, _ = env.step(a)
        Obs[g], Obs2[g], A[g], R[g], D[g] = obs, o2, a, r, term
        obs = env.reset()[0] if term or trunc else o2
        if g > warmup:
            idx = np.random.randint(0, g + 1, 256)
            o, a_, r_, o2_, d_ = (torch.Tensor(x[idx]) for x in (Obs, A, R, Obs2, D))
            with torch.no_grad():
                y = r_ + (1 - d_) * 0.99 * qf_t(torch.cat([o2_, torch.tanh(actor_t(o2_))], 1)).view(-1)
            td = y - qf(torch.cat([o, a_], 1)).view(-1)
            with torch.no_grad():  # SMSE, the paper's Fig 7
                w = torch.softmax(torch.clip(-td / T, -math.log(2), math.log(2)), 0) * 256
            loss = (w * td.pow(2)).mean()
            q_opt.zero_grad()
            loss.backward()
            q_opt.step()
            if g % 2 == 0:
                actor_loss = -qf(torch.cat([o, torch.tanh(actor(o))], 1)).mean()
                a_opt.zero_grad()
                actor_loss.backward()
                a_opt.step()
                for net, target in ((actor, actor_t), (qf, qf_t)):
                    for p, tp in zip(net.parameters(), target.parameters()):
                        tp.data.copy_(0.005 * p.data + 0.995 * tp.data)
    return (n - warmup - steps // 5) / (time.perf_counter() - t0)
