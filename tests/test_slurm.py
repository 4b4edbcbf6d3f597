"""Tier 3: a real single-node SLURM on loopback (scripts/local_slurm.sh): a sweep through
launcher=slurm, a requeue that resumes in place, a scancel that a relaunch completes.

Skipped with a reason where SLURM cannot start, unless ASYMQ_REQUIRE_SLURM=1 (set by .ci/run),
where that is a failure."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from conftest import SMALL_NETS, summary

ROOT = Path(__file__).parents[1]
pytestmark = [pytest.mark.xdist_group("slurm"), pytest.mark.slow]  # one worker owns the cluster
SHORT = ["debug=tiny", SMALL_NETS, "algo.learning_starts=300", "eval_every=1000", "eval_episodes=1"]


def sweep(sweep_dir: Path, *overrides: str) -> subprocess.Popen:
    env = {**os.environ, "WANDB_MODE": "disabled"}
    return subprocess.Popen(
        [sys.executable, "-m", "asymq", "-m", f"hydra.sweep.dir={sweep_dir}", "launcher=slurm", *SHORT, *overrides],
        cwd=sweep_dir.parent,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def run_dirs(sweep_dir: Path) -> dict[str, Path]:
    """Run directories by their seed=... part."""
    return {
        kv: p
        for p in sweep_dir.iterdir()
        if p.is_dir() and not p.name.startswith(".")
        for kv in p.name.split(",")
        if kv.startswith("seed=")
    }


def wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.time() + timeout
    while not predicate():
        assert time.time() < deadline, f"timed out waiting for {what}"
        time.sleep(0.5)


def checkpointed(run: Path) -> bool:
    s = run / "summary.json"
    return s.exists() and bool(summary(run).get("checkpoint_step"))


def every_step_once(run: Path, total: int) -> None:
    assert list(pd.read_csv(run / "train.csv").step) == list(range(100, total + 1, 100))
    assert list(pd.read_csv(run / "eval.csv").step) == list(range(1000, total + 1, 1000))


def test_sweep_of_three_jobs_finishes(slurm, tmp_path):
    d = tmp_path / "sweep"
    proc = sweep(d, "seed=1,2,3", "total_steps=1000")
    out, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, out[-3000:]
    runs = run_dirs(d)
    assert sorted(runs) == ["seed=1", "seed=2", "seed=3"]
    for run in runs.values():
        assert summary(run)["status"] == "finished" and summary(run)["slurm_job_id"]
        every_step_once(run, 1000)
        assert (run / "model.pt").exists() and (run / ".hydra" / "config.yaml").exists()


def test_requeued_job_resumes_in_its_directory(slurm, tmp_path):
    d = tmp_path / "sweep"
    d.mkdir()
    proc = sweep(d, "seed=1", "total_steps=4000", "checkpoint_every=1000")
    wait_for(lambda: "seed=1" in run_dirs(d) and checkpointed(run_dirs(d)["seed=1"]), 300, "the first checkpoint")
    run = run_dirs(d)["seed=1"]
    job = summary(run)["slurm_job_id"]
    subprocess.run(["scontrol", "requeue", job], check=True)
    wait_for(lambda: summary(run)["status"] == "interrupted", 60, "the job to stop")
    state = lambda: subprocess.run(
        ["squeue", "-h", "-j", job, "-o", "%T"], capture_output=True, text=True
    ).stdout.strip()
    wait_for(lambda: state() == "PENDING", 60, "SLURM to requeue the job")
    subprocess.run(["scontrol", "update", f"JobId={job}", "StartTime=now"], check=True)  # skip the requeue delay
    out, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, out[-3000:]
    s = summary(run)
    assert s["status"] == "finished" and s["resumed_from_step"] >= 1000 and s["slurm_job_id"] == job
    every_step_once(run, 4000)


def test_cancelled_job_is_completed_by_relaunching_the_sweep(slurm, tmp_path):
    d = tmp_path / "sweep"
    d.mkdir()
    args = ("seed=1,2", "total_steps=3000", "checkpoint_every=1000")
    proc = sweep(d, *args)
    wait_for(lambda: "seed=2" in run_dirs(d) and checkpointed(run_dirs(d)["seed=2"]), 300, "seed=2's checkpoint")
    victim = run_dirs(d)["seed=2"]
    subprocess.run(["scancel", summary(victim)["slurm_job_id"]], check=True)
    out, _ = proc.communicate(timeout=600)
    assert proc.returncode != 0  # the sweep reports the cancelled job ...
    assert summary(run_dirs(d)["seed=1"])["status"] == "finished"  # ... after its mate finished
    assert summary(victim)["status"] == "interrupted"
    before = (run_dirs(d)["seed=1"] / "train.csv").read_bytes()
    again = sweep(d, *args)
    out, _ = again.communicate(timeout=600)
    assert again.returncode == 0, out[-3000:]
    assert (run_dirs(d)["seed=1"] / "train.csv").read_bytes() == before  # skipped, not redone
    s = summary(victim)
    assert s["status"] == "finished" and s["resumed_from_step"] >= 1000
    every_step_once(victim, 3000)
