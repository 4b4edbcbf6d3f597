"""Where one training step's time goes: the real trainer, DDPG+SMSE on Hopper-v4 by default.

    python benchmarks/profile_step.py [--members 1] [--precision fp32] [--steps 1500] [--warmup 1000]
                                      [overrides ...]
    PYTHONPATH=<checkout of an older commit> python benchmarks/profile_step.py   # the same, "before"

Part 1 times every phase of the trained steps with ``time.perf_counter`` wrappers around the
trainer's and the agent's own methods (exclusive times: a phase's children are subtracted), per
env step, after the first fifth of the trained steps:

  act      the exploring policy call and its noise       env      the vector env's step
  buffer   storing the transition (add) and sampling     target   the TD target (no grad)
  critic   critic forward, loss, backward (not Adam)     actor    actor forward/backward (not Adam)
  adam     every optimizer step                          polyak   the target networks' update
  log      metric accumulation, train.csv, evaluation    loop     the rest of the loop (Python glue)

Part 2 runs ``agent.update`` alone under ``torch.profiler`` and splits its time into matrix
products (mm/bmm/baddbmm/convolutions, forward and backward), the other ATen ops (elementwise,
reductions, indexing, casts, Adam's kernels) and what is outside any ATen op: Python and the
autograd engine's glue — the per-op dispatch cost that a lean hot path cuts. (The profiler's own
per-op cost inflates that wall time; read the shares.)

Part 3 (``--floors``, alone) times the big pieces in isolation: the hidden layers' matrix
products in fp32 and bf16 and one elementwise pass over an activation, the floors of part 1.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import torch

from asymq.machine import native_bf16


class PhaseTimer:
    """Exclusive wall time per phase label (nested phases subtract from their parent)."""

    def __init__(self) -> None:
        self.total: dict[str, float] = defaultdict(float)
        self.stack: list[list[float]] = []
        self.on = False

    def wrap(self, label: str, fn):
        def timed(*args, **kwargs):
            if not self.on:
                return fn(*args, **kwargs)
            self.stack.append([0.0])
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                dt = time.perf_counter() - t0
                children = self.stack.pop()[0]
                self.total[label] += dt - children
                if self.stack:
                    self.stack[-1][0] += dt

        return timed


def build(overrides: list[str], members: int, tmp: Path):
    from omegaconf import OmegaConf

    from asymq.config import compose
    from asymq.build import build_loss, make_agent, make_buffer, member_info, resolve_device

    try:
        from asymq.build import set_numerics
    except ImportError:  # asymq before precision=: threads only (PYTHONPATH=<old checkout> for a "before")

        def set_numerics(cfg, device):
            torch.set_num_threads(int(cfg.threads))

    from asymq import envs
    from asymq.recorder import Recorder
    from asymq.trainer import Trainer

    cfgs = [compose([*overrides, f"seed={e + 1}"]) for e in range(members)]
    cfg = cfgs[0]
    device = resolve_device(cfg.device)
    set_numerics(cfg, device)
    spec = envs.spec_of(cfg.env)
    seeds = [int(c.seed) for c in cfgs]
    agent = make_agent(cfg, spec, build_loss([c.loss for c in cfgs]), seeds, device)
    buffer = make_buffer(cfg, spec, members, device)
    dirs = [tmp / f"m{e}" for e in range(members)]
    for d in dirs:
        d.mkdir(parents=True)
    recorders = [
        Recorder(
            d,
            member_info(c, device, members),
            agent.extra_metrics,
            0,
            {"mode": "disabled"},
            "",
            OmegaConf.to_container(c, resolve=True),
        )
        for c, d in zip(cfgs, dirs)
    ]
    return Trainer(cfg, agent, buffer, recorders, dirs, seeds)


class Timed:
    """A trainer component whose calls are timed (everything else passes through)."""

    def __init__(self, component, timed_call) -> None:
        self.component, self.timed_call = component, timed_call

    def __call__(self, step: int) -> None:
        self.timed_call(step)

    def __getattr__(self, name: str):
        return getattr(self.component, name)


def phase_breakdown(trainer, steps: int, warmup: int) -> dict[str, float]:
    timer, agent, t = PhaseTimer(), trainer.agent, trainer
    start_at = warmup + steps // 5
    collect = t._collect

    def collect_switch(step, *rest):  # phases are timed from start_at on
        timer.on = step >= start_at
        return collect(step, *rest)

    t._collect = collect_switch
    t.envs.step = timer.wrap("env", t.envs.step)
    t.buffer.add = timer.wrap("buffer", t.buffer.add)
    t.buffer.sample = timer.wrap("buffer", t.buffer.sample)
    agent.act = timer.wrap("act", agent.act)
    agent.random_action = timer.wrap("act", agent.random_action)
    agent.td_target = timer.wrap("target", agent.td_target)
    agent.critic_step = timer.wrap("critic", agent.critic_step)
    agent.actor_step = timer.wrap("actor", agent.actor_step)
    agent.update_targets = timer.wrap("polyak", agent.update_targets)
    for opt in agent.optims.values():
        opt.step = timer.wrap("adam", opt.step)
    if hasattr(t, "components"):  # logging, evaluation, progress, checkpoints (asymq/components.py)
        t.components = [Timed(c, timer.wrap("log", c.__call__)) for c in t.components]
    else:  # an older checkout (a "before")
        for name in ("_log_train", "_evaluate"):
            setattr(t, name, timer.wrap("log", getattr(t, name)))
    t0 = [0.0]
    updates_due_of = t._updates_due

    def updates_due():  # the wall clock starts at the first timed step
        if timer.on and not t0[0]:
            t0[0] = time.perf_counter()
        return updates_due_of()

    t._updates_due = updates_due
    t.run()
    timer.on = False
    wall = time.perf_counter() - t0[0]
    n = t.total_steps - start_at
    out = {k: v / n * 1e3 for k, v in timer.total.items()}
    out["loop"] = wall / n * 1e3 - sum(v for k, v in out.items() if k != "loop")
    out["total"] = wall / n * 1e3
    return out


def update_profile(trainer, iters: int) -> dict[str, float]:
    """agent.update alone under torch.profiler: ms per update in matmuls, other ATen ops, outside."""
    from torch.profiler import ProfilerActivity, profile

    agent, buf = trainer.agent, trainer.buffer
    sample = lambda: buf.sample(trainer.batch_size, trainer.replay_gens, agent.gamma, agent.n_step)
    for i in range(20):
        agent.update(sample, 2 * i, 1)
    t0 = time.perf_counter()
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for i in range(iters):
            agent.update(sample, 2 * i, 1)  # even steps: critic + actor + Polyak, as every other step
    wall = (time.perf_counter() - t0) / iters * 1e3
    matmul = other = 0.0
    for evt in prof.key_averages():
        ms = evt.self_cpu_time_total / 1e3 / iters
        if any(k in evt.key for k in ("mm", "bmm", "baddbmm", "addmm", "convolution", "conv2d", "mkldnn")):
            matmul += ms
        elif evt.key.startswith("aten::") or evt.key.startswith("Optimizer"):
            other += ms
    return {
        "update (profiled wall)": wall,
        "matrix products": matmul,
        "other ATen ops": other,
        "outside ATen (Python, autograd glue, profiler)": max(wall - matmul - other, 0.0),
    }


def floors(members: int) -> None:
    """Part 3: what the big pieces cost alone at these sizes (E members, batch 256, 256 units): the
    256×256 by 256×256 products of the hidden layers in fp32 and bf16 (torch's bf16 kernel, and
    nets.BF16_AS_FP32's fp32 product of bf16 operands), and one elementwise pass
    (ReLU, a dtype cast) over an [E, 256, 256] activation."""

    def us(fn, n: int = 200) -> float:
        for _ in range(20):
            fn()
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        return (time.perf_counter() - t0) / n * 1e6

    x, w = torch.randn(members, 256, 256), torch.randn(members, 256, 256)
    xb, wb = x.bfloat16(), w.bfloat16()
    print(f"Floors at E={members} (µs per call, one thread):")
    print(
        f"  hidden-layer product [E,256,256] @ [E,256,256]: fp32 {us(lambda: torch.bmm(x, w)):.0f}, "
        f"bf16 {us(lambda: torch.bmm(xb, wb), n=200 if native_bf16() is not False else 5):.0f}, "
        f"bf16 operands as fp32 with the result rounded to bf16 (what a bf16 layer does on a CPU without "
        f"bf16 instructions) {us(lambda: torch.bmm(xb.float(), wb.float()).bfloat16()):.0f}"
    )
    print(
        f"  one pass over an [E,256,256] activation: ReLU fp32 {us(lambda: torch.relu(x)):.0f}, "
        f"ReLU bf16 {us(lambda: torch.relu(xb)):.0f}, cast fp32→bf16 {us(lambda: x.bfloat16()):.0f}, "
        f"bf16→fp32 {us(lambda: xb.float()):.0f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--members", type=int, default=1)
    parser.add_argument("--precision", default="fp32")
    parser.add_argument("--steps", type=int, default=1500, help="trained env steps")
    parser.add_argument("--warmup", type=int, default=1000, help="random steps before training")
    parser.add_argument("--iters", type=int, default=200, help="updates under torch.profiler")
    parser.add_argument("--floors", action="store_true", help="only part 3: matmul and elementwise costs alone")
    parser.add_argument(
        "--flush-denormal",
        action="store_true",
        help="flush denormals first (what asymq's runs now do; for profiling an older checkout)",
    )
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    if args.flush_denormal:
        torch.set_flush_denormal(True)
    if args.floors:
        torch.set_num_threads(1)
        torch.set_flush_denormal(True)  # as asymq's runs do (asymq.build.set_numerics)
        floors(args.members)
        return
    sys.path.insert(0, str(Path(__file__).parent))
    groups = {o.split("=")[0] for o in args.overrides}
    defaults = [f"{g}={v}" for g, v in (("algo", "ddpg"), ("loss", "smse"), ("env", "hopper")) if g not in groups]
    overrides = [
        *defaults,
        *([f"precision={args.precision}"] if args.precision != "fp32" else []),
        "device=cpu",
        "threads=1",
        f"total_steps={args.warmup + args.steps}",
        f"algo.learning_starts={args.warmup}",
        f"eval_every={args.warmup + args.steps}",
        "eval_episodes=1",
        "checkpoint_every=100000000",
        *args.overrides,
    ]
    with tempfile.TemporaryDirectory() as tmp:
        trainer = build(overrides, args.members, Path(tmp))
        phases = phase_breakdown(trainer, args.steps, args.warmup)
        prof = update_profile(trainer, args.iters)  # on the buffer the run filled
    precision = next((o.split("=", 1)[1] for o in reversed(overrides) if o.startswith("precision=")), "fp32")
    print(
        f"One training step, {' '.join([*defaults, *args.overrides])}, E={args.members}, "
        f"{precision}, cpu, 1 thread ({args.steps} trained steps after {args.warmup} random)"
    )
    print(f"  {'phase':48s} {'ms/env step':>11s} {'share':>6s}")
    for k in ("env", "act", "buffer", "target", "critic", "actor", "adam", "polyak", "log", "loop"):
        v = phases.get(k, 0.0)
        print(f"  {k:48s} {v:11.3f} {v / phases['total']:6.1%}")
    print(
        f"  {'total':48s} {phases['total']:11.3f}   ({1e3 / phases['total']:.0f} env steps/s, "
        f"{args.members * 1e3 / phases['total']:.0f} member-steps/s)"
    )
    print(f"agent.update alone (critic + actor + Polyak), torch.profiler, mean of {args.iters}:")
    for k, v in prof.items():
        print(f"  {k:48s} {v:11.3f} ms")


if __name__ == "__main__":
    main()
