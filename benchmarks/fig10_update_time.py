"""Fig 10: update time per training step of DDPG, TD3, SAC-D, SAC-S, DDPG+SMSE and SAC-S+SMSE at
Ant sizes (Ant-v4, batch 256), measured on this machine.

    python benchmarks/fig10_update_time.py [--updates 1000] [--out report/fig10]

One training step = the agent's ``update`` for one env step: a critic update every step, the
actor (and, for DDPG/TD3, the targets) every ``policy_frequency`` steps, as in training. All six
agents live in one process and are timed in interleaved blocks, so drift on a shared machine hits
them alike; each bar is the median over blocks, its whisker the spread over blocks. Writes
``fig10_update_time.csv`` and ``fig10_update_time.png`` (the CSV is also what
``python -m asymq.report ... --update-time CSV`` draws).
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import pandas as pd
import torch

from asymq.report.figures import fig_update_time
from asymq.build import resolve_device
from update_time import agent_for, random_buffer, time_updates

METHODS = {
    "DDPG": ["algo=ddpg", "loss=mse"],
    "TD3": ["algo=td3", "loss=mse"],
    "SAC-D": ["algo=sac_d", "loss=mse"],
    "SAC-S": ["algo=sac_s", "loss=mse"],
    "DDPG+SMSE": ["algo=ddpg", "loss=smse"],
    "SAC-S+SMSE": ["algo=sac_s", "loss=smse"],
}  # SMSE at Table 2's Ant temperatures (20, 5)


def measure(updates: int, blocks: int, device: torch.device) -> pd.DataFrame:
    buffer, spec = random_buffer(["env=ant"], 10_000, device)
    agents = {name: agent_for([*o, "env=ant"], spec, device) for name, o in METHODS.items()}
    for agent in agents.values():  # warm-up: allocator, kernels, Adam state
        time_updates(agent, buffer, 50, 0)
    times: dict[str, list[float]] = {name: [] for name in agents}
    per_block = updates // blocks
    for b in range(blocks):
        for name, agent in agents.items():
            times[name].append(time_updates(agent, buffer, per_block, 50 + b * per_block) * 1e3)
    return pd.DataFrame(
        [
            {
                "method": n,
                "ms": statistics.median(t),
                "ms_low": min(t),
                "ms_high": max(t),
                "blocks": blocks,
                "updates_per_block": per_block,
                "device": device.type,
                "threads": torch.get_num_threads(),
            }
            for n, t in times.items()
        ]
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--updates", type=int, default=1000, help="timed training steps per method")
    parser.add_argument("--blocks", type=int, default=10)
    parser.add_argument("--device", default="auto")
    parser.add_argument("--out", type=Path, default=Path("report/fig10"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    device = resolve_device(args.device)
    table = measure(args.updates, args.blocks, device)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "fig10_update_time.csv", index=False)
    fig_update_time(table, args.out / "fig10_update_time.png")
    ms = table.set_index("method").ms
    print(
        f"Update time per training step, Ant-v4 sizes, batch 256, {device}, 1 thread "
        f"(median of {args.blocks} blocks of {args.updates // args.blocks}):"
    )
    for r in table.itertuples():
        print(f"  {r.method:11s} {r.ms:7.3f} ms  (blocks {r.ms_low:.3f}–{r.ms_high:.3f})")
    print(
        f"  SMSE adds {ms['DDPG+SMSE'] - ms['DDPG']:+.3f} ms to DDPG ({ms['DDPG+SMSE'] / ms['DDPG']:.3f}×), "
        f"{ms['SAC-S+SMSE'] - ms['SAC-S']:+.3f} ms to SAC-S ({ms['SAC-S+SMSE'] / ms['SAC-S']:.3f}×)"
    )
    print(f"wrote {args.out}/fig10_update_time.csv and fig10_update_time.png")


if __name__ == "__main__":
    main()
