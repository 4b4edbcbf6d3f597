"""The one training loop: collect (act → step → store) → update ×UTD → components (log, evaluate,
show progress, measure bias, checkpoint; asymq/components.py), each on its own schedule.

The loop runs a population of E members in lockstep (E = 1 for a plain run); each member has
its own N envs (``env.num_envs``), buffer streams, random streams and run directory. Step t
counts env transitions per member, summed over its envs, and follows CleanRL's ``global_step``:
random actions while t < learning_starts, updates while t > learning_starts (``algo.utd`` per
env step, fractions accumulated exactly), the policy when t % policy_frequency == 0. CSV rows
are labelled with the transitions done after the step.
"""

from __future__ import annotations

import logging
import math
import signal
import threading
from fractions import Fraction
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from asymq import checkpoint, envs, seeding
from asymq.agents.base import Agent, as_input, env_actions
from asymq.buffer import Batch, ReplayBuffer
from asymq.components import (
    BiasMeasurement,
    Checkpoints,
    Clock,
    Component,
    Evaluation,
    FlopCount,
    Population,
    Progress,
    TrainLog,
)
from asymq.recorder import Recorder
from asymq.schedule import EverySteps
from asymq.tree import member_slice, stack_members

log = logging.getLogger("asymq")


class StopSignals:
    """Turns SIGTERM (SLURM preemption and requeue, kill), SIGUSR2 (submitit's timeout warning)
    and SIGINT into a flag the loop checks between steps. ``forward`` then hands the signal to the
    handler that was there before (submitit requeues on SIGUSR2)."""

    SIGNALS = (signal.SIGTERM, signal.SIGUSR2, signal.SIGINT)

    def __init__(self) -> None:
        self.received: int | None = None
        self.previous: dict[int, object] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self.previous[sig] = signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: object) -> None:
        self.received = signum

    def restore(self) -> None:
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
        self.previous = {}

    def forward(self) -> None:
        """Hand the signal on, except Python's own Ctrl-C handler (its KeyboardInterrupt would
        print a traceback after the run has already been saved)."""
        previous = self.previous.get(self.received)
        self.restore()
        if callable(previous) and previous is not signal.default_int_handler:
            previous(self.received, None)


