"""What one estimation-bias measurement (paper Algorithm 2, Fig 3) costs on this machine.

    python benchmarks/bias_cost.py [--envs hopper ant] [--pairs 200]

For each env, times ``BiasMeter.measure`` for a fresh DDPG agent on ``--pairs`` pairs at the
paper's horizon (500 steps) with the simulators stepped one at a time (``bias.envs=1``: a policy
call per simulator step) and together (the default ``bias.envs=64``: one batched call for all),
and reports simulator steps per second. A Monte-Carlo return costs at most 500 steps, so the
paper's point (10,000 pairs) costs at most 5M steps, and a run's 20 points at most 100M: the
extrapolation below is that upper bound (a policy that falls early costs less).
"""

from __future__ import annotations

import argparse

import torch

from asymq import envs
from asymq.bias import BiasMeter
from asymq.config import compose
from asymq.build import build_loss, make_agent


def rate(env: str, pairs: int, sims: int) -> float:
    """Simulator steps per second of one measurement (exploration + Monte-Carlo rollouts)."""
    cfg = compose(
        [
            "algo=ddpg",
            f"env={env}",
            "bias.points=1",
            f"bias.pairs={pairs}",
            "bias.transitions=2000",
            f"bias.envs={sims}",
            "device=cpu",
        ]
    )
    spec = envs.spec_of(cfg.env)
    agent = make_agent(cfg, spec, build_loss([cfg.loss]), [1], torch.device("cpu"))
    meter = BiasMeter(cfg, [1])
    try:
        meter.measure(agent, 1)  # builds the simulators
        [row] = meter.measure(agent, 2)
    finally:
        meter.close()
    return row["sim_steps"] / row["cost_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--envs", nargs="+", default=["hopper", "ant"])
    parser.add_argument("--pairs", type=int, default=200)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"{'env':12s} {'one at a time':>15s} {'64 together':>14s}  {'full point (5M)':>16s}  {'20 points':>10s}")
    for env in args.envs:
        one, together = rate(env, args.pairs, 1), rate(env, args.pairs, 64)
        point = 10_000 * 500 / together
        print(f"{env:12s} {one:11.0f} st/s {together:10.0f} st/s  {point / 60:12.0f} min  {20 * point / 3600:8.1f} h")


if __name__ == "__main__":
    main()
