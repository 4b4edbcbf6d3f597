"""Replay buffer with a member axis, storing each observation once (DESIGN.md §5, §10).

Rows form a ring per member. Row r holds an observation and, once the agent acted on it, the
action, reward and termination flag; its next observation is row r+1. When an episode ends
(terminated or truncated) the final observation goes into row r+1 as usual and the next
episode's first observation into row r+2, so the final row starts no transition: no
transition joins two episodes, truncations bootstrap from their true final observation, and
terminations are flagged not to bootstrap. Valid transition rows sit in a FIFO per member
(rows are written and overwritten in order, so valid rows leave in the order they came),
which makes uniform sampling exact and O(1). Bookkeeping is numpy on the CPU; storage lives
on the training device.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor


class Batch(NamedTuple):
    obs: Tensor         # [E, B, *obs_shape]
    action: Tensor      # [E, B, *act_shape]
    reward: Tensor      # [E, B]
    next_obs: Tensor    # [E, B, *obs_shape]
    terminated: Tensor  # [E, B] float: 1 = no bootstrap


class ReplayBuffer:
    def __init__(self, members: int, capacity: int, obs_shape: tuple[int, ...], act_shape: tuple[int, ...],
                 device: torch.device, obs_dtype: torch.dtype = torch.float32,
                 act_dtype: torch.dtype = torch.float32) -> None:
        if capacity < 3:
            raise ValueError(f"buffer capacity must be at least 3 rows (got {capacity}).")
        E, self.capacity, self.device = members, capacity, device
        self.obs = torch.zeros((E, capacity, *obs_shape), dtype=obs_dtype, device=device)
        self.action = torch.zeros((E, capacity, *act_shape), dtype=act_dtype, device=device)
        self.reward = torch.zeros((E, capacity), device=device)
        self.terminated = torch.zeros((E, capacity), device=device)
        self.valid_rows = torch.zeros((E, capacity), dtype=torch.long, device=device)  # FIFO of rows
        self.cur = np.zeros(E, np.int64)           # row holding each member's latest observation
        self.filled = np.zeros(E, np.int64)        # rows ever written, capped at capacity
        self.head = np.zeros(E, np.int64)          # FIFO front
        self.count = np.zeros(E, np.int64)         # FIFO length = sampleable transitions
        self.is_valid = np.zeros((E, capacity), bool)
        self._members = np.arange(E)
        self._m = torch.arange(E, device=device)

    def __len__(self) -> int:
        return int(self.count.min())

    def _claim(self, rows: np.ndarray, members: np.ndarray) -> None:
        """Rows are about to be overwritten: drop the transitions that start there."""
        gone = self.is_valid[members, rows]
        self.head[members[gone]] = (self.head[members[gone]] + 1) % self.capacity
        self.count[members[gone]] -= 1
        self.is_valid[members, rows] = False
        self.filled[members] = np.minimum(self.filled[members] + 1, self.capacity)

    def _write_obs(self, obs: np.ndarray, members: np.ndarray, rows: np.ndarray) -> None:
        self._claim(rows, members)
        self.obs[torch.as_tensor(members), torch.as_tensor(rows)] = torch.as_tensor(obs, device=self.device).to(self.obs.dtype)

    def start(self, obs: np.ndarray, members: np.ndarray | None = None) -> None:
        """First observation of an episode (at the start, or after a resume cut the last one short)."""
        members = self._members if members is None else members
        rows = np.where(self.filled[members] > 0, (self.cur[members] + 1) % self.capacity, self.cur[members])
        self._write_obs(obs, members, rows)
        self.cur[members] = rows

    def add(self, action: np.ndarray, reward: np.ndarray, terminated: np.ndarray, next_obs: np.ndarray,
            done: np.ndarray, reset_obs: np.ndarray) -> None:
        """One env step for every member: ``next_obs`` is the final observation where ``done``,
        ``reset_obs`` the next episode's first observation (used only where ``done``)."""
        m, rows = self._m, self.cur.copy()
        r = torch.as_tensor(rows, device=self.device)
        self.action[m, r] = torch.as_tensor(action, device=self.device).to(self.action.dtype)
        self.reward[m, r] = torch.as_tensor(reward, dtype=torch.float32, device=self.device)
        self.terminated[m, r] = torch.as_tensor(terminated, dtype=torch.float32, device=self.device)
        nxt = (rows + 1) % self.capacity
        self._write_obs(next_obs, self._members, nxt)
        self.valid_rows[m, torch.as_tensor((self.head + self.count) % self.capacity, device=self.device)] = r
        self.is_valid[self._members, rows] = True
        self.count += 1
        self.cur = nxt
        if done.any():
            d = np.flatnonzero(done)
            self.cur[d] = (nxt[d] + 1) % self.capacity
            self._write_obs(reset_obs[d], d, self.cur[d])

    def sample(self, batch_size: int, gens: list[torch.Generator]) -> Batch:
        """``batch_size`` transitions per member, uniform with replacement, member e drawing from gens[e]."""
        k = torch.stack([torch.randint(int(n), (batch_size,), generator=g, device=self.device)
                         for n, g in zip(self.count, gens)])
        pos = (k + torch.as_tensor(self.head, device=self.device)[:, None]) % self.capacity
        rows = self.valid_rows.gather(1, pos)
        m = torch.arange(len(gens), device=self.device)[:, None]
        return Batch(self.obs[m, rows], self.action[m, rows], self.reward[m, rows],
                     self.obs[m, (rows + 1) % self.capacity], self.terminated[m, rows])

    # --- checkpoints: one member at a time, only the rows written so far ---------------------
    def member_state(self, e: int) -> dict:
        n, k = int(self.filled[e]), int(self.count[e])
        rows = lambda t: t[e, :n].to("cpu", copy=True)  # noqa: E731  (a copy: a view would save all rows)
        fifo = (self.head[e] + torch.arange(k)) % self.capacity
        return {"obs": rows(self.obs), "action": rows(self.action), "reward": rows(self.reward),
                "terminated": rows(self.terminated), "valid_rows": self.valid_rows[e].cpu()[fifo],
                "is_valid": torch.from_numpy(self.is_valid[e, :n].copy()),
                "counters": torch.tensor([self.cur[e], n])}

    def load_member_state(self, e: int, state: dict) -> None:
        n, k = state["obs"].shape[0], state["valid_rows"].shape[0]
        for name in ("obs", "action", "reward", "terminated"):
            getattr(self, name)[e, :n] = state[name].to(self.device)
        self.valid_rows[e, :k] = state["valid_rows"].to(self.device)
        self.is_valid[e] = False
        self.is_valid[e, :n] = state["is_valid"].numpy()
        self.cur[e], self.filled[e] = state["counters"].tolist()
        self.head[e], self.count[e] = 0, k
