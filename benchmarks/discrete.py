"""DQN on MinAtar Breakout and Atari Breakout: update time with MSE and with SMSE, and training
speed in env steps/s.

    python benchmarks/discrete.py [--updates 500] [--minatar-steps 6000] [--atari-steps 3000]
        [--envs minatar_breakout] [--updates-only]

Update time is one gradient step on a batch of 32 at each family's settings (MinAtar: the MinAtar
net; Atari: the Nature CNN on 4×84×84 stacks rebuilt from single frames, 3-step returns), MSE and
SMSE at fp32 and SMSE at bf16, alternating in blocks; read the ratios. Where the family trains with
RMSprop (MinAtar), SMSE fp32 is also timed with torch's own RMSprop in place of LeanRMSprop.
Training speed runs the real CLI (DQN+SMSE at fp32 and bf16), each run its own process, after the
warm-up (Atari: 10 envs per run, 1 update per 10 env steps), with the process's peak RSS.
"""

from __future__ import annotations

import argparse
import statistics
import torch

from asymq.config import compose
from asymq.optim import LeanRMSprop
from asymq.build import resolve_device
from update_time import agent_for, random_buffer, time_updates, trained_sps

ENVS = {"minatar_breakout": "MinAtar Breakout", "atari_breakout": "Atari Breakout"}


VARIANTS = {"MSE fp32": ["loss=mse"], "SMSE fp32": ["loss=smse"], "SMSE bf16": ["loss=smse", "precision=bf16"]}
TORCH_RMSPROP = "SMSE fp32 torch's RMSprop"


def with_torch_rmsprop(agent):
    """The agent with torch's centred foreach RMSprop, at its settings, in place of LeanRMSprop."""
    group = agent.optims["critic"].param_groups[0]
    agent.optims["critic"] = torch.optim.RMSprop(
        agent.critic.parameters(), lr=group["lr"], alpha=group["alpha"], eps=group["eps"], centered=True, foreach=True
    )
    return agent


def update_times(env: str, updates: int, device: torch.device) -> dict[str, float]:
    buffer, spec = random_buffer(["algo=dqn", f"env={env}"], 4000, device)
    agents = {name: agent_for(["algo=dqn", *over, f"env={env}"], spec, device) for name, over in VARIANTS.items()}
    if isinstance(agents["SMSE fp32"].optims["critic"], LeanRMSprop):
        agents[TORCH_RMSPROP] = with_torch_rmsprop(agent_for(["algo=dqn", "loss=smse", f"env={env}"], spec, device))
    for agent in agents.values():
        time_updates(agent, buffer, 20, 0, batch_size=32)
    blocks = {name: [] for name in agents}
    for b in range(10):
        for name, agent in agents.items():
            blocks[name].append(time_updates(agent, buffer, updates // 10, b * updates, batch_size=32))
    return {name: statistics.median(v) * 1e3 for name, v in blocks.items()}


def env_steps_per_second(env: str, overrides: list[str], steps: int, device: torch.device) -> tuple[float, float]:
    cfg = compose(["algo=dqn", f"env={env}"])
    N = int(cfg.env.num_envs)
    warmup = int(cfg.algo.learning_starts) + 10 * N
    log_every = max(steps // 5 // N, 1) * N
    total = warmup + steps - (warmup + steps) % N
    extra = ["env.max_episode_steps=20000"] if "atari" in env else []  # caps the one evaluation game (frames)
    return trained_sps(
        [
            "algo=dqn",
            f"env={env}",
            *overrides,
            f"total_steps={total}",
            f"eval_every={total}",
            "eval_episodes=1",
            f"device={device.type}",
            *extra,
        ],
        warmup,
        log_every,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--updates", type=int, default=500)
    parser.add_argument("--minatar-steps", type=int, default=6000)
    parser.add_argument("--atari-steps", type=int, default=3000)
    parser.add_argument("--device", default="auto")
    parser.add_argument("--envs", nargs="+", choices=sorted(ENVS), default=list(ENVS))
    parser.add_argument("--updates-only", action="store_true", help="skip the training runs")
    args = parser.parse_args()
    torch.set_num_threads(1)
    device = resolve_device(args.device)
    for env in args.envs:
        ms = update_times(env, args.updates, device)
        steps = args.minatar_steps if "minatar" in env else args.atari_steps
        lean = f", LeanRMSprop / torch's = {ms['SMSE fp32'] / ms[TORCH_RMSPROP]:.3f}" if TORCH_RMSPROP in ms else ""
        print(
            f"DQN on {ENVS[env]}, {device}, 1 thread: update (batch 32) "
            + ", ".join(f"{k} {v:.2f} ms" for k, v in ms.items())
            + f" (SMSE / MSE = {ms['SMSE fp32'] / ms['MSE fp32']:.3f}, SMSE fp32 / bf16 = "
            f"{ms['SMSE fp32'] / ms['SMSE bf16']:.2f}{lean})"
        )
        if args.updates_only:
            continue
        for precision in ("fp32", "bf16"):
            sps, rss = env_steps_per_second(env, ["loss=smse", f"precision={precision}"], steps, device)
            print(f"  training DQN+SMSE {precision}: {sps:.0f} env steps/s, peak RSS {rss:.0f} MB")


if __name__ == "__main__":
    main()
