"""The one training loop: warm-up → act → step → store → update ×UTD → log / evaluate / checkpoint.

The loop runs a population of E members in lockstep (E = 1 for a plain run); each member has
its own env, buffer rows, random streams and run directory. Step t follows CleanRL's
``global_step``: random actions while t < learning_starts, updates while t > learning_starts,
the policy when t % policy_frequency == 0. CSV rows are labelled with the number of env
transitions done (t + 1).
"""
from __future__ import annotations

import logging
import math
import sys
import time
from fractions import Fraction
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig
from tqdm import tqdm

from asymq import checkpoint, envs, seeding
from asymq.agents.base import Agent
from asymq.buffer import ReplayBuffer
from asymq.evaluation import Evaluator
from asymq.recorder import Recorder

log = logging.getLogger("asymq")
CHECKPOINT_VERSION = 1
CURRENT_VALUE = ("T", "alpha")  # logged as their value at the end of the interval; the rest as means


class Trainer:
    def __init__(self, cfg: DictConfig, agent: Agent, buffer: ReplayBuffer, recorders: list[Recorder],
                 run_dirs: list[Path], seeds: list[int]) -> None:
        self.cfg, self.agent, self.buffer, self.recorders = cfg, agent, buffer, recorders
        self.run_dirs, self.seeds, self.E = run_dirs, seeds, len(seeds)
        self.total_steps, self.learning_starts = int(cfg.total_steps), int(cfg.algo.learning_starts)
        self.batch_size, self.utd = int(cfg.algo.batch_size), Fraction(str(cfg.algo.utd))
        self.replay_gens = seeding.generators(seeds, "replay", agent.device)
        self.alive = np.ones(self.E, bool)
        self.step, self.credit = 0, Fraction(0)
        self.evaluator = Evaluator(cfg.env, seeds, int(cfg.eval_episodes))
        self.envs, obs = envs.make_vector(cfg.env, [seeding.derive(s, "env") for s in seeds])
        self.obs = obs
        buffer.start(obs)

    # --- checkpoints -------------------------------------------------------------------------
    def save_checkpoint(self) -> None:
        state = {"version": CHECKPOINT_VERSION, "step": self.step,
                 "credit": (self.credit.numerator, self.credit.denominator),
                 "agent": self.agent.checkpoint_state(), "replay_gens": seeding.get_states(self.replay_gens)}
        for e in np.flatnonzero(self.alive):
            member = checkpoint.member_slice(state, e)
            member["buffer"] = self.buffer.member_state(e)
            checkpoint.save(self.run_dirs[e] / checkpoint.FILE, member)
            self.recorders[e].checkpointed(self.step)

    def load_checkpoints(self, states: list[dict]) -> None:
        """Resume from the members' checkpoints (all at the same step)."""
        state = checkpoint.stack_members(states)
        self.step, self.credit = int(state["step"]), Fraction(*state["credit"])
        self.agent.load_checkpoint_state(state["agent"])
        seeding.set_states(self.replay_gens, state["replay_gens"])
        for e, member in enumerate(states):
            self.buffer.load_member_state(e, member["buffer"])
        # The interrupted episodes cannot be continued (the simulator state is not saved): start
        # new ones, seeded from the resume step, and leave the old rows' transitions as they are.
        obs, _ = self.envs.reset(seed=[seeding.derive(s, "resume", self.step) for s in self.seeds])
        self.obs = obs
        self.buffer.start(obs)

    # --- the loop ----------------------------------------------------------------------------
    def run(self) -> list[float | None]:
        agent, buffer, cfg = self.agent, self.buffer, self.cfg
        sample = lambda: buffer.sample(self.batch_size, self.replay_gens)  # noqa: E731
        log_every, eval_every, ckpt_every = int(cfg.log_every), int(cfg.eval_every), int(cfg.checkpoint_every)
        episodes: list[list[tuple[float, int]]] = [[] for _ in range(self.E)]
        sums: dict[str, torch.Tensor] = {}
        counts: dict[str, int] = {}
        last_eval = math.nan
        interval_start, interval_step = time.time(), self.step
        started, first_step = interval_start, self.step
        bar = tqdm(total=self.total_steps, initial=self.step, unit="step",
                   disable=not sys.stderr.isatty(), mininterval=1.0)
        try:
            while self.step < self.total_steps and self.alive.any():
                t = self.step
                obs = torch.as_tensor(self.obs, dtype=torch.float32, device=agent.device)[:, None]
                action = agent.random_action(1) if t < self.learning_starts else agent.act(obs, explore=True)
                action = np.nan_to_num(action[:, 0].cpu().numpy())
                next_obs, reward, terminated, truncated, info = self.envs.step(action)
                done = terminated | truncated
                buffer.add(action, reward, terminated, envs.final_obs(next_obs, done, info), done, next_obs)
                self.obs = next_obs
                for e, ret, length in envs.episode_stats(info):
                    episodes[e].append((ret, length))
                if t > self.learning_starts:
                    self.credit += self.utd
                    n = math.floor(self.credit)
                    self.credit -= n
                    for k, v in agent.update(sample, t, n).items():
                        last = k in CURRENT_VALUE or k not in sums
                        sums[k] = v.clone() if last else sums[k] + v
                        counts[k] = 1 if k in CURRENT_VALUE else counts.get(k, 0) + 1
                self.step = t + 1
                bar.update(1)
                if self.step % log_every == 0 or self.step == self.total_steps:
                    sps = (self.step - interval_step) / max(time.time() - interval_start, 1e-9)
                    self._log_train(episodes, sums, counts, sps)
                    episodes, sums, counts = [[] for _ in range(self.E)], {}, {}
                    interval_start, interval_step = time.time(), self.step
                    self._check_finite()
                if self.step % eval_every == 0 or self.step == self.total_steps:
                    self._check_finite()
                    last_eval = self._evaluate()
                    bar.set_postfix(eval_return=f"{last_eval:.1f}")
                    if bar.disable:  # no terminal (SLURM logs, CI): one line per evaluation instead
                        rate = (self.step - first_step) / max(time.time() - started, 1e-9)
                        log.info("step %d/%d  %.0f steps/s  ETA %.0f min  eval return %.1f", self.step,
                                 self.total_steps, rate, (self.total_steps - self.step) / rate / 60, last_eval)
                if self.step % ckpt_every == 0 and self.step < self.total_steps:
                    self.save_checkpoint()
        except BaseException as err:
            for e in np.flatnonzero(self.alive):
                self.recorders[e].finish("failed", f"{type(err).__name__} at step {self.step}: {err}")
            raise
        finally:
            bar.close()
            self.envs.close()
            self.evaluator.close()
        return self._finish()

    def _log_train(self, episodes: list, sums: dict, counts: dict, sps: float) -> None:
        means = {k: (v / counts[k]).cpu().numpy() for k, v in sums.items()}
        for e in np.flatnonzero(self.alive):
            eps = np.array(episodes[e], dtype=float).reshape(-1, 2)
            row = {"step": self.step, "episodes": len(eps),
                   "episode_return": float(eps[:, 0].mean()) if len(eps) else math.nan,
                   "episode_length": float(eps[:, 1].mean()) if len(eps) else math.nan,
                   "sps": float(sps), "time": self.recorders[e].elapsed()}
            for col in self.recorders[e].train.columns:
                if col not in row:
                    row[col] = float(means[col][e]) if col in means else math.nan
            self.recorders[e].log_train(row)

    def _evaluate(self) -> float:
        members = list(np.flatnonzero(self.alive))
        returns, lengths = self.evaluator(self.agent, members)
        for e in members:
            r = returns[e]
            self.recorders[e].log_eval({
                "step": self.step, "return_mean": float(r.mean()), "return_std": float(r.std()),
                "return_min": float(r.min()), "return_max": float(r.max()),
                "length_mean": float(lengths[e].mean()), "time": self.recorders[e].elapsed()})
        return float(np.nanmean(returns[members]))

    def _check_finite(self) -> None:
        """Stop members whose critic loss stopped being finite; their mates go on."""
        bad = self.agent.first_bad_step.cpu().numpy()
        for e in np.flatnonzero(self.alive & (bad >= 0)):
            self.alive[e] = False
            self.recorders[e].finish("failed", f"critic loss became NaN or infinite at step {bad[e] + 1}; "
                                               f"lower loss.T's magnitude, tighten loss.clip or lower algo.lr")

    def _finish(self) -> list[float | None]:
        model = self.agent.state_dict()
        results: list[float | None] = []
        for e, rec in enumerate(self.recorders):
            if not self.alive[e]:
                results.append(None)
                continue
            torch.save(checkpoint.member_slice(model, e), self.run_dirs[e] / "model.pt")
            (self.run_dirs[e] / checkpoint.FILE).unlink(missing_ok=True)
            rec.finish("finished")
            results.append(rec.summary["final_eval_return"])
        return results
