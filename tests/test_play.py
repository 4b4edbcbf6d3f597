"""Using what was trained (asymq/play.py): the play command, videos, load_policy, train_from,
record_episode, a packed member played alone, and bad input."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

import asymq
from asymq import envs, seeding
from asymq.config import compose
from asymq.evaluation import play_episodes
from asymq.play import load_policy, main
from asymq.video import record_episode
from asymq.build import build_loss, make_agent
from asymq.config import ConfigError
from asymq.rundir import FinishedRun, population
from asymq.train import train
from conftest import summary, wandb_records

pytestmark = pytest.mark.xdist_group("play")  # one worker trains the runs below once
TINY = ["debug=tiny", "total_steps=400", "eval_every=200", "device=cpu"]
RUNS = {"ddpg": ["env=pendulum", "algo=ddpg", "loss=smse"], "dqn": ["env=cartpole", "algo=dqn", "loss=smse"]}


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("play")
    out = {}
    for name, overrides in RUNS.items():
        out[name] = root / name
        final = asymq.train_from([*overrides, *TINY], run_dir=out[name])
        assert final is not None and final == summary(out[name])["final_eval_return"]
    return out


def play_cli(*args: str, env: dict | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "WANDB_MODE": "disabled", **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "asymq.play", *map(str, args)], capture_output=True, text=True, env=env, timeout=timeout
    )


def episode_returns(stdout: str) -> list[float]:
    return [float(x) for x in re.findall(r"^  episode \d+: (\S+) in", stdout, re.M)]


def play_with(policy, seed: int, episodes: int) -> np.ndarray:
    """The play command's episodes with a load_policy callable: a batch of observations per step."""
    env_list = [policy.make_env() for _ in range(episodes)]
    obs = np.stack([e.reset(seed=seeding.env_seed(seed, "eval", i))[0] for i, e in enumerate(env_list)])
    returns, active = np.zeros(episodes), np.ones(episodes, bool)
    while active.any():
        actions = policy(obs)
        for i in np.flatnonzero(active):
            obs[i], r, terminated, truncated, _ = env_list[i].step(actions[i])
            returns[i] += r
            active[i] = not (terminated or truncated)
    return returns


