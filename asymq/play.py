"""Using what was trained: play a finished run's policy, record it, load it.

``python -m asymq.play <run_dir> [episodes=10] [video=true] [seed=N] [device=cpu|cuda|auto] [wandb=offline]``
rebuilds the agent from the run's ``.hydra/config.yaml``, loads its ``model.pt`` and plays
evaluation episodes with the evaluation policy (deterministic; ε_eval-greedy for DQN), printing
the mean ± std return. The episodes are the run's evaluation episodes: episode i resets with
``seeding.env_seed(seed, "eval", i)`` (``seed``: the run's own by default), all episodes step
together with one batched policy call per step, as ``asymq/evaluation.py`` does, so
``episodes=<eval_episodes>`` reproduces the run's last evaluation return exactly wherever the
evaluation policy is deterministic (continuous actions; DQN at ε_eval = 0, as on CartPole; with
ε_eval > 0 the ε draws start afresh from the seed). ``video=true`` writes one mp4 per episode
into ``<run_dir>/videos/``; with W&B on (the run's ``wandb.mode``, or ``wandb=offline``) the
videos are logged to the run's own W&B run under ``play/video``.

From Python: ``load_policy(run_dir)`` gives a callable obs → action; ``record_episode(agent,
env_cfg, path, seed, member)`` records one evaluation episode of a (population) agent, for videos
during training.
"""
from __future__ import annotations

import ctypes.util
import fcntl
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

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from omegaconf import DictConfig, OmegaConf  # noqa: E402

from asymq import checkpoint, envs, seeding  # noqa: E402
from asymq import evaluation  # noqa: E402
from asymq.agents.base import as_input, env_actions  # noqa: E402
from asymq.recorder import read_summary, wandb_run_id  # noqa: E402
from asymq.train import ConfigError, build_loss, make_agent, resolve_device, set_numerics  # noqa: E402

USAGE = ("usage: python -m asymq.play <run_dir> [episodes=10] [video=false] [seed=<the run's>] "
         "[device=cpu|cuda|auto] [wandb=disabled|offline|online]")
KEYS = ("episodes", "video", "seed", "device", "wandb")
VIDEO_FPS = {"atari": 15, "minatar": 15}  # Atari: 60 frames/s shown every 4th (frame skip); else the env's


