"""What the training loop runs besides collecting and updating: logging, progress, evaluation, the
bias measurement, checkpoints and FLOP counting.

Each component after a step answers ``due(step)`` from a named schedule (asymq/schedule.py) and,
when due, does its job in ``__call__(step)``. One with state to carry over a resume gives it per
member (``state_dict(e)`` / ``load_state_dict(e, state)``), saved in the member's checkpoint
under the component's ``name``.
"""

from __future__ import annotations

import logging
import math
import os
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import torch
from omegaconf import DictConfig
from torch.utils.flop_counter import FlopCounterMode
from tqdm import tqdm

from asymq.agents.base import Agent
from asymq.bias import BiasMeter
from asymq.buffer import Batch
from asymq.evaluation import Evaluator
from asymq.recorder import Recorder
from asymq.schedule import AtSteps, EverySteps

log = logging.getLogger("asymq")
CURRENT_VALUE = ("T", "alpha")  # logged as their value at the end of the interval; the rest as means
IN_SWEEP = "ASYMQ_IN_SWEEP"  # set by the packed launcher: its jobs' log lines name their run dir
WARM_UP_BAR = "{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}, {rate_fmt}, ETA after warm-up{postfix}]"


@dataclass
class Population:
    """The members being trained, as the components see them: one agent over E members, and
    each member's recorder, run dir and seed, and whether it is still training."""

    agent: Agent
    recorders: list[Recorder]
    run_dirs: list[Path]
    seeds: list[int]
    alive: np.ndarray  # [E] bool; a member whose critic diverged stops, its mates go on

    def living(self) -> list[int]:
        return list(np.flatnonzero(self.alive))

    def stop_diverged(self) -> None:
        """Stop members whose critic loss stopped being finite (checked before anything is logged)."""
        bad = self.agent.first_bad_step.cpu().numpy()
        for e in np.flatnonzero(self.alive & (bad >= 0)):
            self.alive[e] = False
            self.recorders[e].finish(
                "failed",
                f"critic loss became NaN or infinite at step {bad[e] + 1}; "
                f"lower loss.T's magnitude, tighten loss.clip or lower algo.lr",
            )


class Clock:
    """Training seconds: the wall clock less the time of work that is not training (the bias
    measurement), so that train.csv's steps/s measures training alone."""

    def __init__(self) -> None:
        self.excluded = 0.0

    def now(self) -> float:
        return time.time() - self.excluded

    @contextmanager
    def paused(self) -> Iterator[None]:
        t0 = time.time()
        try:
            yield
        finally:
            self.excluded += time.time() - t0


class Component:
    """The interface (see the module docstring); ``schedule(step)`` says when it is due."""

    name = ""  # its key in a member's checkpoint (only a component with state needs one)

    def __init__(self, schedule: Callable[[int], bool]) -> None:
        self.schedule = schedule

    def due(self, step: int) -> bool:
        return self.schedule(step)

    def __call__(self, step: int) -> None:
        raise NotImplementedError

    def state_dict(self, e: int) -> dict:
        return {}

    def load_state_dict(self, e: int, state: dict) -> None:
        pass

    def close(self) -> None:
        pass


