"""Update time of DDPG with MSE vs SMSE at Hopper sizes (batch 256), and end-to-end training speed.

    python benchmarks/update_time.py [--updates 2000] [--steps 3000]

Part 1 times ``agent.update`` (one critic update per env step, the actor and targets every 2nd,
as in training) on a buffer of real Hopper-v4 transitions; MSE and SMSE alternate in blocks so
drift on a shared machine hits both alike, and the ratio is what to read (the paper's claim,
Fig 10: SMSE adds almost nothing). Part 2 trains DDPG+SMSE on Hopper-v4 through the real
trainer and reports env steps/s after the warm-up (one member, one thread, CPU unless a GPU is
there), beside the plain CleanRL-style single-file DDPG+SMSE of benchmarks/reference_ddpg.py
(numpy buffer, nn.Linear, Adam; SMSE as the paper's Fig 7) run the same way in the same process.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from asymq import envs, seeding
from asymq.buffer import ReplayBuffer
from asymq.config import compose
from asymq.build import build_loss, make_agent, make_buffer, resolve_device, set_numerics
from asymq.rundir import population
from asymq.train import train

from reference_ddpg import cleanrl_style_sps


def random_buffer(
    overrides: list[str], n: int, device: torch.device, members: int = 1
) -> tuple[ReplayBuffer, envs.EnvSpec]:
    """A run's (or a population's) replay buffer holding ``n`` transitions per member of uniformly
    random actions, and the spec."""
    cfg = compose(overrides)
    spec = envs.spec_of(cfg.env)
    vec, obs = envs.make_vector(cfg.env, list(range(members * int(cfg.env.num_envs))))
    buffer = make_buffer(cfg, spec, members, device)
    buffer.start(obs)
    rng = np.random.default_rng(0)
    for _ in range(n // int(cfg.env.num_envs)):
        if spec.n_actions:
            action = rng.integers(spec.n_actions, size=vec.num_envs)
        else:
            action = rng.uniform(spec.act_low, spec.act_high, size=(vec.num_envs, *spec.act_shape)).astype(np.float32)
        nxt, r, term, trunc, info = vec.step(action)
        done = term | trunc
        buffer.add(action, r, term, envs.final_obs(nxt, done, info), done, nxt)
    vec.close()
    return buffer, spec


def agent_for(overrides: list[str], spec: envs.EnvSpec, device: torch.device, members: int = 1):
    """The agent a run (or a population of ``members`` seeds) of ``overrides`` builds, its precision
    included, with the run's numerics (threads, denormals flushed on CPU)."""
    cfg = compose([*overrides, f"device={device.type}"])
    set_numerics(cfg, device)
    return make_agent(cfg, spec, build_loss([cfg.loss] * members), list(range(1, members + 1)), device)


def trained_sps(overrides: list[str], warmup: int, log_every: int) -> tuple[float, float]:
    """A real run of ``python -m asymq overrides`` in its own process: env steps/s of its train.csv
    intervals after ``warmup`` + one interval, and the process's peak RSS in MB."""
    with tempfile.TemporaryDirectory() as tmp:
        with open(Path(tmp) / "log", "w") as log:
            proc = subprocess.Popen(
                [sys.executable, "-m", "asymq", f"hydra.run.dir={tmp}/run", *overrides, f"log_every={log_every}"],
                stdout=log,
                stderr=log,
                env={**os.environ, "WANDB_MODE": "disabled"},
            )
            _, status, usage = os.wait4(proc.pid, 0)
            proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode:
            raise RuntimeError(f"run failed: {' '.join(overrides)}\n{(Path(tmp) / 'log').read_text()[-2000:]}")
        df = pd.read_csv(Path(tmp) / "run" / "train.csv")
    return float(df[df.step > warmup + log_every].sps.mean()), usage.ru_maxrss / 1024


def time_updates(agent, buffer: ReplayBuffer, updates: int, first_step: int, batch_size: int = 256) -> float:
    """Seconds per update call (for DDPG: a critic update every step, the actor every 2nd)."""
    gens = seeding.generators([0], "replay", agent.device)
    sample = lambda: buffer.sample(batch_size, gens, agent.gamma, agent.n_step)
    if agent.device.type == "cuda":
        torch.cuda.synchronize()
    t0 = time.perf_counter()
    for step in range(first_step, first_step + updates):
        agent.update(sample, step, 1)
    if agent.device.type == "cuda":
        torch.cuda.synchronize()
    return (time.perf_counter() - t0) / updates


def update_time(updates: int, device: torch.device) -> None:
    buffer, spec = random_buffer(["env=hopper"], 20_000, device)
    agents = {name: agent_for(["algo=ddpg", f"loss={name}", "env=hopper"], spec, device) for name in ("mse", "smse")}
    for agent in agents.values():  # warm-up: allocator, kernels, Adam state
        time_updates(agent, buffer, 100, 0)
    blocks = {name: [] for name in agents}
    for b in range(10):
        for name, agent in agents.items():
            blocks[name].append(time_updates(agent, buffer, updates // 10, 100 + b * updates))
    ms = {name: statistics.median(v) * 1e3 for name, v in blocks.items()}
    print(f"DDPG update per env step, Hopper-v4 sizes, batch 256, {device}, {torch.get_num_threads()} thread(s):")
    for name, v in ms.items():
        print(f"  {name:5s} {v:7.3f} ms  (median of 10 blocks of {updates // 10})")
    print(f"  SMSE / MSE = {ms['smse'] / ms['mse']:.3f}  (SMSE adds {ms['smse'] - ms['mse']:+.3f} ms)")


def end_to_end(steps: int, device: torch.device) -> float:
    warmup = 1000
    with tempfile.TemporaryDirectory() as tmp:
        cfg = compose(
            [
                "algo=ddpg",
                "loss=smse",
                "env=hopper",
                f"total_steps={warmup + steps}",
                f"algo.learning_starts={warmup}",
                f"eval_every={warmup + steps}",
                "eval_episodes=1",
                "log_every=500",
                f"device={device.type}",
            ]
        )
        t0 = time.perf_counter()
        train(population([cfg], [Path(tmp) / "run"]))
        wall = time.perf_counter() - t0
        df = pd.read_csv(Path(tmp) / "run" / "train.csv")
    trained = df[df.step > warmup + 500]  # intervals wholly after the warm-up
    print(
        f"End-to-end DDPG+SMSE on Hopper-v4, {device}: {trained.sps.mean():.0f} env steps/s after "
        f"{warmup} warm-up steps (mean over {len(trained)} intervals of 500; whole run {wall:.0f} s)"
    )
    return float(trained.sps.mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--updates", type=int, default=2000)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--device", default="auto")
    args = parser.parse_args()
    torch.set_num_threads(1)
    device = resolve_device(args.device)
    update_time(args.updates, device)
    ours = end_to_end(args.steps, device)
    if device.type == "cpu":
        ref = cleanrl_style_sps(args.steps)
        print(
            f"CleanRL-style single-file DDPG+SMSE, same settings: {ref:.0f} env steps/s "
            f"(asymq / reference = {ours / ref:.2f})"
        )


if __name__ == "__main__":
    main()
