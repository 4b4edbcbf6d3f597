"""Replay buffer with a member axis, storing each observation once (docs/design.md#replay-buffer).

Each env of each member writes its own stream of rows (a ring). Row r holds an observation and,
once the agent acted on it, the action, reward and flags; its next observation is row r+1. When
an episode ends the final observation goes into row r+1 as usual and the next episode's first
observation into row r+2, so the final row starts no transition: no transition joins two
episodes, truncations bootstrap from their true final observation, terminations do not
bootstrap. Valid transition rows sit in a FIFO per stream (rows are written and overwritten in
order, so valid rows leave in the order they came), which makes uniform sampling exact and O(1).

Stacked frames (Atari) are stored once: a row keeps only the newest frame and its time in the
episode, and a stack is rebuilt from the rows before it at sample time, padded with the
episode's first frame as gymnasium's FrameStackObservation does. n-step returns are summed at
sample time, stopping at the episode's end (no bootstrap after a termination, bootstrap from the
final observation after a truncation; an episode a resume cut short ends at the cut, truncated)
or at the newest row. Bookkeeping is numpy on the CPU;
storage lives on the training device.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor


class Batch(NamedTuple):
    obs: Tensor  # [E, B, *obs_shape]
    action: Tensor  # [E, B, *act_shape]
    reward: Tensor  # [E, B]  the n-step discounted reward sum
    next_obs: Tensor  # [E, B, *obs_shape]  the observation to bootstrap from
    discount: Tensor  # [E, B]  γ^k, or 0 where the episode terminated within the n steps


class ReplayBuffer:
    def __init__(
        self,
        members: int,
        capacity: int,
        obs_shape: tuple[int, ...],
        act_shape: tuple[int, ...],
        device: torch.device,
        obs_dtype: torch.dtype = torch.float32,
        act_dtype: torch.dtype = torch.float32,
        envs_per_member: int = 1,
        frame_stack: int = 1,
    ) -> None:
        """``capacity`` rows per member, shared by its ``envs_per_member`` streams."""
        self.E, self.N, self.S = members, envs_per_member, members * envs_per_member
        self.rows = capacity // envs_per_member
        if self.rows < max(3, frame_stack + 1):
            raise ValueError(
                f"buffer capacity must be at least {max(3, frame_stack + 1)} rows per env (got {self.rows})."
            )
        self.device, self.frame_stack, self.obs_shape = device, frame_stack, tuple(obs_shape)
        frame = self.obs_shape[1:] if frame_stack > 1 else self.obs_shape
        S, R = self.S, self.rows
        self.obs = torch.zeros((S, R, *frame), dtype=obs_dtype, device=device)
        self.action = torch.zeros((S, R, *act_shape), dtype=act_dtype, device=device)
        self.reward = torch.zeros((S, R), device=device)
        self.terminated = torch.zeros((S, R), dtype=torch.bool, device=device)
        self.ends = torch.zeros((S, R), dtype=torch.bool, device=device)  # an episode ended at this row
        self.t_in_ep = torch.zeros((S, R), dtype=torch.int32, device=device) if frame_stack > 1 else None
        self.valid_rows = torch.zeros((S, R), dtype=torch.long, device=device)  # FIFO of transition rows
        self.cur = np.zeros(S, np.int64)  # row holding each stream's latest observation
        self.filled = np.zeros(S, np.int64)  # rows ever written, capped at the ring size
        self.head = np.zeros(S, np.int64)  # FIFO front
        self.count = np.zeros(S, np.int64)  # FIFO length = sampleable transitions
        self.is_valid = np.zeros((S, R), bool)
        self.ep_t = np.zeros(S, np.int64)  # time in the episode of each stream's latest row
        self.one_step_path = envs_per_member == 1 and frame_stack == 1  # sample's lean path applies
        self._streams = np.arange(S)
        self._s = torch.arange(S, device=device)

    def __len__(self) -> int:
        return int(self.count.reshape(self.E, self.N).sum(1).min())

    def _pop(self, streams: np.ndarray, rows: np.ndarray) -> None:
        gone = self.is_valid[streams, rows]
        s = streams[gone]
        self.head[s] = (self.head[s] + 1) % self.rows
        self.count[s] -= 1
        self.is_valid[streams, rows] = False

    def _claim(self, rows: np.ndarray, streams: np.ndarray) -> None:
        """Rows are about to be overwritten: drop the transitions that start there (and, with
        stacked frames, those whose stack reaches back into them)."""
        self._pop(streams, rows)
        for d in range(1, self.frame_stack):
            self._pop(streams, (rows + d) % self.rows)
        self.filled[streams] = np.minimum(self.filled[streams] + 1, self.rows)

    def _write_obs(self, obs: np.ndarray, streams: np.ndarray, rows: np.ndarray, episode_t: np.ndarray) -> None:
        self._claim(rows, streams)
        if self.frame_stack > 1:
            obs = obs[:, -1]  # the newest frame; the rest are earlier rows
            self.t_in_ep[torch.as_tensor(streams), torch.as_tensor(rows)] = torch.as_tensor(
                episode_t, dtype=torch.int32, device=self.device
            )
        self.obs[torch.as_tensor(streams), torch.as_tensor(rows)] = torch.as_tensor(obs, device=self.device).to(
            self.obs.dtype
        )
        self.ep_t[streams] = episode_t

    def start(self, obs: np.ndarray, streams: np.ndarray | None = None) -> None:
        """First observation of an episode (at the start, or after a resume cut the last one short).
        An episode under way ends at its last stored transition as truncated: its n-step sums stop
        there and bootstrap from its last observation, the row before the new episode's first."""
        streams = self._streams if streams is None else streams
        cut = streams[self.ep_t[streams] > 0]
        self.ends[torch.as_tensor(cut), torch.as_tensor((self.cur[cut] - 1) % self.rows)] = True
        rows = np.where(self.filled[streams] > 0, (self.cur[streams] + 1) % self.rows, self.cur[streams])
        self._write_obs(obs, streams, rows, np.zeros(len(streams), np.int64))
        self.cur[streams] = rows

    def add(
        self,
        action: np.ndarray,
        reward: np.ndarray,
        terminated: np.ndarray,
        next_obs: np.ndarray,
        done: np.ndarray,
        reset_obs: np.ndarray,
    ) -> None:
        """One env step for every stream: ``next_obs`` is the final observation where ``done``,
        ``reset_obs`` the next episode's first observation (used only where ``done``)."""
        rows = self.cur.copy()
        r = torch.as_tensor(rows, device=self.device)
        self.action[self._s, r] = torch.as_tensor(action, device=self.device).to(self.action.dtype)
        self.reward[self._s, r] = torch.as_tensor(reward, dtype=torch.float32, device=self.device)
        self.terminated[self._s, r] = torch.as_tensor(terminated, device=self.device)
        self.ends[self._s, r] = torch.as_tensor(done, device=self.device)
        nxt = (rows + 1) % self.rows
        self._write_obs(next_obs, self._streams, nxt, self.ep_t + 1)
        self.valid_rows[self._s, torch.as_tensor((self.head + self.count) % self.rows, device=self.device)] = r
        self.is_valid[self._streams, rows] = True
        self.count += 1
        self.cur = nxt
        if done.any():
            d = np.flatnonzero(done)
            self.cur[d] = (nxt[d] + 1) % self.rows
            self._write_obs(reset_obs[d], d, self.cur[d], np.zeros(len(d), np.int64))

    def _observation(self, streams: Tensor, rows: Tensor) -> Tensor:
        if self.frame_stack == 1:
            return self.obs[streams, rows]
        back = self.t_in_ep[streams, rows].long()
        frames = [
            self.obs[streams, (rows - torch.clamp(back, max=k)) % self.rows]
            for k in range(self.frame_stack - 1, -1, -1)
        ]
        return torch.stack(frames, dim=2)

    def sample(self, batch_size: int, gens: list[torch.Generator], gamma: float, n_step: int = 1) -> Batch:
        """``batch_size`` transitions per member, uniform with replacement over all its envs' rows,
        member e drawing from gens[e]; n-step returns discounted by ``gamma``."""
        counts = self.count.reshape(self.E, self.N)
        k = torch.stack(
            [torch.randint(int(n), (batch_size,), generator=g, device=self.device) for n, g in zip(counts.sum(1), gens)]
        )
        if self.one_step_path and n_step == 1:
            return self._sample_one_step(k, gamma)
        cum = torch.as_tensor(counts.cumsum(1), device=self.device)
        env = torch.searchsorted(cum, k, right=True)
        k = k - torch.where(env > 0, cum.gather(1, (env - 1).clamp(min=0)), torch.zeros_like(k))
        s = env + torch.arange(self.E, device=self.device)[:, None] * self.N
        pos = (k + torch.as_tensor(self.head, device=self.device)[s]) % self.rows
        row = self.valid_rows[s, pos]
        cur = torch.as_tensor(self.cur, device=self.device)[s]
        reward = torch.zeros(row.shape, device=self.device)
        discount = torch.ones(row.shape, device=self.device)
        alive = torch.ones(row.shape, dtype=torch.bool, device=self.device)
        nxt = row
        for j in range(n_step):
            rj = (row + j) % self.rows
            reward = torch.where(alive, reward + gamma**j * self.reward[s, rj], reward)
            nxt = torch.where(alive, (rj + 1) % self.rows, nxt)
            discount = torch.where(alive, gamma ** (j + 1) * (~self.terminated[s, rj]), discount)
            alive = alive & ~self.ends[s, rj] & ((rj + 1) % self.rows != cur)
        return Batch(self._observation(s, row), self.action[s, row], reward, self._observation(s, nxt), discount)

    def _sample_one_step(self, k: Tensor, gamma: float) -> Batch:
        """``sample`` for one env per member, 1-step returns, no frame stacks (the MuJoCo case): the
        same draws and numbers with a third of the ops."""
        s = self._s[:, None]
        row = self.valid_rows[s, (k + torch.as_tensor(self.head, device=self.device)[:, None]) % self.rows]
        discount = gamma * ~self.terminated[s, row]
        return Batch(
            self.obs[s, row], self.action[s, row], self.reward[s, row], self.obs[s, (row + 1) % self.rows], discount
        )

    # --- checkpoints: one member at a time, only the rows written so far ---------------------
    def member_state(self, e: int) -> dict:
        streams = []
        for s in range(e * self.N, (e + 1) * self.N):
            n, k = int(self.filled[s]), int(self.count[s])
            rows = lambda t: t[s, :n].to("cpu", copy=True)
            fifo = (self.head[s] + torch.arange(k)) % self.rows
            state = {name: rows(getattr(self, name)) for name in ("obs", "action", "reward", "terminated", "ends")}
            if self.t_in_ep is not None:
                state["t_in_ep"] = rows(self.t_in_ep)
            state.update(
                valid_rows=self.valid_rows[s].cpu()[fifo],
                is_valid=torch.from_numpy(self.is_valid[s, :n].copy()),
                counters=torch.tensor([self.cur[s], n, self.ep_t[s]]),
            )
            streams.append(state)
        return {"streams": streams}

    def load_member_state(self, e: int, state: dict) -> None:
        for s, st in zip(range(e * self.N, (e + 1) * self.N), state["streams"]):
            n, k = st["obs"].shape[0], st["valid_rows"].shape[0]
            for name in ("obs", "action", "reward", "terminated", "ends", "t_in_ep"):
                if name in st:
                    getattr(self, name)[s, :n] = st[name].to(self.device)
            self.valid_rows[s, :k] = st["valid_rows"].to(self.device)
            self.is_valid[s] = False
            self.is_valid[s, :n] = st["is_valid"].numpy()
            self.cur[s], self.filled[s], self.ep_t[s] = st["counters"].tolist()
            self.head[s], self.count[s] = 0, k
