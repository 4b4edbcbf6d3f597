"""DQN on MinAtar Breakout and Atari Breakout: update time with MSE and with SMSE, and training
speed in env steps/s.

    python benchmarks/discrete.py [--updates 500] [--minatar-steps 6000] [--atari-steps 3000]

Update time is one gradient step on a batch of 32 at each family's settings (MinAtar: the MinAtar
net; Atari: the Nature CNN on 4×84×84 stacks rebuilt from single frames, 3-step returns), MSE and
SMSE alternating in blocks; read the ratio. Training speed runs the real trainer after the warm-up
(Atari: 10 envs per run, 1 update per 10 env steps).
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

import pandas as pd
import torch

from asymq.config import compose
from asymq.train import resolve_device, train
from update_time import agent_for, random_buffer, time_updates

ENVS = {"minatar_breakout": "MinAtar Breakout", "atari_breakout": "Atari Breakout"}


def update_times(env: str, updates: int, device: torch.device) -> dict[str, float]:
    buffer, spec = random_buffer(["algo=dqn", f"env={env}"], 4000, device)
    agents = {loss: agent_for(["algo=dqn", f"loss={loss}", f"env={env}"], spec, device) for loss in ("mse", "smse")}
    for agent in agents.values():
        time_updates(agent, buffer, 20, 0, batch_size=32)
    blocks = {loss: [] for loss in agents}
    for b in range(10):
        for loss, agent in agents.items():
            blocks[loss].append(time_updates(agent, buffer, updates // 10, b * updates, batch_size=32))
    return {loss: statistics.median(v) * 1e3 for loss, v in blocks.items()}


def env_steps_per_second(env: str, loss: str, steps: int, device: torch.device) -> float:
    cfg = compose(["algo=dqn", f"loss={loss}", f"env={env}"])
    warmup = int(cfg.algo.learning_starts) + 10 * int(cfg.env.num_envs)
    log_every = max(steps // 5 // int(cfg.env.num_envs), 1) * int(cfg.env.num_envs)
    total = warmup + steps - (warmup + steps) % int(cfg.env.num_envs)
    overrides = ["algo=dqn", f"loss={loss}", f"env={env}", f"total_steps={total}", f"eval_every={total}",
                 "eval_episodes=1", f"log_every={log_every}", f"device={device.type}"]
    if "atari" in env:
        overrides.append("env.max_episode_steps=20000")  # caps the one evaluation game (frames)
    with tempfile.TemporaryDirectory() as tmp:
        cfg = compose(overrides)
        train([cfg], [Path(tmp) / "run"])
        df = pd.read_csv(Path(tmp) / "run" / "train.csv")
    return float(df[df.step > warmup + log_every].sps.mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--updates", type=int, default=500)
    parser.add_argument("--minatar-steps", type=int, default=6000)
    parser.add_argument("--atari-steps", type=int, default=3000)
    parser.add_argument("--device", default="auto")
    args = parser.parse_args()
    torch.set_num_threads(1)
    device = resolve_device(args.device)
    for env, label in ENVS.items():
        ms = update_times(env, args.updates, device)
        steps = args.minatar_steps if "minatar" in env else args.atari_steps
        sps = {loss: env_steps_per_second(env, loss, steps, device) for loss in ("mse", "smse")}
        print(f"DQN on {label}, {device}: update (batch 32) MSE {ms['mse']:.2f} ms, SMSE {ms['smse']:.2f} ms "
              f"(SMSE / MSE = {ms['smse'] / ms['mse']:.3f}); training MSE {sps['mse']:.0f}, "
              f"SMSE {sps['smse']:.0f} env steps/s")


if __name__ == "__main__":
    main()
