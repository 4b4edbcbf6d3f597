"""Environments: gymnasium ids from ``conf/env`` → one vector env with sub-envs for every member.

Families: ``mujoco`` and ``classic`` (gymnasium as is), ``minatar`` (MinAtar's gymnasium ids,
bool observations (10, 10, C), optional TimeLimit), ``atari`` (ALE ``*NoFrameskip-v4`` with the
DQN preprocessing: gymnasium's AtariPreprocessing (noop reset 30, frame skip 4 with max-pooling,
84×84 gray) and FrameStackObservation(4), plus the two wrappers gymnasium lacks, EpisodicLife and
FireReset, and reward clipping — the last three for training envs only; evaluation plays whole
games with unclipped rewards). Episode statistics come from RecordEpisodeStatistics placed
before life-loss and clipping wrappers, so they are true game returns.

Training envs use gymnasium's same-step autoreset: a step that ends an episode returns the next
episode's first observation, with the final one in ``info["final_obs"]``, so every step is one
real transition.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from omegaconf import DictConfig

warnings.filterwarnings("ignore", message=".*is out of date.*")  # v4 is our documented default
FAMILIES = ("mujoco", "classic", "minatar", "atari")
MJ_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


@dataclass(frozen=True)
class EnvSpec:
    """What agents and the buffer need to know about an environment."""

    obs_shape: tuple[int, ...]
    obs_dtype: np.dtype
    act_shape: tuple[int, ...]
    act_low: np.ndarray | None  # continuous actions only
    act_high: np.ndarray | None
    n_actions: int | None  # discrete actions only
    max_episode_steps: int | None


def _register(family: str) -> None:
    if family == "minatar":
        import minatar.gym

        if "MinAtar/Breakout-v0" not in gym.registry:
            minatar.gym.register_envs()
    elif family == "atari":
        import ale_py

        gym.register_envs(ale_py)


# Keys an env config may add to its family's base, on the command line as +env.KEY=VALUE
# (docs/reference.md, environments): a TimeLimit, DQN's evaluation ε, REDQ's entropy target, and
# keyword arguments for gymnasium.make.
OPTIONAL_KEYS = ("max_episode_steps", "eval_epsilon", "mbpo_target_entropy", "kwargs")


def check(env_cfg: DictConfig) -> None:
    """Fail fast, before anything is built, when the gymnasium id does not exist."""
    if env_cfg.family not in FAMILIES:
        raise ValueError(f"env.family must be one of {', '.join(FAMILIES)} (got {env_cfg.family}).")
    _register(env_cfg.family)
    try:
        gym.spec(env_cfg.id)
    except gym.error.Error as err:
        raise ValueError(
            f"env.id={env_cfg.id} is not a registered gymnasium environment ({err}); "
            f"check env.version (v4 or v5 for MuJoCo)."
        ) from None


class EpisodicLife(gym.Wrapper):
    """Atari: losing a life ends the agent's episode, but the game goes on — the next reset()
    continues it with a no-op step instead of restarting (the DQN paper's training protocol)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.lives, self.game_over = 0, True

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.game_over = terminated or truncated
        lives = self.env.unwrapped.ale.lives()
        if 0 < lives < self.lives:
            terminated = True
        self.lives = lives
        return obs, reward, terminated, truncated, info

    def reset(self, **kwargs):
        if self.game_over:
            obs, info = self.env.reset(**kwargs)
        else:
            obs, _, terminated, truncated, info = self.env.step(0)
            if terminated or truncated:
                obs, info = self.env.reset(**kwargs)
        self.lives = self.env.unwrapped.ale.lives()
        self.game_over = False
        return obs, info


class FireReset(gym.Wrapper):
    """Atari games that wait for FIRE after a reset (Breakout, ...): press it once."""

    def reset(self, **kwargs):
        self.env.reset(**kwargs)
        obs, _, terminated, truncated, info = self.env.step(1)
        if terminated or truncated:
            obs, info = self.env.reset(**kwargs)
        return obs, info


def make(env_cfg: DictConfig, train: bool = True, render_mode: str | None = None) -> gym.Env:
    """One env of ``env_cfg``'s family with its preprocessing; training or evaluation flavour
    (``render_mode``: gymnasium's, e.g. "rgb_array" for videos; None renders nothing)."""
    _register(env_cfg.family)
    render = {} if render_mode is None else {"render_mode": render_mode}
    env = gym.make(env_cfg.id, **render, **env_cfg.get("kwargs", {}))
    if env_cfg.get("max_episode_steps"):
        env = gym.wrappers.TimeLimit(env, int(env_cfg.max_episode_steps))
    if env_cfg.family == "atari":
        env = gym.wrappers.AtariPreprocessing(env, noop_max=30, frame_skip=4, screen_size=84)
    env = gym.wrappers.RecordEpisodeStatistics(env)
    if env_cfg.family == "atari":
        if train:
            env = EpisodicLife(env)
        if "FIRE" in env.unwrapped.get_action_meanings():
            env = FireReset(env)
        if train:
            env = gym.wrappers.TransformReward(env, np.sign)  # clip rewards to {-1, 0, 1}
        env = gym.wrappers.FrameStackObservation(env, 4)
    return env


def spec_of(env_cfg: DictConfig) -> EnvSpec:
    env = make(env_cfg)
    obs, act = env.observation_space, env.action_space
    discrete = isinstance(act, gym.spaces.Discrete)
    spec = EnvSpec(
        tuple(obs.shape),
        obs.dtype,
        () if discrete else tuple(act.shape),
        None if discrete else act.low.astype(np.float32),
        None if discrete else act.high.astype(np.float32),
        int(act.n) if discrete else None,
        env.spec.max_episode_steps if env.spec else None,
    )
    env.close()
    return spec


def make_vector(env_cfg: DictConfig, seeds: list[int]) -> tuple[SyncVectorEnv, np.ndarray]:
    """One sub-env per seed, reset with those seeds; returns the env and the first observations."""
    envs = SyncVectorEnv([lambda: make(env_cfg) for _ in seeds], autoreset_mode=AutoresetMode.SAME_STEP)
    obs, _ = envs.reset(seed=list(seeds))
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
    """(sub-env index, return, length) of every game that ended in this step."""
    fin = info.get("final_info", {})
    if "episode" not in fin:
        return []
    ep, mask = fin["episode"], fin["_episode"]
    return [(int(i), float(ep["r"][i]), int(ep["l"][i])) for i in np.flatnonzero(mask)]


# --- saving and restoring the simulator (the estimation-bias measurement) ----------------------
def restorable(family: str) -> bool:
    """Whether the family's simulator state can be saved and restored (the bias measurement)."""
    return family in ("mujoco", "classic")


def get_state(env: gym.Env) -> np.ndarray:
    """The simulator state: MuJoCo's integration state (qpos, qvel, actuator activations, the
    solver's warm start, time: with the warm start a restored contact step is bit-exact, with
    qpos/qvel alone it is not), or a classic-control env's ``state``."""
    u = env.unwrapped
    if hasattr(u, "data") and hasattr(u, "model"):
        state = np.empty(mujoco.mj_stateSize(u.model, MJ_STATE))
        mujoco.mj_getState(u.model, u.data, state, MJ_STATE)
        return state
    return np.array(u.state, dtype=np.float64)


def set_state(env: gym.Env, state: np.ndarray) -> None:
    u = env.unwrapped
    if hasattr(u, "data") and hasattr(u, "model"):
        mujoco.mj_setState(u.model, u.data, state, MJ_STATE)
        mujoco.mj_forward(u.model, u.data)  # positions of bodies, as gymnasium's set_state leaves them
    else:
        u.state = state.copy()
        if hasattr(u, "steps_beyond_terminated"):  # CartPole's "stepped after the end" guard
            u.steps_beyond_terminated = None


def states(vec: gym.vector.VectorEnv) -> list[np.ndarray]:
    """The simulator state of every sub-env of a vector env, in order."""
    return [get_state(env) for env in vec.envs]