class Interval:
    """What one train.csv row summarises since ``step``: the episodes that ended and the update
    metrics, summed on the device (no host sync per update). ``started`` is the clock time it
    began (a resumed interval's is set back by its training seconds before the stop)."""

    def __init__(self, members: int, step: int, started: float) -> None:
        self.step, self.started = step, started
        self.episodes: list[list[tuple[float, int]]] = [[] for _ in range(members)]
        self.sums: dict[str, torch.Tensor] = {}
        self.counts: dict[str, int] = {}

    def add_metrics(self, metrics: dict[str, torch.Tensor]) -> None:
        summed = [k for k in metrics if k in self.sums and k not in CURRENT_VALUE]
        if summed:  # one op for all running sums
            torch._foreach_add_([self.sums[k] for k in summed], [metrics[k] for k in summed])
        for k, v in metrics.items():
            if k in summed:
                self.counts[k] += 1
            else:
                self.sums[k], self.counts[k] = v.clone(), 1

    def means(self) -> dict[str, np.ndarray]:
        return {k: (v / self.counts[k]).cpu().numpy() for k, v in self.sums.items()}

    def member_state(self, e: int, now: float) -> dict:
        """Member e's share, for its checkpoint: the start, the training seconds so far, its
        episodes, its metric sums and the counts."""
        return {
            "step": self.step,
            "seconds": now - self.started,
            "episodes": [list(x) for x in self.episodes[e]],
            "sums": {k: v[e].to("cpu", copy=True) for k, v in self.sums.items()},
            "counts": dict(self.counts),
        }

    @classmethod
    def resumed(cls, states: list[dict], now: float, device: torch.device) -> Interval:
        """The interval whose member states (one per member) the checkpoints hold, timed on from ``now``."""
        first = states[0]
        interval = cls(len(states), first["step"], now - first["seconds"])
        interval.episodes = [[(float(r), int(n)) for r, n in s["episodes"]] for s in states]
        interval.sums = {k: torch.stack([s["sums"][k] for s in states]).to(device) for k in first["sums"]}
        interval.counts = dict(first["counts"])
        return interval


class TrainLog(Component):
    """A train.csv row per member every ``log_every`` steps: the episodes that ended, the means of
    the update metrics (T and α as their current value) and the training steps/s. The open
    interval goes into the checkpoint, so that the first row after a resume is as whole as an
    uninterrupted run's: its episodes and metrics since the last row, before the stop and after."""

    name = "train_log"

    def __init__(self, pop: Population, every: EverySteps, step: int, clock: Clock) -> None:
        super().__init__(every)
        self.pop, self.clock = pop, clock
        self.loaded: dict[int, dict] = {}  # each member's checkpointed interval, until the loop starts
        self.start(step)

    def start(self, step: int) -> None:
        """Begin an interval at ``step`` (the loop calls it when it starts, after a resume's loading).
        On a resume, go on with the interval the checkpoints hold instead, where every member's holds
        the same one (older checkpoints hold none: the first row then covers the steps since the resume)."""
        states, self.loaded = [self.loaded.get(e) for e in range(len(self.pop.seeds))], {}
        if all(states) and all(s["step"] == states[0]["step"] and s["counts"] == states[0]["counts"] for s in states):
            self.interval = Interval.resumed(states, self.clock.now(), self.pop.agent.device)
        else:
            self.interval = Interval(len(self.pop.seeds), step, self.clock.now())

    def state_dict(self, e: int) -> dict:
        return self.interval.member_state(e, self.clock.now())

    def load_state_dict(self, e: int, state: dict) -> None:
        self.loaded[e] = state

    def add_episode(self, e: int, episode_return: float, length: int) -> None:
        self.interval.episodes[e].append((episode_return, length))

    def add_metrics(self, metrics: dict[str, torch.Tensor]) -> None:
        self.interval.add_metrics(metrics)

    def __call__(self, step: int) -> None:
        self.pop.stop_diverged()
        interval, means = self.interval, self.interval.means()
        sps = (step - interval.step) / max(self.clock.now() - interval.started, 1e-9)
        for e in self.pop.living():
            recorder = self.pop.recorders[e]
            eps = np.array(interval.episodes[e], dtype=float).reshape(-1, 2)
            row = {
                "step": step,
                "episodes": len(eps),
                "episode_return": float(eps[:, 0].mean()) if len(eps) else math.nan,
                "episode_length": float(eps[:, 1].mean()) if len(eps) else math.nan,
                "sps": float(sps),
                "time": recorder.elapsed(),
            }
            for col in recorder.train.columns:
                if col not in row:
                    row[col] = float(means[col][e]) if col in means else math.nan
            recorder.log_train(row)
        self.start(step)


