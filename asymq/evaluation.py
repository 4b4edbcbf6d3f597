"""Evaluation episodes of the greedy policy (paper B.2: separate envs, 10 seeds): deterministic
for continuous actions, ε_eval-greedy for DQN; whole games with unclipped rewards on Atari."""

from __future__ import annotations

import numpy as np
import torch
from omegaconf import DictConfig

from asymq import envs, seeding
from asymq.agents.base import Agent, as_input, env_actions


def play(agent: Agent, envs_of: list[list | None], seeds_of: list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
    """One episode on every env of ``envs_of[e]`` (None: member e sits out), each reset with its
    seed in ``seeds_of[e]``, with the evaluation policy; all step together, one batched policy call
    per step. Returns and lengths [E, n] (NaN where a member sat out)."""
    E, n = len(envs_of), max(len(row) for row in envs_of if row is not None)
    returns, lengths = np.full((E, n), np.nan), np.zeros((E, n), np.int64)
    obs = None
    active = np.zeros((E, n), bool)
    for e, row in enumerate(envs_of):
        for i, (env, seed) in enumerate(zip(row or [], seeds_of[e])):
            o, _ = env.reset(seed=seed)
            if obs is None:
                obs = np.zeros((E, n, *o.shape), o.dtype)
            obs[e, i] = o
            active[e, i] = True
            returns[e, i] = 0.0
    with torch.no_grad():
        while active.any():
            actions = env_actions(agent.act(as_input(obs, agent.device), explore=False), agent.discrete)
            for e, i in zip(*np.nonzero(active)):
                o, r, terminated, truncated, _ = envs_of[e][i].step(actions[e, i])
                obs[e, i] = o
                returns[e, i] += r
                lengths[e, i] += 1
                active[e, i] = not (terminated or truncated)
    return returns, lengths


class Evaluator:
    """``episodes`` episodes per member, each on its own env instance with its own seed.

    The seeds are fixed for the run (derived from the member's seed), so successive
    evaluations compare policies on the same start states. All episodes step together with one
    batched policy call per step.
    """

    def __init__(self, env_cfg: DictConfig, member_seeds: list[int], episodes: int) -> None:
        self.envs = [[envs.make(env_cfg, train=False) for _ in range(episodes)] for _ in member_seeds]
        self.seeds = [[seeding.env_seed(s, "eval", i) for i in range(episodes)] for s in member_seeds]

    def __call__(self, agent: Agent, members: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """Returns and lengths [E, episodes] (NaN for members not asked for)."""
        return play(
            agent,
            [self.envs[e] if e in members else None for e in range(len(self.envs))],
            [self.seeds[e] for e in range(len(self.envs))],
        )

    def close(self) -> None:
        for row in self.envs:
            for env in row:
                env.close()


def play_episodes(agent: Agent, env_list: list, seeds: list[int], member: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Returns and lengths of one evaluation episode per env (reset with ``seeds``) of member
    ``member``: ``play``'s loop, all episodes in one batched policy call per step."""
    rows = [env_list if e == member else None for e in range(agent.members)]
    returns, lengths = play(agent, rows, [seeds] * agent.members)
    return returns[member], lengths[member]
