"""Environments: gymnasium ids from ``conf/env`` → one vector env with a sub-env per member.

Training envs use gymnasium's same-step autoreset: a step that ends an episode returns the next
episode's first observation, with the final one in ``info["final_obs"]``, so every step is one
real transition. Episode statistics come from gymnasium's RecordEpisodeStatistics.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from omegaconf import DictConfig

warnings.filterwarnings("ignore", message=".*is out of date.*")  # v4 is our documented default


@dataclass(frozen=True)
class EnvSpec:
    """What agents and the buffer need to know about an environment."""
    obs_shape: tuple[int, ...]
    act_shape: tuple[int, ...]
    act_low: np.ndarray
    act_high: np.ndarray
    max_episode_steps: int | None


def check(env_cfg: DictConfig) -> None:
    """Fail fast, before anything is built, when the gymnasium id does not exist."""
    try:
        gym.spec(env_cfg.id)
    except gym.error.Error as err:
        raise ValueError(f"env.id={env_cfg.id} is not a registered gymnasium environment ({err}); "
                         f"check env.version (v4 or v5 for MuJoCo).") from None


def make(env_cfg: DictConfig) -> gym.Env:
    return gym.make(env_cfg.id, **env_cfg.get("kwargs", {}))


def spec_of(env_cfg: DictConfig) -> EnvSpec:
    env = make(env_cfg)
    obs, act = env.observation_space, env.action_space
    if not isinstance(act, gym.spaces.Box):
        raise ValueError(f"{env_cfg.id} has {type(act).__name__} actions; continuous algorithms need Box actions.")
    spec = EnvSpec(obs.shape, act.shape, act.low.astype(np.float32), act.high.astype(np.float32),
                   env.spec.max_episode_steps if env.spec else None)
    env.close()
    return spec


def make_vector(env_cfg: DictConfig, seeds: list[int]) -> tuple[SyncVectorEnv, np.ndarray]:
    """One sub-env per seed, reset with those seeds; returns the env and the first observations."""
    def thunk() -> gym.Env:
        return gym.wrappers.RecordEpisodeStatistics(make(env_cfg))

    envs = SyncVectorEnv([thunk for _ in seeds], autoreset_mode=AutoresetMode.SAME_STEP)
    obs, _ = envs.reset(seed=list(seeds))
    envs.action_space.seed(seeds[0])
    return envs, obs


def final_obs(next_obs: np.ndarray, done: np.ndarray, info: dict) -> np.ndarray:
    """The true next observation of every sub-env: the final one where an episode ended."""
    if not done.any():
        return next_obs
    out = next_obs.copy()
    for i in np.flatnonzero(done):
        out[i] = info["final_obs"][i]
    return out


def episode_stats(info: dict) -> list[tuple[int, float, int]]:
    """(sub-env index, return, length) of every episode that ended in this step."""
    fin = info.get("final_info", {})
    if "episode" not in fin:
        return []
    ep, mask = fin["episode"], fin["_episode"]
    return [(int(i), float(ep["r"][i]), int(ep["l"][i])) for i in np.flatnonzero(mask)]
