"""Faults a new user meets, each ending in one sentence or coping without a word lost: a run that
diverges at an evaluation step, bad values inside a sweep (checked before any job trains), a sweep
of no jobs, sweep names past the file-system limit, and a string where train_from takes a list."""

from __future__ import annotations

from pathlib import Path

import pytest

import asymq
from asymq.config import NAME_BYTES, short_dirname
from asymq.config import ConfigError
from conftest import cli, summary


@pytest.mark.slow
def test_a_run_that_diverges_at_an_evaluation_step_fails_in_its_summary(tmp_path):
    """lr=1e30 makes the critic's loss infinite before the first evaluation: the evaluation finds no
    member left alive, the run ends as failed (not with a traceback), and train_from returns None."""
    run = tmp_path / "div"
    assert asymq.train_from(["debug=tiny", "algo.lr=1e30"], run_dir=run) is None
    s = summary(run)
    assert s["status"] == "failed" and "critic loss became NaN or infinite" in s["error"]
    assert not (run / "model.pt").exists()


@pytest.mark.slow
def test_a_bad_value_inside_a_sweep_is_refused_before_any_job_trains(tmp_path):
    out = cli(
        "-m", f"hydra.sweep.dir={tmp_path / 'sw'}", "debug=tiny", "loss=smse", "loss.T=3,0", cwd=tmp_path, timeout=120
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "error: job #1 (debug=tiny loss=smse loss.T=0): loss.T must be nonzero" in out.stderr
    assert not list(tmp_path.glob("sw/**/train.csv"))  # T = 3, the good job, did not train either


def test_a_sweep_of_no_jobs_says_so(tmp_path):
    out = cli("-m", f"hydra.sweep.dir={tmp_path / 'sw'}", "debug=tiny", "seed=range(1,1)", cwd=tmp_path, timeout=120)
    assert out.returncode == 2 and "this sweep has no jobs" in out.stderr and "seed=range(1,1)" in out.stderr


def test_long_run_dir_names_are_cut_with_a_stable_hash():
    short = "algo.gamma=0.99,seed=1"
    assert short_dirname(short) == short
    long = ",".join(f"algo.key{i}=value{i}" for i in range(40))
    cut = short_dirname(long)
    assert len(cut.encode()) <= NAME_BYTES < len(long) and cut.startswith("algo.key0=value0")
    assert short_dirname(long) == cut and short_dirname(long + "x") != cut  # the same overrides, the same dir
    accented = "loss.name=" + "é" * 150  # multi-byte: cut on a character, within the byte limit
    assert len(short_dirname(accented).encode()) <= NAME_BYTES


@pytest.mark.slow
def test_a_sweep_with_many_overrides_trains_under_the_name_limit_and_keeps_them_all(tmp_path):
    many = [
        "algo.batch_size=64",
        "algo.buffer_size=100000",
        "algo.exploration_noise=0.1",
        "algo.gamma=0.99",
        "algo.hidden=[64,64]",
        "algo.policy_frequency=2",
        "bias.pairs=1000",
        "bias.transitions=1000",
        "checkpoint_every=50000",
        "eval_episodes=1",
        "log_every=100",
        "loss.clip=3",
        "precision=fp32",
        "loss=smse",
        "loss.T=3",
        "seed=1",
    ]
    out = cli("-m", f"hydra.sweep.dir={tmp_path / 'sw'}", "debug=tiny", *many, cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    [run] = [p.parent for p in (tmp_path / "sw").glob("*/summary.json")]
    assert len(run.name.encode()) <= NAME_BYTES and summary(run)["status"] == "finished"
    saved = (run / ".hydra" / "overrides.yaml").read_text()
    assert all(o in saved for o in many)  # every override, in full


def test_train_from_refuses_a_string_in_one_sentence(tmp_path):
    with pytest.raises(
        ConfigError,
        match=r"train_from takes a list of overrides, not one string: write "
        r"train_from\(\['env=pendulum'\]\)",
    ):
        asymq.train_from("env=pendulum", run_dir=Path(tmp_path) / "r")


@pytest.fixture(scope="module")
def finished_tiny(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("tiny") / "run"
    assert asymq.train_from(["debug=tiny"], run_dir=run) is not None
    return run


@pytest.mark.slow
def test_play_refuses_a_negative_seed_and_a_run_still_training_in_one_sentence(finished_tiny):
    from asymq.play import load_run
    from asymq.rundir import lock_run_dir, unlock_run_dir

    with pytest.raises(ConfigError, match=r"seed must be a whole number >= 0 \(got -3\)"):
        load_run(finished_tiny, seed=-3)
    lock = lock_run_dir(finished_tiny)  # as a training process holds it
    try:
        with pytest.raises(ConfigError, match="is still training"):
            load_run(finished_tiny)
    finally:
        unlock_run_dir(lock)
    load_run(finished_tiny)  # and once the lock is gone, it plays


@pytest.fixture
def tiny_disk(tmp_path):
    """A 600 kB tmpfs: room for a tiny run's logs, not for its 1 MB model.pt (root and mount(8) needed)."""
    import subprocess

    mnt = tmp_path / "disk"
    mnt.mkdir()
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=600k", "tmpfs", str(mnt)], capture_output=True, text=True
    )
    if made.returncode != 0:
        pytest.skip(
            f"cannot mount a small tmpfs here ({made.stderr.strip() or made.returncode}): the full-disk case needs root"
        )
    yield mnt
    subprocess.run(["umount", str(mnt)], capture_output=True)


@pytest.mark.slow
def test_a_full_disk_at_the_end_fails_the_run_in_a_sentence_and_leaves_no_truncated_model(tiny_disk, tmp_path):
    run = tiny_disk / "run"
    out = cli(f"hydra.run.dir={run}", "debug=tiny", cwd=tmp_path, timeout=120)
    assert out.returncode == 1 and "Traceback" not in out.stderr + out.stdout
    s = summary(run)
    assert s["status"] == "failed" and s["error"].startswith(f"no space left on device at {run / 'model.pt'}")
    assert "rerun the same command" in s["error"]
    assert not (run / "model.pt").exists() and not list(run.glob("*.tmp"))  # nothing truncated left behind


@pytest.mark.slow
@pytest.mark.parametrize("name, text", [("summary.json", '{"status": "runn'), (".hydra/config.yaml", "seed: [1")])
def test_a_damaged_file_a_resume_reads_is_named_in_one_sentence(finished_tiny, tmp_path, name, text):
    import json
    import shutil

    run = Path(shutil.copytree(finished_tiny, tmp_path / "run"))
    s = json.loads((run / "summary.json").read_text())
    (run / "summary.json").write_text(json.dumps({**s, "status": "interrupted"}))  # a run to resume
    (run / name).write_text(text)
    with pytest.raises(ConfigError, match=rf"{run / name} is damaged"):
        asymq.train_from(["debug=tiny"], run_dir=run)
    assert (run / name).read_text() == text  # left as it was, for the user to restore


def _online(tmp_path, **env):
    import os
    import subprocess
    import sys

    clean = {k: v for k, v in os.environ.items() if not k.startswith("WANDB_") and k != "NETRC"}
    clean.update(HOME=str(tmp_path), NETRC=str(tmp_path / "no-netrc"), **env)  # no `wandb login` to find
    return subprocess.run(
        [sys.executable, "-m", "asymq", f"hydra.run.dir={tmp_path / 'run'}", "debug=tiny", "wandb.mode=online"],
        cwd=tmp_path,
        env=clean,
        capture_output=True,
        text=True,
        timeout=180,
    )


@pytest.mark.slow
def test_wandb_online_without_a_key_is_refused_before_anything_is_built(tmp_path):
    out = _online(tmp_path)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "wandb.mode=online needs a W&B API key" in out.stderr and "wandb.mode=offline" in out.stderr
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_wandb_online_with_a_key_but_no_server_gives_up_within_its_bound(tmp_path):
    """A key, and a W&B host that does not answer (a closed port on loopback): the wait is bounded by
    WANDB_INIT_TIMEOUT_S, and the sentence says how to go offline."""
    from asymq.recorder import WANDB_INIT_TIMEOUT_S

    out = _online(tmp_path, WANDB_API_KEY="a" * 40, WANDB_BASE_URL="http://127.0.0.1:9")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert (
        f"could not start a W&B run within {WANDB_INIT_TIMEOUT_S:.0f} s" in out.stderr
        and "wandb.mode=offline" in out.stderr
    )


@pytest.mark.slow
def test_packed_launcher_refuses_max_members_0_and_runs_a_job_named_twice_once(tmp_path):
    out = cli(
        "-m",
        f"hydra.sweep.dir={tmp_path / 'sw'}",
        "debug=tiny",
        "launcher=packed",
        "hydra.launcher.max_members=0",
        cwd=tmp_path,
        timeout=120,
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "hydra.launcher.max_members must be a whole number >= 1 (got 0)" in out.stderr
    twice = cli(
        "-m",
        f"hydra.sweep.dir={tmp_path / 'tw'}",
        "debug=tiny",
        "launcher=packed",
        "seed=1,1",
        cwd=tmp_path,
        timeout=120,
    )
    assert twice.returncode == 0, twice.stderr[-2000:]
    assert (
        "seed=1 is the same job twice; it runs once" in twice.stdout + twice.stderr
    )  # not "another process is training"
    assert [p.parent.name for p in (tmp_path / "tw").glob("*/summary.json")] == ["seed=1"]


def test_the_progress_bar_times_the_learning_steps_only(monkeypatch):
    """Warm-up steps are random actions, far faster than learning ones: the bar's ETA after warm-up
    counts the learning steps alone (1000 in 10 s, 8000 left: 80 s), not an average with warm-up in it."""
    import sys
    import types

    import tqdm.std

    from asymq import components

    clock = [0.0]
    monkeypatch.setattr(tqdm.std, "time", lambda: clock[0])
    monkeypatch.setattr(components.time, "time", lambda: clock[0])
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    evaluation = types.SimpleNamespace(pop=types.SimpleNamespace(run_dirs=[Path("run")]), last=None)
    bar = components.Progress(0, 10_000, 1000, evaluation)
    bar(1)
    clock[0] = 1.0
    bar(1000)  # warm-up: 1000 steps in 1 s
    clock[0] = 11.0
    bar(2000)  # learning: 1000 steps in 10 s
    assert "<01:20" in str(bar.bar)  # tqdm's "elapsed<remaining"
    bar.close()
