"""Estimation bias during training: Q_pred − Q_true (paper Algorithm 2, Appendix B.5, Fig 3).

At ``bias.points`` evenly spaced steps the trainer asks :class:`BiasMeter` for one measurement
per member. On envs whose simulator state can be saved and restored (MuJoCo: qpos, qvel and the solver warm start; classic
control: ``state``):

1. explore with the current policy plus Gaussian noise (``bias.noise`` × the action scale; for
   discrete actions ε-greedy with ε = ``bias.noise``) for ``bias.transitions`` steps into a fresh
   buffer that keeps the simulator state with every (s, a) — or, with ``bias.source=replay``,
   take the training transitions instead (a uniform reservoir of all of them, kept while
   training and checkpointed);
2. sample ``bias.pairs`` of them; Q_pred is every critic's Q(s, a), reported as the mean and the
   min over the run's critics;
3. Q_true by Monte-Carlo: restore the simulator to s, take a, then follow the policy, discounted,
   cut at ``bias.horizon`` steps, stopping at a termination without bootstrapping. For SAC the
   return adds the entropy bonus −α log π(a_t|s_t) of every later action (soft Q against soft
   returns) and is averaged over ``bias.rollouts`` sampled rollouts; a deterministic policy in a
   deterministic simulator makes the rollouts coincide, so one is computed (the CSV's
   ``rollouts`` says how many were).

Normalised bias follows the REDQ authors' code (``redq/utils/bias_utils.py``, whose figure the
paper's Fig 12 follows): each pair's bias is divided by its own |Q_true|, floored at 10 so that
near-zero returns do not blow up, and then averaged (``normalised_bias``, with its std over the
pairs). ``bias_over_mean_abs`` keeps the pooled form, mean(bias) / mean(|Q_true|).

MinAtar and Atari have no restorable state: Q_true falls back to the discounted returns-to-go of
on-trajectory play with the greedy policy (ε_eval) in the training flavour of the env — the
rewards and episode ends the critic learns from — and ``method`` says ``on_trajectory``.

All simulators of a measurement step together with one batched policy call per step. The
measurement draws only from its own random streams and its own envs, so a run's train.csv and
eval.csv are the same with it on or off.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Protocol

import gymnasium as gym
import numpy as np
import torch
from omegaconf import DictConfig
from torch import Tensor

from asymq import envs, seeding
from asymq.agents.base import as_input, env_actions
from asymq.agents.dqn import epsilon_greedy

COLUMNS = (
    "step",
    "pairs",
    "rollouts",
    "method",
    "q_true_mean",
    "q_pred_mean",
    "bias_mean",
    "bias_std",
    "normalised_bias",
    "normalised_bias_std",
    "bias_over_mean_abs",
    "q_pred_min_mean",
    "bias_min_mean",
    "bias_min_std",
    "normalised_bias_min",
    "normalised_bias_min_std",
    "bias_over_mean_abs_min",
    "time",
    "cost_s",
    "sim_steps",
)  # bias.csv
SOURCES = ("fresh", "replay")
PLAY_ENVS = 8  # envs per member for exploration and on-trajectory play
CRITIC_CHUNK = 2048  # pairs per critic forward pass
REDQ_NORMALISE_FLOOR = 10.0  # normalised bias divides by max(|Q_true|, 10) per pair (REDQ's bias_utils)


class Measured(Protocol):
    """What the measurement needs of an agent (asymq's Agent has it all; tests use an oracle): its
    critics' values, the policy they value, and how it explores. Continuous actions need
    ``act_low``/``act_high``/``act_scale``, discrete ones ``n_actions``."""

    device: torch.device
    discrete: bool
    gamma: float
    stochastic_policy: bool  # Q^π of a sampled policy (SAC): soft returns, several rollouts
    eval_epsilon: float  # on-trajectory play is ε-greedy with this ε (discrete actions)

    def greedy(self, obs: Tensor) -> Tensor:
        """The deterministic action [E, n, *act]."""

    def value_policy(self, obs: Tensor, gens: list[torch.Generator]) -> tuple[Tensor, Tensor | None]:
        """An action of the valued policy [E, n, *act] and the entropy bonus its return adds [E, n] (or None)."""

    def critic_values(self, obs: Tensor, action: Tensor) -> Tensor:
        """Every critic's Q(s, a) [E, K, n]."""


def check(cfg: DictConfig) -> None:
    """Raise ValueError with one sentence naming the fix for bad ``bias.*`` settings."""
    b = cfg.bias
    for key in ("points", "transitions", "pairs", "horizon", "rollouts", "envs"):
        low = 0 if key == "points" else 1
        if not (isinstance(b[key], int) and b[key] >= low):
            raise ValueError(f"bias.{key} must be a whole number >= {low} (got {b[key]}).")
    if b.source not in SOURCES:
        raise ValueError(f"bias.source must be fresh or replay (got {b.source}).")
    if not (isinstance(b.noise, (int, float)) and b.noise >= 0):
        raise ValueError(f"bias.noise must be a number >= 0 (got {b.noise}).")
    if b.points > int(cfg.total_steps) // int(cfg.env.num_envs):
        raise ValueError(f"bias.points ({b.points}) exceeds the run's steps; lower bias.points.")


def returns_to_go(reward: np.ndarray, end: np.ndarray, gamma: float, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Discounted returns from every step of recorded play [..., T], summed up to ``horizon``
    steps and stopping after a step that ended the episode (no bootstrap). Also returns which
    steps' sums are complete: the episode ended inside the window or the whole window was
    recorded (the others ran into the end of the recording)."""
    T = reward.shape[-1]
    G = np.zeros(reward.shape)
    alive = np.ones(reward.shape, bool)
    complete = np.zeros(reward.shape, bool)
    complete[..., : max(T - horizon + 1, 0)] = True
    for k in range(min(horizon, T)):
        live = alive[..., : T - k]
        G[..., : T - k] += live * gamma**k * reward[..., k:]
        ended = end[..., k:]
        complete[..., : T - k] |= live & ended
        live &= ~ended
    return G, complete


@dataclass
class Pairs:
    """State-action pairs of each member [E, P, ...], with the simulator state to restore."""

    obs: np.ndarray
    action: np.ndarray
    state: np.ndarray


class Reservoir:
    """A uniform sample of ``size`` of all training transitions seen so far (Vitter's algorithm R),
    per member; the replacement draw for the n-th transition is seeded by (seed, n), so the
    reservoir needs no generator state in checkpoints."""

    def __init__(self, seeds: list[int], size: int) -> None:
        self.size = size
        self.bases = [seeding.derive(s, "bias") for s in seeds]  # the replacement draws' seeds
        self.seen = np.zeros(len(seeds), np.int64)
        self.items: list[list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = [[] for _ in seeds]

    def add(self, e: int, obs: np.ndarray, action: np.ndarray, state: np.ndarray) -> None:
        n, item = int(self.seen[e]), (obs.copy(), np.array(action), state)
        self.seen[e] += 1
        if n < self.size:
            self.items[e].append(item)
            return
        j = np.random.default_rng([self.bases[e], n]).integers(n + 1)
        if j < self.size:
            self.items[e][j] = item

    def add_step(self, obs: np.ndarray, action: np.ndarray, states: list[np.ndarray]) -> None:
        """One training step of every sub-env (members' envs in order), before the envs step."""
        n = len(obs) // len(self.seen)
        for i in range(len(obs)):
            self.add(i // n, obs[i], action[i], states[i])

    def pairs(self) -> Pairs:
        return Pairs(*(np.stack([np.stack([it[i] for it in items]) for items in self.items]) for i in range(3)))

    def member_state(self, e: int) -> dict:
        items = self.items[e]
        return {
            "seen": int(self.seen[e]),
            **{
                k: torch.from_numpy(np.stack([it[i] for it in items]))
                for i, k in enumerate(("obs", "action", "state"))
                if items
            },
        }

    def load_member_state(self, e: int, state: dict) -> None:
        self.seen[e] = state["seen"]
        if self.seen[e]:
            self.items[e] = [
                tuple(state[k][j].numpy() for k in ("obs", "action", "state")) for j in range(len(state["obs"]))
            ]


class BiasMeter:
    def __init__(
        self,
        cfg: DictConfig,
        seeds: list[int],
        make_env: Callable[[], gym.Env] | None = None,
        family: str | None = None,
    ) -> None:
        self.cfg, self.seeds, self.E = cfg.bias, seeds, len(seeds)
        self.make_env = make_env or (lambda: envs.make(cfg.env, train=True))
        self.restorable = envs.restorable(family or cfg.env.family)
        total, points = int(cfg.total_steps), int(cfg.bias.points)
        self.steps = [round(k * total / points) for k in range(1, points + 1)]
        replay = self.restorable and cfg.bias.source == "replay"
        self.reservoir = Reservoir(seeds, int(cfg.bias.pairs)) if replay else None
        self.play: list[list[gym.Env]] = []  # exploration / on-trajectory envs, made on first use
        self.pool: list[list[gym.Env]] = []  # simulators restored for the Monte-Carlo rollouts

    # --- one measurement -------------------------------------------------------------------------
    @torch.no_grad()
    def measure(self, agent: Measured, point: int) -> list[dict]:
        """One row of bias.csv per member (without step and time, which the trainer adds)."""
        t0 = time.time()
        rngs = [np.random.default_rng(seeding.derive(s, "bias", point)) for s in self.seeds]
        gens = [torch.Generator(agent.device) for _ in self.seeds]
        for g, s in zip(gens, self.seeds):
            g.manual_seed(seeding.derive(s, "bias", point, 1))
        if self.restorable:
            pairs, sim_steps = self._pairs(agent, rngs, gens)
            q_pred = self._critic(agent, pairs.obs, pairs.action)
            q_true, rollouts, mc_steps = self._monte_carlo(agent, pairs, gens)
            sim_steps += mc_steps
        else:
            q_pred, q_true, sim_steps = self._on_trajectory(agent, rngs, gens)
            rollouts = 1
        return [self._row(q_pred[e], q_true[e], rollouts, time.time() - t0, sim_steps) for e in range(self.E)]

    def _row(self, q_pred: np.ndarray, q_true: np.ndarray, rollouts: int, cost: float, sim_steps: int) -> dict:
        """Statistics over the pairs for one member: q_pred [K, P], q_true [P]."""
        scale = np.abs(q_true).mean()
        per_pair = np.maximum(np.abs(q_true), REDQ_NORMALISE_FLOOR)  # REDQ's bias_utils: |MC return|, at least 10
        method = "restore" if self.restorable else "on_trajectory"
        row = {
            "pairs": q_true.size,
            "rollouts": rollouts,
            "method": method,
            "q_true_mean": q_true.mean(),
            "cost_s": cost,
            "sim_steps": sim_steps,
        }
        for name, q in (("", q_pred.mean(0)), ("_min", q_pred.min(0))):
            d = q - q_true
            row.update(
                {
                    f"q_pred{name}_mean": q.mean(),
                    f"bias{name}_mean": d.mean(),
                    f"bias{name}_std": d.std(),
                    f"normalised_bias{name}": (d / per_pair).mean(),
                    f"normalised_bias{name}_std": (d / per_pair).std(),
                    f"bias_over_mean_abs{name}": d.mean() / scale if scale > 0 else math.nan,
                }
            )
        return {k: float(v) if isinstance(v, np.floating) else v for k, v in row.items()}

    def _envs(self, rows: list[list[gym.Env]], per_member: int) -> list[list[gym.Env]]:
        """Grow a pool of envs to ``per_member`` per member (kept between measurements)."""
        while len(rows) < self.E:
            rows.append([])
        for e, row in enumerate(rows):
            while len(row) < per_member:
                env = self.make_env()
                env.reset(seed=seeding.env_seed(self.seeds[e], "bias", 0, len(row)))
                row.append(env)
        return rows

    def _action(self, agent: Measured, obs: np.ndarray, gens: list[torch.Generator], noise: float) -> np.ndarray:
        """The greedy action with exploration noise (Gaussian × action scale; ε-greedy if discrete)."""
        a = agent.greedy(as_input(obs, agent.device))
        if agent.discrete:
            a = epsilon_greedy(a, noise, gens, agent.n_actions)
        elif noise > 0:
            a = a + seeding.randn(gens, a.shape[1:], agent.device) * agent.act_scale * noise
            a = a.clamp(agent.act_low, agent.act_high)
        return env_actions(a, agent.discrete)

    def _critic(self, agent: Measured, obs: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Every critic's Q(s, a) [E, K, P], in chunks of pairs."""
        out = []
        for i in range(0, obs.shape[1], CRITIC_CHUNK):
            o = as_input(obs[:, i : i + CRITIC_CHUNK], agent.device)
            a = torch.as_tensor(action[:, i : i + CRITIC_CHUNK], device=agent.device)
            out.append(agent.critic_values(o, a).cpu().numpy())
        return np.concatenate(out, -1)

    def _pairs(
        self, agent: Measured, rngs: list[np.random.Generator], gens: list[torch.Generator]
    ) -> tuple[Pairs, int]:
        """``bias.pairs`` (s, a, simulator state) per member: from a fresh exploration, or the reservoir."""
        P = int(self.cfg.pairs)
        if self.reservoir is not None:
            pool, sim_steps = self.reservoir.pairs(), 0
        else:
            pool, sim_steps = self._explore(agent, rngs, gens), int(self.cfg.transitions)
        n = pool.obs.shape[1]
        pick = np.stack([rng.choice(n, size=P, replace=P > n) for rng in rngs])
        take = lambda x: np.stack([x[e, pick[e]] for e in range(self.E)])
        return Pairs(take(pool.obs), take(pool.action), take(pool.state)), sim_steps

    def _play(self, rngs: list[np.random.Generator]) -> tuple[list[list[gym.Env]], np.ndarray]:
        """The play envs (``PLAY_ENVS`` per member), reset from the measurement's seeds, and their observations."""
        n = min(PLAY_ENVS, int(self.cfg.transitions))
        play = [row[:n] for row in self._envs(self.play, n)]
        return play, np.stack(
            [[env.reset(seed=int(rngs[e].integers(2**32)))[0] for env in play[e]] for e in range(self.E)]
        )

    def _step(self, play: list[list[gym.Env]], obs: np.ndarray, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One step of every play env, in place on ``obs`` (an episode that ends starts anew):
        rewards and episode ends [E, n]."""
        reward, end = np.zeros(obs.shape[:2]), np.zeros(obs.shape[:2], bool)
        for e, row in enumerate(play):
            for i, env in enumerate(row):
                o, reward[e, i], terminated, truncated, _ = env.step(action[e, i])
                end[e, i] = terminated or truncated
                obs[e, i] = env.reset()[0] if end[e, i] else o
        return reward, end

    def _explore(self, agent: Measured, rngs: list[np.random.Generator], gens: list[torch.Generator]) -> Pairs:
        """``bias.transitions`` steps of the noisy policy per member, with the simulator states."""
        play, obs = self._play(rngs)
        rec_obs, rec_act, rec_state = [], [], []
        for _ in range(math.ceil(int(self.cfg.transitions) / obs.shape[1])):
            rec_state.append(np.stack([[envs.get_state(env) for env in row] for row in play]))
            action = self._action(agent, obs, gens, float(self.cfg.noise))
            rec_obs.append(obs.copy())
            rec_act.append(action)
            self._step(play, obs, action)
        T = int(self.cfg.transitions)
        flat = lambda x: np.stack(x, 1).reshape(self.E, -1, *x[0].shape[2:])[:, :T]
        return Pairs(flat(rec_obs), flat(rec_act), flat(rec_state))

    def _monte_carlo(self, agent: Measured, pairs: Pairs, gens: list[torch.Generator]) -> tuple[np.ndarray, int, int]:
        """Q_true [E, P]: discounted (soft) returns from the restored states, the rollouts
        averaged; also how many rollouts per pair and the simulator steps per member."""
        E, P = pairs.obs.shape[:2]
        R = int(self.cfg.rollouts) if agent.stochastic_policy else 1
        H, gamma = int(self.cfg.horizon), agent.gamma
        jobs = P * R  # job j rolls out pair j // R
        c = min(int(self.cfg.envs), jobs)  # per member, so a member's numbers do not depend on its mates
        pool = self._envs(self.pool, c)
        returns, sim_steps = np.zeros((E, jobs)), 0
        for start in range(0, jobs, c):
            pair = np.arange(start, min(start + c, jobs)) // R
            m = len(pair)
            for e in range(E):
                for i in range(m):
                    envs.set_state(pool[e][i], pairs.state[e, pair[i]])
            action, bonus = pairs.action[:, pair], None
            obs = pairs.obs[:, pair].copy()
            G, active, discount = np.zeros((E, m)), np.ones((E, m), bool), 1.0
            for t in range(H):
                live = list(zip(*np.nonzero(active)))
                sim_steps += len(live)
                for e, i in live:
                    o, r, terminated, _, _ = pool[e][i].unwrapped.step(action[e, i])
                    G[e, i] += discount * (r + (bonus[e, i] if bonus is not None else 0.0))
                    obs[e, i] = o
                    active[e, i] = not terminated
                discount *= gamma
                if t + 1 == H or not active.any():
                    break
                a, b = agent.value_policy(as_input(obs, agent.device), gens)
                action = env_actions(a, agent.discrete)
                bonus = None if b is None else b.double().cpu().numpy()
            returns[:, start : start + m] = G
        return returns.reshape(E, P, R).mean(-1), R, sim_steps // E

    def _on_trajectory(
        self, agent: Measured, rngs: list[np.random.Generator], gens: list[torch.Generator]
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """Q_pred [E, K, P] and Q_true [E, P] from the greedy policy's own play (no restorable state)."""
        play, obs = self._play(rngs)
        eps = float(agent.eval_epsilon)
        q, reward, end = [], [], []
        for _ in range(math.ceil(int(self.cfg.transitions) / obs.shape[1])):
            action = self._action(agent, obs, gens, eps)
            q.append(self._critic(agent, obs, action))  # [E, K, n]
            r, d = self._step(play, obs, action)
            reward.append(r)
            end.append(d)
        G, complete = returns_to_go(np.stack(reward, -1), np.stack(end, -1), agent.gamma, int(self.cfg.horizon))
        q_all = np.stack(q, -1)  # [E, K, n, steps]
        q_pred, q_true = [], []
        for e in range(self.E):
            ok = np.flatnonzero(complete[e].reshape(-1))
            if not len(ok):
                raise RuntimeError(
                    f"no complete return in {G.shape[-1]} steps of play; raise bias.transitions or lower bias.horizon."
                )
            pick = rngs[e].choice(ok, size=min(int(self.cfg.pairs), len(ok)), replace=False)
            q_pred.append(q_all[e].reshape(q_all.shape[1], -1)[:, pick])
            q_true.append(G[e].reshape(-1)[pick])
        return np.stack(q_pred), np.stack(q_true), G[0].size

    def close(self) -> None:
        for rows in (self.play, self.pool):
            for row in rows:
                for env in row:
                    env.close()