class Evaluation(Component):
    """``eval_episodes`` greedy episodes per member every ``eval_every`` steps into eval.csv, and
    every ``eval_video_every``-th evaluation a video of episode 0."""

    def __init__(self, pop: Population, every: EverySteps, cfg: DictConfig) -> None:
        super().__init__(every)
        self.pop, self.env_cfg = pop, cfg.env
        self.evaluator = Evaluator(cfg.env, pop.seeds, int(cfg.eval_episodes))
        self.video_every = int(cfg.eval_video_every)
        self.last: tuple[int, float] | None = None  # (step, mean return over the living members)

    def __call__(self, step: int) -> None:
        self.pop.stop_diverged()
        members = self.pop.living()
        if not members:  # every member diverged: nothing to evaluate, the loop ends
            return
        returns, lengths = self.evaluator(self.pop.agent, members)
        for e in members:
            r, recorder = returns[e], self.pop.recorders[e]
            recorder.log_eval(
                {
                    "step": step,
                    "return_mean": float(r.mean()),
                    "return_std": float(r.std()),
                    "return_min": float(r.min()),
                    "return_max": float(r.max()),
                    "length_mean": float(lengths[e].mean()),
                    "time": recorder.elapsed(),
                }
            )
        if self.video_every and (step // self.schedule.every) % self.video_every == 0:
            from asymq.video import record_episode  # imports the video writers only when asked for

            for e in members:
                path = self.pop.run_dirs[e] / "videos" / f"eval_{step}.mp4"
                record_episode(self.pop.agent, self.env_cfg, path, self.pop.seeds[e], member=e)
                self.pop.recorders[e].log_video(path, step)
        self.last = (step, float(np.nanmean(returns[members])))

    def close(self) -> None:
        self.evaluator.close()


class Progress(Component):
    """The tqdm bar on a terminal; without one (SLURM logs, CI) a line per evaluation with the
    steps/s and an ETA timed on learning steps only (random warm-up steps say nothing of it)."""

    def __init__(self, step: int, total: int, learning_starts: int, evaluation: Evaluation) -> None:
        super().__init__(lambda step: True)
        self.total, self.learning_starts, self.evaluation = total, learning_starts, evaluation
        self.shown, self.warming = step, step < learning_starts
        self.bar: tqdm | None = None  # shown from the first step on
        dirs = evaluation.pop.run_dirs  # which job a line belongs to, where packs and sweeps log side by side
        self.name_of_job = (
            ""
            if len(dirs) == 1 and not os.environ.get(IN_SWEEP)
            else f"[{dirs[0].name}{f' +{len(dirs) - 1}' if len(dirs) > 1 else ''}] "
        )

    def __call__(self, step: int) -> None:
        if self.bar is None:
            self.since = self.learning_since = (time.time(), self.shown)  # the steps/s and the ETA count from here
            # smoothing=0: tqdm's rate is (n − initial) / elapsed, so that restarting it when warm-up ends
            # times the learning steps only (an average with warm-up in it promises hours too few)
            self.bar = tqdm(
                total=self.total,
                initial=self.shown,
                unit="step",
                disable=not sys.stderr.isatty(),
                mininterval=1.0,
                smoothing=0,
                bar_format=WARM_UP_BAR if self.warming else None,
            )
        self.bar.update(step - self.shown)
        self.shown = step
        if self.warming and step >= self.learning_starts:
            self.warming, self.learning_since, self.bar.bar_format = False, (time.time(), step), None
            self.bar.initial, self.bar.start_t = step, time.time()
        if self.evaluation.last is None or self.evaluation.last[0] != step:
            return
        ret = self.evaluation.last[1]
        self.bar.set_postfix(eval_return=f"{ret:.1f}")
        if self.bar.disable:
            rate = (step - self.since[1]) / max(time.time() - self.since[0], 1e-9)
            learned = (step - self.learning_since[1]) / max(time.time() - self.learning_since[0], 1e-9)
            eta = (
                "ETA after warm-up"
                if self.warming or self.learning_since[1] == step
                else f"ETA {(self.total - step) / max(learned, 1e-9) / 60:.0f} min"
            )
            log.info(
                "%sstep %d/%d  %.0f steps/s  %s  eval return %.1f", self.name_of_job, step, self.total, rate, eta, ret
            )
            self.since = (time.time(), step)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class BiasMeasurement(Component):
    """Estimation bias (asymq/bias.py) at ``bias.points`` evenly spaced steps into bias.csv; its
    time is not training time. With ``bias.source=replay`` it keeps a reservoir of the training
    transitions, fed by the loop and carried in the checkpoint."""

    name = "bias"

    def __init__(self, pop: Population, cfg: DictConfig, stride: int, clock: Clock) -> None:
        self.meter = BiasMeter(cfg, pop.seeds)
        super().__init__(AtSteps(self.meter.steps, stride))
        self.pop, self.clock = pop, clock
        self.reservoir = self.meter.reservoir  # None unless bias.source=replay on a restorable env

    def __call__(self, step: int) -> None:
        with self.clock.paused():
            self.pop.stop_diverged()
            rows = self.meter.measure(self.pop.agent, self.schedule.point(step))
            for e in self.pop.living():
                self.pop.recorders[e].log("bias", {"step": step, **rows[e], "time": self.pop.recorders[e].elapsed()})

    def state_dict(self, e: int) -> dict:
        return self.reservoir.member_state(e) if self.reservoir is not None else {}

    def load_state_dict(self, e: int, state: dict) -> None:
        if self.reservoir is not None:
            self.reservoir.load_member_state(e, state)

    def close(self) -> None:
        self.meter.close()


class Checkpoints(Component):
    """A checkpoint every ``checkpoint_every`` steps (none at the last step: the run then writes
    model.pt and deletes its checkpoint)."""

    def __init__(self, every: EverySteps, save: Callable[[], None]) -> None:
        super().__init__(every)
        self.save = save

    def __call__(self, step: int) -> None:
        self.save()


class FlopCount:
    """FLOPs of one env step's training, counted once by PyTorch's FLOP counter (matmuls) on the
    first step that updates the critic and, where there is one, the policy; recorded in every
    member's summary.json beside the paper's Table 5 estimate. On that step it runs
    ``agent.update`` with a counter around each of its parts."""

    def __init__(self, pop: Population, batch_size: int, utd: float) -> None:
        self.pop, self.batch_size, self.utd = pop, batch_size, utd
        self.recorded = "flops_per_env_step" in pop.recorders[0].summary  # kept across resumes

    def due(self, step: int, n_updates: int) -> bool:
        agent = self.pop.agent
        return not self.recorded and n_updates > 0 and (agent.policy_due(step) or not agent.has_actor)

    def update(self, sample: Callable[[], Batch], step: int, n_updates: int) -> dict[str, torch.Tensor]:
        counters = {"critic": FlopCounterMode(display=False), "policy": FlopCounterMode(display=False)}
        metrics = self.pop.agent.update(sample, step, n_updates, around=counters.__getitem__)
        self._record(counters["critic"].get_total_flops(), counters["policy"].get_total_flops(), n_updates)
        return metrics

    def _record(self, critic_total: int, policy_total: int, n_updates: int) -> None:
        """Per member and env step, counted and as Table 5 estimates them: G·(2·Fwd·M + N·(Fwd +
        2·Bwd)) with Bwd ≈ 3·Fwd, Fwd one critic's forward pass."""
        agent, E = self.pop.agent, len(self.pop.seeds)
        fwd = agent.critic_forward_flops(self.batch_size)
        G, M, N = float(self.utd), agent.target_critics(), agent.num_critics
        critic = critic_total / E / n_updates * G
        policy = policy_total / E / agent.policy_frequency
        info = {
            "counted_critic": critic,
            "counted_policy": policy,
            "counted_total": critic + policy,
            "counted_by": "torch.utils.flop_counter (matmuls), averaged per env step",
            "paper_estimate": G * (2 * fwd * M + N * (fwd + 2 * 3 * fwd)),
            "fwd": fwd,
            "G": G,
            "M": M,
            "N": N,
        }
        for recorder in self.pop.recorders:
            recorder.summary["flops_per_env_step"] = info
        self.recorded = True