class Trainer:
    def __init__(
        self,
        cfg: DictConfig,
        agent: Agent,
        buffer: ReplayBuffer,
        recorders: list[Recorder],
        run_dirs: list[Path],
        seeds: list[int],
        resume_hint: str = "the same command",
        step: int = 0,
    ) -> None:
        """``step``: where the run resumes (the components' schedules and clocks start there)."""
        self.agent, self.buffer, self.seeds, self.E = agent, buffer, seeds, len(seeds)
        self.resume_hint = resume_hint  # the command that resumes these runs, printed when stopped
        self.total_steps, self.learning_starts = int(cfg.total_steps), int(cfg.algo.learning_starts)
        self.batch_size, self.utd = int(cfg.algo.batch_size), Fraction(str(cfg.algo.utd))
        self.N = N = int(cfg.env.num_envs)
        self.replay_gens = seeding.generators(seeds, "replay", agent.device)
        self.step, self.credit = step, Fraction(0)
        self.pop = Population(agent, recorders, run_dirs, seeds, np.ones(self.E, bool))
        self.envs, self.obs = envs.make_vector(
            cfg.env, [seeding.env_seed(s, "env", j) for s in seeds for j in range(N)]
        )
        buffer.start(self.obs)

        every = lambda key, at_last=True: EverySteps(int(cfg[key]), N, self.total_steps, at_last)
        clock = Clock()
        self.train_log = TrainLog(self.pop, every("log_every"), step, clock)
        evaluation = Evaluation(self.pop, every("eval_every"), cfg)
        self.bias = BiasMeasurement(self.pop, cfg, N, clock) if int(cfg.bias.points) else None
        self.components: list[Component] = [
            self.train_log,
            evaluation,
            Progress(step, self.total_steps, self.learning_starts, evaluation),
            *([self.bias] if self.bias is not None else []),
            Checkpoints(every("checkpoint_every", at_last=False), self.save_checkpoint),
        ]
        self.flops = FlopCount(self.pop, self.batch_size, self.utd)

    def sample(self) -> Batch:
        """One batch per member (each member samples its own streams with its own generator)."""
        return self.buffer.sample(self.batch_size, self.replay_gens, self.agent.gamma, self.agent.n_step)

    # --- the loop ----------------------------------------------------------------------------
    def run(self) -> list[float | None]:
        """Train to total_steps; returns each member's final evaluation return (None if failed)."""
        signals = StopSignals()
        self.train_log.start(self.step)
        try:
            while self.step < self.total_steps and self.pop.alive.any():
                if signals.received:
                    self._stop_for(signals)
                t = self.step
                # Collect experience: every env of every member takes one step.
                self._collect(t)
                # Update the agent: algo.utd critic updates per env step, the policy when it is due.
                if t > self.learning_starts:
                    n = self._updates_due()
                    update = self.flops.update if self.flops.due(t, n) else self.agent.update
                    self.train_log.add_metrics(update(self.sample, t, n))
                self.step = t + self.N
                # Log, evaluate, show progress, measure bias, checkpoint: whichever is due.
                for component in self.components:
                    if self.pop.alive.any() and component.due(self.step):  # one may stop the last member
                        component(self.step)
        except BaseException as err:
            why = (
                err.sentence
                if isinstance(err, checkpoint.NoSpace)
                else f"{type(err).__name__} at step {self.step}: {err}"
            )
            for e in self.pop.living():
                if self.pop.recorders[e].summary["status"] == "running":
                    self.pop.recorders[e].finish("failed", why)
            raise
        finally:
            signals.restore()
            self.envs.close()
            for component in self.components:
                component.close()
        return self._finish()

    def _collect(self, t: int) -> None:
        """One step of every env of every member: act (randomly before learning_starts), step, store."""
        agent = self.agent
        obs = as_input(self.obs, agent.device).reshape(self.E, self.N, *self.obs.shape[1:])
        action = agent.random_action(self.N) if t < self.learning_starts else agent.act(obs, explore=True, step=t)
        action = env_actions(action.flatten(0, 1), agent.discrete)
        if self.bias is not None and self.bias.reservoir is not None:  # bias.source=replay samples these
            self.bias.reservoir.add_step(self.obs, action, envs.states(self.envs))
        next_obs, reward, terminated, truncated, info = self.envs.step(action)
        done = terminated | truncated
        self.buffer.add(action, reward, terminated, envs.final_obs(next_obs, done, info), done, next_obs)
        self.obs = next_obs
        for i, episode_return, length in envs.episode_stats(info):
            self.train_log.add_episode(i // self.N, episode_return, length)

    def _updates_due(self) -> int:
        """Critic updates for this step's N transitions: algo.utd each, fractions accumulated exactly."""
        self.credit += self.utd * self.N
        n = math.floor(self.credit)
        self.credit -= n
        return n

    def _stop_for(self, signals: StopSignals) -> None:
        """Preemption, requeue, kill or Ctrl-C: checkpoint now, so the run resumes from here."""
        name = signal.Signals(signals.received).name
        self.save_checkpoint()
        log.warning("%s at step %d: checkpoint saved; resume with: %s", name, self.step, self.resume_hint)
        for e in self.pop.living():
            self.pop.recorders[e].finish("interrupted", f"{name} at step {self.step}; resumable from its checkpoint")
        signals.forward()
        raise SystemExit(128 + signals.received)

    # --- checkpoints -------------------------------------------------------------------------
    def save_checkpoint(self) -> None:
        """Each living member's checkpoint: the loop's state, the agent's, the buffer's, the
        components' and copies of the CSVs (to repair damaged ones on resume)."""
        state = {
            "version": checkpoint.VERSION,
            "step": self.step,
            "credit": (self.credit.numerator, self.credit.denominator),
            "replay_gens": seeding.get_states(self.replay_gens),
        }
        for e in self.pop.living():
            member = member_slice(state, e)
            member["agent"] = self.agent.member_checkpoint(e)
            member["buffer"] = self.buffer.member_state(e)
            member["files"] = self.pop.recorders[e].file_copies()
            for component in self.components:
                own = component.state_dict(e)
                if own:
                    member[component.name] = own
            checkpoint.save(self.pop.run_dirs[e] / checkpoint.FILE, member)
            self.pop.recorders[e].checkpointed(self.step)

    def load_checkpoints(self, states: list[dict]) -> None:
        """Resume from the members' checkpoints (all at the step the trainer was built at)."""
        state = stack_members([{k: s[k] for k in ("step", "credit", "replay_gens")} for s in states])
        assert int(state["step"]) == self.step, "build the Trainer at the checkpoints' step"
        self.credit = Fraction(*state["credit"])
        self.agent.load_member_checkpoints([s["agent"] for s in states])
        seeding.set_states(self.replay_gens, state["replay_gens"])
        for e, member in enumerate(states):
            self.buffer.load_member_state(e, member["buffer"])
            for component in self.components:
                if component.name in member:
                    component.load_state_dict(e, member[component.name])
        # The interrupted episodes cannot be continued (the simulator state is not saved): start
        # new ones, seeded from the resume step, and leave the old rows' transitions as they are.
        self.obs, _ = self.envs.reset(
            seed=[seeding.env_seed(s, "resume", self.step, j) for s in self.seeds for j in range(self.N)]
        )
        self.buffer.start(self.obs)

    def _finish(self) -> list[float | None]:
        """model.pt for every member that finished, its checkpoint deleted; None for the failed."""
        model = self.agent.network_state()
        results: list[float | None] = []
        for e, recorder in enumerate(self.pop.recorders):
            if not self.pop.alive[e]:
                results.append(None)
                continue
            try:
                checkpoint.save_model(self.pop.run_dirs[e] / "model.pt", member_slice(model, e))
            except checkpoint.NoSpace as err:  # the checkpoint stays: rerunning the command finishes the run
                again = (
                    "it resumes from its last checkpoint and saves model.pt"
                    if checkpoint.exists(self.pop.run_dirs[e])
                    else "it trains the run again (it had no checkpoint)"
                )
                recorder.finish("failed", f"{err.sentence}; free space and rerun the same command: {again}")
                log.error("%s", recorder.summary["error"])
                results.append(None)
                continue
            checkpoint.remove(self.pop.run_dirs[e])
            recorder.finish("finished")
            results.append(recorder.summary["final_eval_return"])
        return results