# --- loading a run ---------------------------------------------------------------------------
def training_now(run_dir: Path) -> bool:
    """Whether a process holds the run dir's training lock (asymq.train.lock_run_dir)."""
    path = Path(run_dir) / ".lock"
    if not path.exists():
        return False
    with open(path, "a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(handle, fcntl.LOCK_UN)
    return False


def load_run(run_dir: str | Path, device: str = "cpu", seed: int | None = None):
    """The run's config (device and seed replaced), a one-member agent with its model.pt, and
    the env spec. ``seed`` seeds the agent's random streams (ε_eval's draws); default the run's.
    Raises ConfigError with one sentence naming the fix."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"no run directory at {run_dir}; pass the directory of a finished run "
                          f"(the one holding model.pt and .hydra/config.yaml).")
    saved = run_dir / ".hydra" / "config.yaml"
    if not saved.exists():
        inside = sorted(p.parent.parent for p in run_dir.glob("*/.hydra/config.yaml"))
        hint = f"pass one of the run directories inside it, e.g. {inside[0]}" if inside else \
            "pass a directory that asymq trained into (it holds .hydra/config.yaml and model.pt)"
        raise ConfigError(f"{run_dir} is not an asymq run directory (no .hydra/config.yaml); {hint}.")
    if seed is not None and not (isinstance(seed, int) and seed >= 0):
        raise ConfigError(f"seed must be a whole number >= 0 (got {seed}); it seeds the evaluation episodes.")
    model = run_dir / "model.pt"
    if training_now(run_dir):
        raise ConfigError(f"{run_dir} is still training (another process holds its lock); play it once it has "
                          "finished and saved model.pt.")
    if not model.exists():
        try:
            summary = read_summary(run_dir) or {}
        except (ValueError, OSError):  # a damaged summary.json: the status is unknown
            summary = {}
        status = summary.get("status", "unknown")
        fix = (f"it failed ({summary.get('error')}); train it again" if status == "failed" else
               "rerun its training command to finish it (it resumes from its checkpoint)" if checkpoint.exists(run_dir)
               else "rerun its training command to train it (there is no checkpoint to resume from)")
        raise ConfigError(f"{run_dir} has no model.pt (run status: {status}): only a finished run saves one; {fix}.")
    cfg = OmegaConf.load(saved)
    cfg.device = device
    dev = resolve_device(device)
    seed = int(cfg.seed) if seed is None else int(seed)
    state, why = checkpoint.try_load(model)
    if why:
        fix = ("rerun its training command: it resumes from the checkpoint beside it and saves model.pt again"
               if checkpoint.exists(run_dir) else "move it aside and rerun its training command to train the model again")
        raise ConfigError(f"{model} cannot be read ({why}); {fix}.")
    try:
        spec = envs.spec_of(cfg.env)
        agent = make_agent(cfg, spec, build_loss([cfg.loss]), [seed], dev)
        missing, unexpected = agent.load_state_dict(state, strict=False)
    except (TypeError, KeyError, RuntimeError, ValueError, AttributeError) as err:
        raise ConfigError(f"{model} does not fit the agent its .hydra/config.yaml builds ({type(err).__name__}: "
                          f"{str(err).splitlines()[0] if str(err) else ''}); play it with the asymq version "
                          f"that trained it.") from None
    if unexpected or any(not k.startswith("loss.") for k in missing):
        raise ConfigError(f"{model} does not fit the agent its .hydra/config.yaml builds (missing "
                          f"{[k for k in missing if not k.startswith('loss.')]}, unexpected {unexpected}); "
                          f"play it with the asymq version that trained it.")
    agent.eval()
    return cfg, agent, spec


class Policy:
    """A trained run's evaluation policy: ``policy(obs)`` takes one observation (the env's
    observation shape) or a batch (n, *shape) as numpy and returns the action(s) as numpy: floats
    within the action bounds, or action indices (int64) for discrete envs. Discrete actions are
    ε_eval-greedy as in evaluation (``cfg.algo.eval_epsilon``; 0 on CartPole). ``make_env()``
    builds the env with the preprocessing the policy expects (Atari frame stacks, ...)."""

    def __init__(self, cfg: DictConfig, agent: Any, spec: envs.EnvSpec) -> None:
        self.cfg, self.agent, self.spec = cfg, agent, spec
        self.observation_shape, self.discrete = tuple(spec.obs_shape), bool(agent.discrete)

    def __call__(self, obs: Any) -> np.ndarray:
        x = np.asarray(obs)
        single = x.shape == self.observation_shape
        if not single and x.shape[1:] != self.observation_shape:
            raise ValueError(f"observation of shape {x.shape}: this policy takes {self.observation_shape} "
                             f"or a batch (n, {', '.join(map(str, self.observation_shape))}).")
        batch = x[None] if single else x
        action = env_actions(self.agent.act(as_input(batch[None], self.agent.device), explore=False)[0], self.discrete)
        return action[0] if single else action

    def make_env(self, render_mode: str | None = None) -> gym.Env:
        """An evaluation env of the run (whole games, unclipped rewards on Atari)."""
        return _render_env(self.cfg.env) if render_mode == "rgb_array" else \
            envs.make(self.cfg.env, train=False, render_mode=render_mode)


def load_policy(run_dir: str | Path, device: str = "cpu", seed: int | None = None) -> Policy:
    """The evaluation policy of the finished run in ``run_dir`` (its model.pt, rebuilt from its
    .hydra/config.yaml) as a callable obs → action (see Policy). ``seed`` seeds ε_eval's draws
    (default: the run's seed). A member of a packed run loads from its own run directory."""
    return Policy(*load_run(run_dir, device, seed))


# --- playing episodes ------------------------------------------------------------------------
def play_episodes(agent: Any, env_list: list[gym.Env], seeds: list[int], member: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Returns and lengths of one evaluation episode per env (reset with ``seeds``) of member
    ``member``: asymq/evaluation.py's loop, all episodes in one batched policy call per step."""
    rows = [env_list if e == member else None for e in range(agent.members)]
    returns, lengths = evaluation.play(agent, rows, [seeds] * agent.members)
    return returns[member], lengths[member]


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
            self._writer = imageio.get_writer(self.path, fps=self.frames_per_sec, codec="libx264",
                                              macro_block_size=2, ffmpeg_log_level="error")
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


def _render_env(env_cfg: DictConfig) -> gym.Env:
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
    env = _render_env(env_cfg)
    try:
        return Mp4(env, path, VIDEO_FPS.get(str(env_cfg.family)))
    except gym.error.DependencyNotInstalled as err:
        env.close()
        raise ConfigError(f"videos need gymnasium's RecordVideo, which needs moviepy ({err}); pip install moviepy.") from None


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


# --- W&B ---------------------------------------------------------------------------------------
def log_to_wandb(run_dir: Path, cfg: DictConfig, mode: str, returns: np.ndarray, videos: list[Path]) -> None:
    """The videos (``play/video``) and returns into the run's own W&B run, resumed by the id the
    Recorder gives it."""
    import wandb

    run = wandb.init(project=cfg.wandb.project, entity=cfg.wandb.get("entity"), mode=mode, dir=str(run_dir),
                     id=wandb_run_id(run_dir), resume="allow",
                     reinit="create_new", settings=wandb.Settings(console="off", quiet=True))
    for i, ret in enumerate(returns):
        row: dict[str, Any] = {"play/episode": i, "play/return": float(ret)}
        if i < len(videos):
            row["play/video"] = wandb.Video(str(videos[i]), format="mp4")
        run.log(row)
    run.summary["play/return_mean"] = float(returns.mean())
    run.finish()


# --- the command -----------------------------------------------------------------------------
def parse(argv: list[str]) -> tuple[Path, dict[str, Any]]:
    """``<run_dir> k=v ...`` → (run_dir, options); ConfigError for bad input."""
    if not argv:
        raise ConfigError(f"give the run directory to play; {USAGE}.")
    first, rest = argv[0], argv[1:]
    if "=" in first and first.split("=")[0] in KEYS and not Path(first).exists():
        raise ConfigError(f"the run directory comes first, then the keys; {USAGE}.")
    opts: dict[str, Any] = {"episodes": "10", "video": "false", "seed": None, "device": "cpu", "wandb": None}
    for arg in rest:
        key, eq, value = arg.partition("=")
        if not eq:
            raise ConfigError(f"{arg} is not a key=value pair (one run directory, then keys {', '.join(KEYS)}); {USAGE}.")
        if key not in KEYS:
            raise ConfigError(f"unknown key {key}; the keys are {', '.join(KEYS)}.")
        opts[key] = value
    try:
        opts["episodes"] = int(opts["episodes"])
        opts["seed"] = None if opts["seed"] is None else int(opts["seed"])
    except ValueError:
        raise ConfigError(f"episodes and seed must be whole numbers (got episodes={opts['episodes']}, "
                          f"seed={opts['seed']}).") from None
    if opts["episodes"] < 1:
        raise ConfigError(f"episodes must be a whole number >= 1 (got {opts['episodes']}).")
    video = str(opts["video"]).lower()
    if video not in ("true", "false", "1", "0", "yes", "no"):
        raise ConfigError(f"video must be true or false (got {opts['video']}).")
    opts["video"] = video in ("true", "1", "yes")
    if opts["wandb"] is not None and opts["wandb"] not in ("disabled", "offline", "online"):
        raise ConfigError(f"wandb must be disabled, offline or online (got {opts['wandb']}).")
    resolve_device(opts["device"])
    return Path(first), opts


def play(run_dir: Path, episodes: int = 10, video: bool = False, seed: int | None = None, device: str = "cpu",
         wandb: str | None = None) -> np.ndarray:
    """The command's work: prints one line per episode and the mean ± std return; returns the returns."""
    cfg, agent, _ = load_run(run_dir, device, seed)
    set_numerics(cfg, agent.device)  # the run's threads and denormal flushing: its evaluation's numbers
    seed = int(cfg.seed) if seed is None else seed
    seeds = [seeding.env_seed(seed, "eval", i) for i in range(episodes)]
    videos = [run_dir / "videos" / f"play_s{seed}_ep{i}.mp4" for i in range(episodes)] if video else []
    print(f"playing {run_dir}: {cfg.env.id}, {cfg.algo.name}+{cfg.loss.name}, {episodes} episode(s), "
          f"seed {seed}, {agent.device}", flush=True)
    env_list = [video_env(cfg.env, p) for p in videos] if video else \
        [envs.make(cfg.env, train=False) for _ in range(episodes)]
    try:
        returns, lengths = play_episodes(agent, env_list, seeds)
    finally:
        for env in env_list:
            env.close()  # ends each video's file
    for i, (ret, length) in enumerate(zip(returns, lengths)):
        print(f"  episode {i}: {ret:.6f} in {length} steps" + (f", video {videos[i]}" if video else ""))
    print(f"return {returns.mean():.3f} ± {returns.std():.3f} over {episodes} episode(s) "
          f"(min {returns.min():.3f}, max {returns.max():.3f}, mean length {lengths.mean():.1f})", flush=True)
    mode = wandb if wandb is not None else (str(cfg.wandb.mode) if video else "disabled")
    if mode != "disabled":
        log_to_wandb(run_dir, cfg, mode, returns, videos)
        print(f"logged {'videos and ' if video else ''}returns to W&B ({mode}) under play/ in {run_dir / 'wandb'}")
    return returns


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__.split("\n\n")[1] + "\n\n" + USAGE)
        return 0
    try:
        run_dir, opts = parse(argv)
        play(run_dir, **opts)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
