"""What a new user hits first, through the real CLI: Ctrl-C and the printed resume command,
damaged CSVs and checkpoints on resume, one sentence for bad input, and nothing left behind."""

from __future__ import annotations

import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import torch

from asymq import checkpoint
from asymq.overrides import check_output_dirs
from conftest import SMALL_NETS, cli, summary

RUN = [
    "env=pendulum",
    "algo=ddpg",
    SMALL_NETS,
    "loss=smse",
    "algo.learning_starts=300",
    "eval_every=500",
    "eval_episodes=1",
    "log_every=500",
    "total_steps=2000",
    "checkpoint_every=500",
]


def interrupt(run: Path, cwd: Path, at_checkpoint: int, *extra: str) -> subprocess.CompletedProcess:
    """Start the run, send SIGINT (Ctrl-C) once its checkpoint has reached ``at_checkpoint``."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "asymq", f"hydra.run.dir={run}", *RUN, *extra],
        cwd=cwd,
        env={**os.environ, "WANDB_MODE": "disabled"},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    deadline = time.time() + 240
    while (summary(run) if (run / "summary.json").exists() else {}).get("checkpoint_step", 0) < at_checkpoint:
        assert proc.poll() is None and time.time() < deadline, "the run ended before its checkpoint"
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, "")


@pytest.fixture(scope="module")
def stopped(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    """One run stopped by Ctrl-C after its second checkpoint (so checkpoint.prev.pt exists)."""
    cwd = tmp_path_factory.mktemp("stopped")
    out = interrupt(cwd / "run", cwd, at_checkpoint=1000)
    return cwd / "run", out


def copy_of(stopped_run: Path, tmp_path: Path) -> Path:
    run = tmp_path / "run"
    shutil.copytree(stopped_run, run)
    return run


def resume(run: Path, cwd: Path) -> subprocess.CompletedProcess:
    return cli(f"hydra.run.dir={run}", *RUN, cwd=cwd)


@pytest.mark.slow
def test_ctrl_c_ends_with_one_line_exit_130_and_the_command_that_resumes(stopped, tmp_path):
    run, out = stopped
    assert out.returncode == 130 and "Traceback" not in out.stdout, out.stdout[-3000:]
    [line] = [ln for ln in out.stdout.splitlines() if "resume with:" in ln]
    command = shlex.split(line.split("resume with: ", 1)[1])
    assert command[:3] == ["python", "-m", "asymq"] and f"hydra.run.dir={run}" in command
    assert summary(run)["status"] == "interrupted" and not (run / ".lock").exists()
    mine = copy_of(run, tmp_path)  # run the printed command (pinned to the copy): no step lost or doubled
    command = [f"hydra.run.dir={mine}" if a.startswith("hydra.run.dir=") else a for a in command]
    done = subprocess.run([sys.executable, *command[1:]], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert list(pd.read_csv(mine / "train.csv").step) == list(range(500, 2001, 500))
    assert list(pd.read_csv(mine / "eval.csv").step) == list(range(500, 2001, 500))
    assert summary(mine)["status"] == "finished" and not (mine / ".lock").exists()
    assert not any((mine / n).exists() for n in (checkpoint.FILE, checkpoint.PREVIOUS))


@pytest.mark.slow
def test_the_eta_waits_for_the_learning_phase(tmp_path):
    out = cli(
        f"hydra.run.dir={tmp_path / 'run'}", *RUN[:-2], "algo.learning_starts=1000", "total_steps=1500", cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr[-3000:]
    lines = [ln for ln in out.stdout.splitlines() if "eval return" in ln]
    assert "ETA after warm-up" in lines[0] and "ETA after warm-up" in lines[1]  # steps 500, 1000: random actions
    assert "ETA after warm-up" not in lines[2] and " min " in lines[2]


@pytest.mark.slow
@pytest.mark.parametrize(
    "damage, name",
    [
        (lambda text: text[:-30], "train.csv"),  # cut mid-row
        (lambda text: text.splitlines(True)[0], "train.csv"),  # cut to its header: rows lost
        (lambda text: text[:200], "eval.csv"),  # cut to 200 bytes
    ],
)
def test_damaged_csvs_are_restored_from_the_checkpoint(stopped, tmp_path, damage, name):
    run = copy_of(stopped[0], tmp_path)
    path = run / name
    path.write_text(damage(path.read_text()))
    out = resume(run, tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"{path} was damaged or cut short; restored" in out.stdout
    for csv_name in ("train.csv", "eval.csv"):
        assert list(pd.read_csv(run / csv_name).step) == list(range(500, 2001, 500))
    assert not pd.read_csv(run / "eval.csv").return_mean.isna().any()
    assert not pd.read_csv(run / "train.csv").critic_loss.isna().any()  # no half row of NaNs


@pytest.mark.slow
def test_a_damaged_csv_without_a_copy_in_the_checkpoint_is_refused_naming_the_file(stopped, tmp_path):
    run = copy_of(stopped[0], tmp_path)
    for name in (checkpoint.FILE, checkpoint.PREVIOUS):  # as an older asymq wrote them: no copies
        state = checkpoint.load(run / name)
        del state["files"]
        torch.save(state, run / name)
    path = run / "train.csv"
    path.write_text(path.read_text()[:-30])
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    out = resume(run, tmp_path)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert f"{path} is damaged" in out.stderr and out.stderr.strip().count("\n") == 0
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file() and p.name != "__main__.log"} == {
        k: v for k, v in before.items() if k != "__main__.log"
    }


@pytest.mark.slow
@pytest.mark.parametrize(
    "corrupt",
    [
        lambda p: p.write_bytes(os.urandom(5000)),
        lambda p: p.write_bytes(p.read_bytes()[:3000]),
        lambda p: p.write_bytes(b""),
    ],
    ids=["random bytes", "truncated", "empty"],
)
def test_a_corrupt_checkpoint_falls_back_to_the_previous_one(stopped, tmp_path, corrupt):
    run = copy_of(stopped[0], tmp_path)
    previous_step = int(checkpoint.load(run / checkpoint.PREVIOUS)["step"])
    corrupt(run / checkpoint.FILE)
    out = resume(run, tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"resuming from {checkpoint.PREVIOUS} (step {previous_step})" in out.stdout
    assert summary(run)["resumed_from_step"] == previous_step
    assert list(pd.read_csv(run / "eval.csv").step) == list(range(500, 2001, 500))


@pytest.mark.slow
@pytest.mark.parametrize(
    "previous",
    [
        os.urandom(500),
        b"\x80\xc0" + bytes(498),  # a pickle header of protocol 192: torch warns about it before failing
    ],
    ids=["random bytes", "bytes torch warns about"],
)
def test_when_no_checkpoint_loads_one_sentence_names_the_file_and_nothing_is_touched(stopped, tmp_path, previous):
    run = copy_of(stopped[0], tmp_path)
    (run / checkpoint.FILE).write_bytes(b"")
    (run / checkpoint.PREVIOUS).write_bytes(previous)
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file() and p.name != "__main__.log"}
    out = resume(run, tmp_path)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    [line] = out.stderr.strip().splitlines()
    assert str(run / checkpoint.FILE) in line and f"delete {run}" in line
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file() and p.name != "__main__.log"} == before


@pytest.mark.slow
def test_a_checkpoint_of_another_layout_is_refused_in_one_sentence(stopped, tmp_path):
    run = copy_of(stopped[0], tmp_path)
    for name in (checkpoint.FILE, checkpoint.PREVIOUS):
        state = checkpoint.load(run / name)
        torch.save({**state, "version": 99}, run / name)
    out = resume(run, tmp_path)
    assert out.returncode == 2 and "another asymq version (layout 99" in out.stderr


@pytest.mark.slow
@pytest.mark.parametrize(
    "override, words",
    [
        ("loss.T=nan", "loss.T must be a number or null (got nan)"),
        ("loss.T=abc", "loss.T must be a number or null (got abc)"),
        ("total_steps=abc", "total_steps must be a whole number >= 1 (got abc)"),
        ("seed=-1", "seed must be a whole number >= 0 (got -1)"),
        ("seed=1.5", "seed must be a whole number >= 0 (got 1.5)"),
        ("+loss.TT=3", "loss.TT is not a setting of loss=smse (its settings: T, clip)"),
        ("+algo.foo=1", "algo.foo is not a setting of algo=ddpg"),
        ("loss._target_=builtins.dict", "loss._target_=builtins.dict is not an asymq CriticLoss class"),
    ],
)
def test_bad_input_is_one_sentence_exit_2_and_leaves_nothing_that_blocks_the_rerun(override, words, tmp_path):
    run = tmp_path / "run"
    out = cli(f"hydra.run.dir={run}", *RUN, override, cwd=tmp_path, timeout=60)
    assert out.returncode == 2
    assert out.stderr.strip() == f"error: {out.stderr.strip()[7:]}" and words in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and out.stderr.strip().count("\n") == 0
    assert not (run / ".hydra").exists() and not (run / ".lock").exists()


def test_run_dirs_that_are_files_or_cannot_be_created_are_one_sentence(tmp_path):
    (tmp_path / "a_file").write_text("")
    assert "is a file, not a directory" in check_output_dirs([f"hydra.run.dir={tmp_path / 'a_file'}"])
    assert "cannot be created" in check_output_dirs([f"hydra.sweep.dir={tmp_path / 'a_file' / 'below'}"])
    assert "cannot be created" in check_output_dirs(["hydra.run.dir=/proc/asymq-test"])
    assert check_output_dirs([f"hydra.run.dir={tmp_path / 'new'}", "hydra.run.dir=out/${now:%H}"]) is None
    out = cli(f"hydra.run.dir={tmp_path / 'a_file'}", *RUN, cwd=tmp_path, timeout=60)
    assert out.returncode == 2 and "Traceback" not in out.stderr and "is a file" in out.stderr


@pytest.mark.slow
def test_a_dir_holding_only_a_failed_start_accepts_a_corrected_rerun(tmp_path):
    """A start that failed before logging anything protects nothing: the rerun with other
    settings goes ahead, with one line; a dir with logged rows still refuses."""
    run = tmp_path / "run"
    (run / ".hydra").mkdir(parents=True)
    from asymq.config import compose
    from omegaconf import OmegaConf

    OmegaConf.save(compose([*RUN, "loss.T=7"]), run / ".hydra" / "config.yaml", resolve=True)
    (run / "summary.json").write_text('{"status": "failed", "step": 0}')
    (run / "train.csv").write_text("step,episodes\n")
    out = cli(f"hydra.run.dir={run}", *RUN[:-2], "total_steps=600", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "held a start with other settings (" in out.stdout and "that logged nothing" in out.stdout
    assert summary(run)["status"] == "finished"
    again = cli(f"hydra.run.dir={run}", *RUN, "loss.T=7", cwd=tmp_path)  # now it holds a finished run
    assert again.returncode == 2
