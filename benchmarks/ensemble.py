"""REDQ's update with the batched ensemble vs a loop over N separate critics, and REDQ's training
speed vs SAC-S+SMSE.

    python benchmarks/ensemble.py [--steps 10] [--device auto]

Part 1 times one env step of REDQ's updates (G = 20 critic updates, each with Polyak, then one
policy and α update) at Hopper-v4 sizes, batch 256: asymq's agent (the N critics one stacked
ensemble, one batched matmul per layer) at fp32 and at bf16, against a plain reference written
below the way watchernyu/REDQ does it (N nn.Sequential critics, one Adam each, Python loops over
them), interleaved. Part 2 trains REDQ (fp32, bf16) and SAC-S+SMSE on Hopper-v4 through the real
CLI, each in its own process, and reports env steps/s after the warm-up and peak RSS.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import torch
from torch import nn

from asymq import seeding
from asymq.build import resolve_device
from update_time import agent_for, random_buffer, trained_sps


class LoopREDQ:
    """Reference REDQ update: N separate critics in Python lists (as in watchernyu/REDQ)."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        device: torch.device,
        N: int = 10,
        M: int = 2,
        G: int = 20,
        hidden: int = 256,
        lr: float = 3e-4,
    ) -> None:
        def mlp(n_in: int, n_out: int) -> nn.Sequential:
            return nn.Sequential(
                nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, n_out)
            ).to(device)

        self.N, self.M, self.G, self.act_dim = N, M, G, act_dim
        self.qs = [mlp(obs_dim + act_dim, 1) for _ in range(N)]
        self.q_targets = [copy.deepcopy(q) for q in self.qs]
        self.q_opts = [torch.optim.Adam(q.parameters(), lr=lr) for q in self.qs]
        self.actor = mlp(obs_dim, 2 * act_dim)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=lr)
        self.log_alpha = torch.zeros(1, requires_grad=True, device=device)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=lr)

    def sample(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mean, log_std = self.actor(obs).chunk(2, -1)
        log_std = -5 + 3.5 * (torch.tanh(log_std) + 1)
        normal = torch.distributions.Normal(mean, log_std.exp())
        x = normal.rsample()
        y = torch.tanh(x)
        return y, (normal.log_prob(x) - torch.log(1 - y.pow(2) + 1e-6)).sum(-1, keepdim=True)

    def update(self, sample) -> None:
        for _ in range(self.G):
            b = sample()
            obs, act, rew, nxt, disc = (x[0] for x in b)
            with torch.no_grad():
                next_a, next_logp = self.sample(nxt)
                idx = torch.randperm(self.N)[: self.M]
                q_next = torch.cat([self.q_targets[i](torch.cat([nxt, next_a], -1)) for i in idx], -1)
                y = rew[:, None] + disc[:, None] * (
                    q_next.min(-1, keepdim=True).values - self.log_alpha.exp() * next_logp
                )
            q = torch.cat([qi(torch.cat([obs, act], -1)) for qi in self.qs], -1)
            loss = (q - y).pow(2).mean() * self.N
            for opt in self.q_opts:
                opt.zero_grad()
            loss.backward()
            for opt in self.q_opts:
                opt.step()
            with torch.no_grad():
                for q_net, q_t in zip(self.qs, self.q_targets):
                    for p, pt in zip(q_net.parameters(), q_t.parameters()):
                        pt.mul_(0.995).add_(0.005 * p)
        for q_net in self.qs:
            q_net.requires_grad_(False)
        a, logp = self.sample(obs)
        q = torch.cat([qi(torch.cat([obs, a], -1)) for qi in self.qs], -1).mean(-1, keepdim=True)
        actor_loss = (self.log_alpha.exp().detach() * logp - q).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        for q_net in self.qs:
            q_net.requires_grad_(True)
        alpha_loss = -(self.log_alpha * (logp.detach() - self.act_dim)).mean()
        self.alpha_opt.zero_grad()
        alpha_loss.backward()
        self.alpha_opt.step()


def timed(fn, repeats: int, device: torch.device) -> float:
    if device.type == "cuda":
        torch.cuda.synchronize()
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn()
    if device.type == "cuda":
        torch.cuda.synchronize()
    return (time.perf_counter() - t0) / repeats


def update_time(steps: int, device: torch.device) -> None:
    buffer, spec = random_buffer(["env=hopper"], 5000, device)
    gens = seeding.generators([0], "replay", device)
    sample = lambda: buffer.sample(256, gens, 0.99)
    ours = agent_for(["algo=redq", "loss=mse", "env=hopper"], spec, device)
    ours_bf16 = agent_for(["algo=redq", "loss=mse", "env=hopper", "precision=bf16"], spec, device)
    ref = LoopREDQ(spec.obs_shape[0], spec.act_shape[0], device)
    step = iter(range(10**9))
    run = {
        "batched ensemble (asymq), fp32": lambda: ours.update(sample, next(step), 20),
        "batched ensemble (asymq), bf16": lambda: ours_bf16.update(sample, next(step), 20),
        "loop over N critics (reference)": lambda: ref.update(sample),
    }
    for fn in run.values():
        fn()  # warm-up
    times = {name: [] for name in run}
    for _ in range(steps):
        for name, fn in run.items():
            times[name].append(timed(fn, 1, device))
    ms = {name: statistics.median(v) * 1e3 for name, v in times.items()}
    print(f"REDQ update per env step (N=10, M=2, G=20, batch 256, Hopper-v4 sizes), {device}:")
    for name, v in ms.items():
        print(f"  {name:32s} {v:8.1f} ms  (median of {steps})")
    fp32, bf16 = ms["batched ensemble (asymq), fp32"], ms["batched ensemble (asymq), bf16"]
    print(
        f"  loop / batched fp32 = {ms['loop over N critics (reference)'] / fp32:.2f}; "
        f"batched fp32 / bf16 = {fp32 / bf16:.2f}"
    )


def env_steps_per_second(overrides: list[str], steps: int, warmup: int, device: torch.device) -> tuple[float, float]:
    log_every = max(steps // 4, 1)
    return trained_sps(
        [
            "env=hopper",
            *overrides,
            f"total_steps={warmup + steps}",
            f"algo.learning_starts={warmup}",
            f"eval_every={warmup + steps}",
            "eval_episodes=1",
            f"device={device.type}",
        ],
        warmup,
        log_every,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=10, help="timed env steps of updates per variant")
    parser.add_argument("--device", default="auto")
    args = parser.parse_args()
    torch.set_num_threads(1)
    device = resolve_device(args.device)
    update_time(args.steps, device)
    runs = {
        "REDQ, fp32": (["algo=redq", "loss=mse"], 40),
        "REDQ, bf16": (["algo=redq", "loss=mse", "precision=bf16"], 40),
        "SAC-S+SMSE, fp32": (["algo=sac_s", "loss=smse"], 2000),
    }
    print(f"Training on Hopper-v4, {device}, 1 thread, each run its own process:")
    for name, (overrides, steps) in runs.items():
        sps, rss = env_steps_per_second(overrides, steps, 1000, device)
        print(f"  {name:18s} {sps:7.2f} env steps/s   peak RSS {rss:5.0f} MB")


if __name__ == "__main__":
    main()