def test_import_asymq_loads_neither_torch_nor_mujoco():
    code = (
        "import sys, asymq; assert callable(asymq.train_from); "
        "assert not {'torch', 'mujoco', 'hydra'} & set(sys.modules), sorted(sys.modules); "
        "assert callable(asymq.load_policy) and 'torch' in sys.modules"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr


def test_train_from_writes_what_the_cli_writes(runs):
    for name, run in runs.items():
        assert (run / "model.pt").exists() and summary(run)["status"] == "finished"
        for f in ("config.yaml", "overrides.yaml", "hydra.yaml"):
            assert (run / ".hydra" / f).exists(), f
        assert (run / ".hydra" / "overrides.yaml").read_text().split() == [
            t for o in RUNS[name] + TINY for t in ("-", o)
        ]


@pytest.mark.slow
@pytest.mark.parametrize("name", list(RUNS))
def test_play_command_replays_the_runs_last_evaluation(runs, name):
    """Default seed = the run's: the same episodes, batched alike, so the same returns exactly."""
    out = play_cli(runs[name], "episodes=2")
    assert out.returncode == 0, out.stderr
    lines = [line for line in out.stdout.splitlines() if "return" in line]
    assert len(lines) == 1 and lines[0].startswith("return ")
    mean = float(lines[0].split()[1])
    assert mean == round(summary(runs[name])["final_eval_return"], 3)
    import pandas as pd

    last = pd.read_csv(runs[name] / "eval.csv").iloc[-1]
    assert sorted(episode_returns(out.stdout)) == [round(last.return_min, 6), round(last.return_max, 6)]


@pytest.mark.parametrize("name", [pytest.param("ddpg", marks=pytest.mark.slow), "dqn"])
def test_load_policy_acts_in_bounds_and_plays_like_the_command(runs, name):
    policy = load_policy(runs[name])
    env = policy.make_env()
    obs, _ = env.reset(seed=0)
    one, batch = policy(obs), policy(np.stack([obs] * 5))
    space = env.action_space
    if policy.discrete:
        assert one.shape == () and batch.shape == (5,) and np.issubdtype(batch.dtype, np.integer)
        assert 0 <= int(one) < space.n and ((0 <= batch) & (batch < space.n)).all()
    else:
        assert one.shape == space.shape and batch.shape == (5, *space.shape) and batch.dtype == np.float32
        assert ((space.low <= batch) & (batch <= space.high)).all() and space.contains(one)
    with pytest.raises(ValueError, match="this policy takes"):
        policy(np.zeros((3, 7)))
    out = play_cli(runs[name], "episodes=3", "seed=7")
    assert out.returncode == 0, out.stderr
    mine = play_with(load_policy(runs[name], seed=7), seed=7, episodes=3)
    assert [round(r, 6) for r in mine] == episode_returns(out.stdout)


@pytest.mark.slow
def test_video_true_writes_decodable_mp4s_and_plays_the_same_episodes(runs):
    import imageio.v2 as imageio

    plain = play_cli(runs["ddpg"], "episodes=2", "seed=3")
    video = play_cli(runs["ddpg"], "episodes=2", "seed=3", "video=true")
    assert plain.returncode == video.returncode == 0, video.stderr
    assert episode_returns(plain.stdout) == episode_returns(video.stdout)  # rendering changes nothing
    for i in range(2):
        path = runs["ddpg"] / "videos" / f"play_s3_ep{i}.mp4"
        assert str(path) in video.stdout
        reader = imageio.get_reader(path)
        assert reader.count_frames() == 201 and reader.get_data(0).shape == (500, 500, 3)  # reset + 200 steps


@pytest.mark.parametrize(
    "overrides",
    [
        pytest.param(["env=cartpole", "algo=dqn"], id="classic"),
        pytest.param(["env=minatar_breakout", "algo=dqn"], id="minatar", marks=pytest.mark.slow),
        pytest.param(
            ["env=atari_breakout", "algo=dqn", "env.max_episode_steps=200"], id="atari", marks=pytest.mark.slow
        ),
        pytest.param(["env=hopper", "algo=td3"], id="mujoco", marks=pytest.mark.slow),
    ],
)
def test_record_episode_of_one_member_of_a_population(tmp_path, overrides):
    """Member 1 of an untrained two-member agent: the video holds its whole episode (reset + one
    frame per step, the episode a lone run with its seed plays), and the agent's random streams
    are as they were."""
    import imageio.v2 as imageio

    cfg = compose([*overrides, "device=cpu"])
    spec = envs.spec_of(cfg.env)
    pack = make_agent(cfg, spec, build_loss([cfg.loss] * 2), [1, 2], torch.device("cpu"))
    lone = make_agent(cfg, spec, build_loss([cfg.loss]), [2], torch.device("cpu"))
    before = {k: seeding.get_states(g) for k, g in pack.gen_streams.items()}
    path = record_episode(pack, cfg.env, tmp_path / "sub" / "ep.mp4", seed=2, member=1)
    assert path == tmp_path / "sub" / "ep.mp4"
    assert all(torch.equal(before[k], seeding.get_states(g)) for k, g in pack.gen_streams.items())
    returns, lengths = play_episodes(lone, [envs.make(cfg.env, train=False)], [seeding.env_seed(2, "eval", 0)])
    packed_returns, _ = play_episodes(pack, [envs.make(cfg.env, train=False)], [seeding.env_seed(2, "eval", 0)], 1)
    assert packed_returns.tolist() == returns.tolist()
    reader = imageio.get_reader(path)
    frame = reader.get_data(0)
    assert reader.count_frames() == lengths[0] + 1 and frame.ndim == 3 and frame.shape[2] == 3 and frame.max() > 0


def test_an_env_that_cannot_render_says_so_in_one_sentence(tmp_path, monkeypatch):
    cfg = compose(["env=hopper", "algo=ddpg", "device=cpu"])
    agent = make_agent(cfg, envs.spec_of(cfg.env), build_loss([cfg.loss]), [1], torch.device("cpu"))
    monkeypatch.setenv("MUJOCO_GL", "no_such_backend")
    with pytest.raises(
        ConfigError,
        match=r"cannot render Hopper-v4 offscreen \(.*\); MuJoCo renders offscreen "
        r"through MUJOCO_GL \(here no_such_backend\)",
    ):
        record_episode(agent, cfg.env, tmp_path / "ep.mp4", seed=1)
    assert not (tmp_path / "ep.mp4").exists()


@pytest.mark.slow
def test_train_from_resolves_hydra_interpolations(tmp_path):
    final = asymq.train_from(["env=pendulum", "+note=${hydra:runtime.output_dir}", *TINY], run_dir=tmp_path / "h")
    assert final == summary(tmp_path / "h")["final_eval_return"]
    assert OmegaConf.load(tmp_path / "h" / ".hydra" / "config.yaml").note == str(tmp_path / "h")
    with pytest.raises(FinishedRun):
        asymq.train_from(["env=pendulum", "+note=${hydra:runtime.output_dir}", *TINY], run_dir=tmp_path / "h")


@pytest.mark.parametrize(
    "overrides, sentence",
    [
        (["env=hoper"], "env=hoper names no env config (did you mean env=hopper?)"),
        (["totl_steps=5"], "totl_steps is not a key of the config (did you mean total_steps?)"),
        (["loss=mse", "loss.T=5"], "loss=mse has no keys; remove loss.T."),
    ],
)
def test_train_from_refuses_bad_overrides_as_the_cli_does(tmp_path, overrides, sentence):
    with pytest.raises(ConfigError, match=re.escape(sentence)):
        asymq.train_from(overrides, run_dir=tmp_path / "run")
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_a_packed_member_plays_like_its_lone_run(tmp_path):
    cfgs = [compose(["env=pendulum", "algo=ddpg", "loss=smse", f"seed={s}", *TINY]) for s in (1, 2)]
    train(population(cfgs, [tmp_path / "m1", tmp_path / "m2"]))
    train(population([cfgs[1]], [tmp_path / "lone"]))
    packed, lone = (torch.load(tmp_path / d / "model.pt", weights_only=True) for d in ("m2", "lone"))
    assert packed.keys() == lone.keys() and all(torch.equal(packed[k], lone[k]) for k in packed)
    a, b = (play_with(load_policy(tmp_path / d), seed=5, episodes=2) for d in ("m2", "lone"))
    assert a.tolist() == b.tolist()
    out = play_cli(tmp_path / "m2", "episodes=2", "seed=5")
    assert out.returncode == 0 and episode_returns(out.stdout) == [round(r, 6) for r in b]


@pytest.mark.parametrize(
    "case, words",
    [
        ("missing", "no run directory at"),
        ("not_a_run", "not an asymq run directory"),
        ("no_model", "has no model.pt"),
        ("damaged_model", "model.pt cannot be read (damaged or cut short"),
        ("unknown_key", "unknown key speed; the keys are episodes"),
        ("zero_episodes", "episodes must be a whole number >= 1"),
        ("bad_video", "video must be true or false"),
        ("keys_first", "the run directory comes first"),
        ("sweep_dir", "pass one of the run directories inside it"),
    ],
)
def test_bad_input_is_one_sentence_and_exit_2(runs, tmp_path, capsys, case, words):
    run = runs["ddpg"]
    if case == "no_model":
        shutil.copytree(run, tmp_path / "copy", ignore=shutil.ignore_patterns("model.pt", "videos", "wandb"))
    if case == "damaged_model":
        shutil.copytree(run, tmp_path / "copy", ignore=shutil.ignore_patterns("videos", "wandb"))
        (tmp_path / "copy" / "model.pt").write_bytes(b"\x80\xc0" + bytes(498))  # torch warns, then fails
    argv = {
        "missing": [tmp_path / "nope"],
        "not_a_run": [tmp_path],
        "no_model": [tmp_path / "copy"],
        "damaged_model": [tmp_path / "copy"],
        "unknown_key": [run, "speed=2"],
        "zero_episodes": [run, "episodes=0"],
        "bad_video": [run, "video=maybe"],
        "keys_first": ["episodes=3", run],
        "sweep_dir": [run.parent],
    }[case]
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and words in err, err


@pytest.mark.slow
def test_bad_input_from_the_shell_has_no_traceback(tmp_path):
    out = play_cli(tmp_path / "nope", "episodes=2")
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr and "no run directory at" in out.stderr


@pytest.mark.slow
def test_videos_go_to_the_runs_wandb_run_offline(runs):
    run = runs["dqn"]
    out = play_cli(run, "episodes=1", "video=true", "wandb=offline", env={"WANDB_MODE": "offline"})
    assert out.returncode == 0, out.stderr
    keys = {
        i.key or "/".join(i.nested_key) for r in wandb_records(run) if r.HasField("history") for i in r.history.item
    }
    assert {"play/return", "play/video/_type", "play/video/path"} <= keys, keys
    import hashlib

    ids = {r.run.run_id for r in wandb_records(run) if r.HasField("run")}
    assert ids == {hashlib.sha1(str(run.resolve()).encode()).hexdigest()[:16]}


@pytest.mark.slow
def test_eval_video_every_records_evaluations_into_wandb_and_changes_nothing_else(tmp_path):
    """eval_video_every=2: every second evaluation's episode 0 becomes videos/eval_<step>.mp4 and a
    W&B video row; train.csv and eval.csv are those of the same run without videos."""
    import imageio.v2 as imageio
    import pandas as pd

    from asymq.recorder import TIMING_COLUMNS, wandb_history

    base = [*RUNS["ddpg"], *TINY, "total_steps=600"]
    plain, filmed = tmp_path / "plain", tmp_path / "filmed"
    asymq.train_from(base, run_dir=plain)
    asymq.train_from([*base, "eval_video_every=2", "wandb.mode=offline"], run_dir=filmed)
    assert sorted(p.name for p in (filmed / "videos").glob("*.mp4")) == ["eval_400.mp4"]  # evaluations 2 (400 steps)
    assert imageio.get_reader(filmed / "videos" / "eval_400.mp4").count_frames() > 0
    videos = [r for r in wandb_history(filmed) if "video/eval/_type" in r]
    assert [(r["step"], r["video/eval/_type"]) for r in videos] == [(400, "video-file")]
    for name in ("train.csv", "eval.csv"):
        a, b = (pd.read_csv(d / name).drop(columns=list(TIMING_COLUMNS), errors="ignore") for d in (plain, filmed))
        pd.testing.assert_frame_equal(a, b)
