"""Does torch.compile speed up the critic step? DDPG+SMSE at Hopper-v4 sizes, eager vs compiled.

    python benchmarks/compile_critic.py [--members 1] [--precision bf16] [--mode default]

The compiled function is the critic's forward work of one update: the TD target (no grad),
Q(s, a) and the loss with its statistics; backward, Adam and the buffer stay eager, as they
would in the trainer. Both variants run on the same agent and buffer, in interleaved rounds of
``--updates`` critic steps; read the ratio. ``--mode``: torch.compile's mode (default,
max-autotune-no-cudagraphs, reduce-overhead).
"""

from __future__ import annotations

import argparse
import time

import torch

from asymq import seeding
from update_time import agent_for, random_buffer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--members", type=int, default=1)
    parser.add_argument("--precision", default="bf16")
    parser.add_argument("--mode", default="default")
    parser.add_argument("--updates", type=int, default=100)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    device = torch.device("cpu")
    buffer, spec = random_buffer(["env=hopper"], 5000, device, args.members)
    agent = agent_for(
        ["algo=ddpg", "loss=smse", "env=hopper", f"precision={args.precision}"], spec, device, args.members
    )
    gens = seeding.generators(list(range(args.members)), "replay", device)
    sample = lambda: buffer.sample(256, gens, agent.gamma)

    def critic_loss(batch):
        with torch.no_grad():
            y = agent.td_target(batch)
        q = agent.q_values(batch)
        return agent.loss(y - q)[0]

    def critic_step(fn) -> None:
        loss = fn(sample())
        agent.optims["critic"].zero_grad(set_to_none=True)
        loss.sum().backward()
        agent.optims["critic"].step()

    compiled = torch.compile(critic_loss, mode=None if args.mode == "default" else args.mode, dynamic=False)
    t0 = time.perf_counter()
    critic_step(compiled)
    print(
        f"critic step, DDPG+SMSE, Hopper-v4 sizes, E={args.members}, {args.precision}, cpu, 1 thread; "
        f"torch.compile mode={args.mode} (compiled in {time.perf_counter() - t0:.0f} s)"
    )
    for r in range(args.rounds):
        ms = {}
        for name, fn in (("eager", critic_loss), ("compiled", compiled)):
            for _ in range(10):
                critic_step(fn)
            t = time.perf_counter()
            for _ in range(args.updates):
                critic_step(fn)
            ms[name] = (time.perf_counter() - t) / args.updates * 1e3
        print(
            f"  round {r + 1}: eager {ms['eager']:.2f} ms, compiled {ms['compiled']:.2f} ms "
            f"(compiled / eager = {ms['compiled'] / ms['eager']:.2f})"
        )


if __name__ == "__main__":
    main()
