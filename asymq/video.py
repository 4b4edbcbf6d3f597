"""Videos of evaluation episodes: an evaluation env that renders RGB frames offscreen, written
frame by frame to an mp4, and ``record_episode``, which plays one evaluation episode of one member
of a population into a file (during training: components.Evaluation; afterwards: asymq.play).

Importing this module chooses MuJoCo's offscreen OpenGL backend, which must happen before mujoco
is first imported; asymq.play imports it first for that reason.
"""

from __future__ import annotations

import ctypes.util
import gc
import os
import sys
import warnings
from pathlib import Path
from typing import Any


def _offscreen_gl() -> str | None:
    """MuJoCo's offscreen OpenGL backend, chosen before mujoco is imported (asymq.envs imports
    it): EGL where libEGL is found, else OSMesa; a MUJOCO_GL already set wins."""
    if "MUJOCO_GL" not in os.environ:
        for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
            if ctypes.util.find_library(lib):
                os.environ["MUJOCO_GL"] = backend
                break
    return os.environ.get("MUJOCO_GL")


_offscreen_gl()
for _key in ("SDL_VIDEODRIVER", "SDL_AUDIODRIVER"):  # classic control draws with pygame: no window, no sound
    os.environ.setdefault(_key, "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import gymnasium as gym  # noqa: E402 - after the backend is chosen
import numpy as np  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from asymq import envs, seeding  # noqa: E402
from asymq.config import ConfigError  # noqa: E402
from asymq.evaluation import play_episodes  # noqa: E402

VIDEO_FPS = {"atari": 15, "minatar": 15}  # Atari: 60 frames/s shown every 4th (frame skip); else the env's


# --- videos ----------------------------------------------------------------------------------
class MinAtarFrames(gym.Wrapper):
    """RGB frames of a MinAtar game (MinAtar's own rgb_array needs seaborn): each of the C
    object channels gets a colour of matplotlib's cubehelix (MinAtar's palette), the background
    black, every cell ``scale`` × ``scale`` pixels."""

    def __init__(self, env: gym.Env, scale: int = 16) -> None:
        super().__init__(env)
        from matplotlib import colormaps

        channels = env.observation_space.shape[-1]
        colours = colormaps["cubehelix"](np.linspace(0, 1, channels + 2)[1:-1])[:, :3]
        self.palette = (np.vstack([np.zeros(3), colours]) * 255).round().astype(np.uint8)
        self.scale = scale

    def render(self) -> np.ndarray:
        state = self.env.unwrapped.game.state()
        index = np.amax(state * np.arange(1, state.shape[-1] + 1), axis=2)
        return self.palette[index].repeat(self.scale, 0).repeat(self.scale, 1)


class Mp4(gym.wrappers.RecordVideo):
    """gymnasium's RecordVideo for one episode into ``path``, each frame written to the mp4 as
    it comes (imageio-ffmpeg, H.264) instead of held in memory until the episode ends: a full
    Atari game or ten 1000-step MuJoCo episodes played side by side stay small."""

    def __init__(self, env: gym.Env, path: Path, fps: int | None = None) -> None:
        with warnings.catch_warnings():  # "Overwriting existing videos at <folder>": one file each
            warnings.simplefilter("ignore")
            super().__init__(env, str(path.parent), episode_trigger=lambda i: i == 0, fps=fps, disable_logger=True)
        self.path, self.frames, self._writer = path, 0, None

    def _capture_frame(self) -> None:
        frame = self.env.render()
        if isinstance(frame, list):
            frame = frame[-1] if frame else None
        if not isinstance(frame, np.ndarray):
            raise RuntimeError(f"render() returned {type(frame).__name__}, not an RGB frame")
        if self._writer is None:
            import imageio.v2 as imageio

            # macro_block_size 2: H.264 in yuv420p wants even sides; others are padded up by one pixel
            self._writer = imageio.get_writer(
                self.path, fps=self.frames_per_sec, codec="libx264", macro_block_size=2, ffmpeg_log_level="error"
            )
        self._writer.append_data(np.ascontiguousarray(frame))
        self.frames += 1

    def stop_recording(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        self.recording, self._video_name = False, None


RENDER_FIX = {
    "mujoco": "MuJoCo renders offscreen through MUJOCO_GL (here {gl}): install EGL (apt-get install libegl1) "
    "or OSMesa (apt-get install libosmesa6) and set MUJOCO_GL=egl or MUJOCO_GL=osmesa",
    "classic": "classic control renders with pygame: pip install pygame",
    "minatar": "MinAtar frames are drawn with matplotlib: pip install matplotlib",
    "atari": "the ALE renders its own frames: reinstall ale-py",
}


def render_env(env_cfg: DictConfig) -> gym.Env:
    """An evaluation env that renders RGB frames, checked to render once (ConfigError if not)."""
    hook, problem = sys.unraisablehook, ""
    sys.unraisablehook = lambda _: None  # a failed GL backend's half-built objects complain as they go
    try:
        try:
            env = envs.make(env_cfg, train=False, render_mode="rgb_array")
            if env_cfg.family == "minatar":
                env = MinAtarFrames(env)
            env.reset(seed=0)
            frame = env.render()
            if not (isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.shape[-1] == 3):
                raise RuntimeError(f"render() returned {type(frame).__name__}, not an RGB frame")
            return env
        except Exception as err:  # noqa: BLE001  (any backend failure becomes one sentence)
            text = str(err).strip()
            problem = f"{type(err).__name__}: {text.splitlines()[0] if text else 'no message'}"
        env = None
        gc.collect()
    finally:
        sys.unraisablehook = hook
    fix = RENDER_FIX.get(str(env_cfg.family), "").format(gl=os.environ.get("MUJOCO_GL", "unset"))
    raise ConfigError(f"cannot render {env_cfg.id} offscreen ({problem}); {fix}.")


def video_env(env_cfg: DictConfig, path: Path) -> Mp4:
    """An evaluation env whose next episode is written to the mp4 ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    env = render_env(env_cfg)
    try:
        return Mp4(env, path, VIDEO_FPS.get(str(env_cfg.family)))
    except gym.error.DependencyNotInstalled as err:
        env.close()
        raise ConfigError(
            f"videos need gymnasium's RecordVideo, which needs moviepy ({err}); pip install moviepy."
        ) from None


def record_episode(agent: Any, env_cfg: DictConfig, path: Path, seed: int, member: int = 0) -> Path:
    """Play one evaluation episode of member ``member`` of ``agent`` (a population of any size)
    with the evaluation policy and write it as an mp4 to ``path``; returns ``path``. ``seed`` is
    the member's seed: the episode is its evaluation episode 0 (reset seed
    ``seeding.env_seed(seed, "eval", 0)``). The agent's random streams (ε_eval's draws) are left
    as they were, so recording during training changes nothing else the run does."""
    path = Path(path)
    streams = {k: seeding.get_states(g) for k, g in agent.gen_streams.items()}
    env = video_env(env_cfg, path)
    try:
        play_episodes(agent, [env], [seeding.env_seed(int(seed), "eval", 0)], member)
    finally:
        env.close()
        for k, g in agent.gen_streams.items():
            seeding.set_states(g, streams[k])
    return path
