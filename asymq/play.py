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
env_cfg, path, seed, member)`` (asymq/video.py) records one evaluation episode of a (population)
agent.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

# first: importing asymq.video chooses MuJoCo's offscreen GL backend, before mujoco is imported
from asymq.video import render_env, video_env

import gymnasium as gym
import numpy as np
from omegaconf import DictConfig, OmegaConf

from asymq import checkpoint, envs, seeding
from asymq.agents.base import as_input, env_actions
from asymq.build import build_loss, make_agent, resolve_device, set_numerics
from asymq.config import ConfigError
from asymq.evaluation import play_episodes
from asymq.recorder import read_summary, wandb_run_id
from asymq.rundir import training_now

USAGE = (
    "usage: python -m asymq.play <run_dir> [episodes=10] [video=false] [seed=<the run's>] "
    "[device=cpu|cuda|auto] [wandb=disabled|offline|online]"
)
KEYS = ("episodes", "video", "seed", "device", "wandb")


# --- loading a run ---------------------------------------------------------------------------
def load_run(run_dir: str | Path, device: str = "cpu", seed: int | None = None):
    """The run's config (device and seed replaced), a one-member agent with its model.pt, and
    the env spec. ``seed`` seeds the agent's random streams (ε_eval's draws); default the run's.
    Raises ConfigError with one sentence naming the fix."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(
            f"no run directory at {run_dir}; pass the directory of a finished run "
            f"(the one holding model.pt and .hydra/config.yaml)."
        )
    saved = run_dir / ".hydra" / "config.yaml"
    if not saved.exists():
        inside = sorted(p.parent.parent for p in run_dir.glob("*/.hydra/config.yaml"))
        hint = (
            f"pass one of the run directories inside it, e.g. {inside[0]}"
            if inside
            else "pass a directory that asymq trained into (it holds .hydra/config.yaml and model.pt)"
        )
        raise ConfigError(f"{run_dir} is not an asymq run directory (no .hydra/config.yaml); {hint}.")
    if seed is not None and not (isinstance(seed, int) and seed >= 0):
        raise ConfigError(f"seed must be a whole number >= 0 (got {seed}); it seeds the evaluation episodes.")
    model = run_dir / "model.pt"
    if training_now(run_dir):
        raise ConfigError(
            f"{run_dir} is still training (another process holds its lock); play it once it has "
            "finished and saved model.pt."
        )
    if not model.exists():
        try:
            summary = read_summary(run_dir) or {}
        except (ValueError, OSError):  # a damaged summary.json: the status is unknown
            summary = {}
        status = summary.get("status", "unknown")
        fix = (
            f"it failed ({summary.get('error')}); train it again"
            if status == "failed"
            else "rerun its training command to finish it (it resumes from its checkpoint)"
            if checkpoint.exists(run_dir)
            else "rerun its training command to train it (there is no checkpoint to resume from)"
        )
        raise ConfigError(f"{run_dir} has no model.pt (run status: {status}): only a finished run saves one; {fix}.")
    cfg = OmegaConf.load(saved)
    cfg.device = device
    dev = resolve_device(device)
    seed = int(cfg.seed) if seed is None else int(seed)
    state, why = checkpoint.try_load(model)
    if why:
        fix = (
            "rerun its training command: it resumes from the checkpoint beside it and saves model.pt again"
            if checkpoint.exists(run_dir)
            else "move it aside and rerun its training command to train the model again"
        )
        raise ConfigError(f"{model} cannot be read ({why}); {fix}.")
    try:
        spec = envs.spec_of(cfg.env)
        agent = make_agent(cfg, spec, build_loss([cfg.loss]), [seed], dev)
        missing, unexpected = agent.load_state_dict(state, strict=False)
    except (TypeError, KeyError, RuntimeError, ValueError, AttributeError) as err:
        raise ConfigError(
            f"{model} does not fit the agent its .hydra/config.yaml builds ({type(err).__name__}: "
            f"{str(err).splitlines()[0] if str(err) else ''}); play it with the asymq version "
            f"that trained it."
        ) from None
    if unexpected or any(not k.startswith("loss.") for k in missing):
        raise ConfigError(
            f"{model} does not fit the agent its .hydra/config.yaml builds (missing "
            f"{[k for k in missing if not k.startswith('loss.')]}, unexpected {unexpected}); "
            f"play it with the asymq version that trained it."
        )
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
            raise ValueError(
                f"observation of shape {x.shape}: this policy takes {self.observation_shape} "
                f"or a batch (n, {', '.join(map(str, self.observation_shape))})."
            )
        batch = x[None] if single else x
        action = env_actions(self.agent.act(as_input(batch[None], self.agent.device), explore=False)[0], self.discrete)
        return action[0] if single else action

    def make_env(self, render_mode: str | None = None) -> gym.Env:
        """An evaluation env of the run (whole games, unclipped rewards on Atari)."""
        return (
            render_env(self.cfg.env)
            if render_mode == "rgb_array"
            else envs.make(self.cfg.env, train=False, render_mode=render_mode)
        )


def load_policy(run_dir: str | Path, device: str = "cpu", seed: int | None = None) -> Policy:
    """The evaluation policy of the finished run in ``run_dir`` (its model.pt, rebuilt from its
    .hydra/config.yaml) as a callable obs → action (see Policy). ``seed`` seeds ε_eval's draws
    (default: the run's seed). A member of a packed run loads from its own run directory."""
    return Policy(*load_run(run_dir, device, seed))


# --- W&B ---------------------------------------------------------------------------------------
def log_to_wandb(run_dir: Path, cfg: DictConfig, mode: str, returns: np.ndarray, videos: list[Path]) -> None:
    """The videos (``play/video``) and returns into the run's own W&B run, resumed by the id the
    Recorder gives it."""
    import wandb

    run = wandb.init(
        project=cfg.wandb.project,
        entity=cfg.wandb.get("entity"),
        mode=mode,
        dir=str(run_dir),
        id=wandb_run_id(run_dir),
        resume="allow",
        reinit="create_new",
        settings=wandb.Settings(console="off", quiet=True),
    )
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
            raise ConfigError(
                f"{arg} is not a key=value pair (one run directory, then keys {', '.join(KEYS)}); {USAGE}."
            )
        if key not in KEYS:
            raise ConfigError(f"unknown key {key}; the keys are {', '.join(KEYS)}.")
        opts[key] = value
    try:
        opts["episodes"] = int(opts["episodes"])
        opts["seed"] = None if opts["seed"] is None else int(opts["seed"])
    except ValueError:
        raise ConfigError(
            f"episodes and seed must be whole numbers (got episodes={opts['episodes']}, seed={opts['seed']})."
        ) from None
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


def play(
    run_dir: Path,
    episodes: int = 10,
    video: bool = False,
    seed: int | None = None,
    device: str = "cpu",
    wandb: str | None = None,
) -> np.ndarray:
    """The command's work: prints one line per episode and the mean ± std return; returns the returns."""
    cfg, agent, _ = load_run(run_dir, device, seed)
    set_numerics(cfg, agent.device)  # the run's threads and denormal flushing: its evaluation's numbers
    seed = int(cfg.seed) if seed is None else seed
    seeds = [seeding.env_seed(seed, "eval", i) for i in range(episodes)]
    videos = [run_dir / "videos" / f"play_s{seed}_ep{i}.mp4" for i in range(episodes)] if video else []
    print(
        f"playing {run_dir}: {cfg.env.id}, {cfg.algo.name}+{cfg.loss.name}, {episodes} episode(s), "
        f"seed {seed}, {agent.device}",
        flush=True,
    )
    env_list = (
        [video_env(cfg.env, p) for p in videos] if video else [envs.make(cfg.env, train=False) for _ in range(episodes)]
    )
    try:
        returns, lengths = play_episodes(agent, env_list, seeds)
    finally:
        for env in env_list:
            env.close()  # ends each video's file
    for i, (ret, length) in enumerate(zip(returns, lengths)):
        print(f"  episode {i}: {ret:.6f} in {length} steps" + (f", video {videos[i]}" if video else ""))
    print(
        f"return {returns.mean():.3f} ± {returns.std():.3f} over {episodes} episode(s) "
        f"(min {returns.min():.3f}, max {returns.max():.3f}, mean length {lengths.mean():.1f})",
        flush=True,
    )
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
