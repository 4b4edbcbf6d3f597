"""Shared helpers: compose short pendulum runs and train them in-process or through the CLI."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from asymq.config import compose
from asymq.recorder import TIMING_COLUMNS, read_summary

os.environ.setdefault("WANDB_MODE", "disabled")
SHORT = ["debug=tiny"]  # conf/debug/tiny.yaml: Pendulum, 500 steps, evaluations at 250 and 500
# The tests' continuous-control networks: 64-64, not the paper's 256-256. What the tests check (the
# equations, the files, resume, member independence) does not depend on the width, and a 64-wide
# update costs a fraction of a 256-wide one. Golden runs and
# the benchmarks keep the paper's networks.
SMALL_NETS = "algo.hidden=[64,64]"


def short_cfg(*overrides: str):
    """A debug=tiny run with ``overrides``; actor-critic agents get SMALL_NETS unless ``overrides``
    name algo.hidden (DQN and DoubleDQN keep their env family's networks)."""
    cfg = compose([*SHORT, *overrides])
    if cfg.algo.name in ("dqn", "double_dqn") or any("algo.hidden=" in o for o in overrides):
        return cfg
    return compose([*SHORT, SMALL_NETS, *overrides])


def cli(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m asymq args...`` in ``cwd``."""
    env = {**os.environ, "WANDB_MODE": "disabled", "PYTHONUNBUFFERED": "1"}
    return subprocess.run(
        [sys.executable, "-m", "asymq", *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )


def without_timing(path: Path) -> pd.DataFrame:
    df = pd.read_csv(path)
    return df.drop(columns=[c for c in TIMING_COLUMNS if c in df.columns])


def summary(run_dir: Path) -> dict:
    s = read_summary(run_dir)
    assert s is not None, f"no summary.json in {run_dir}"
    return s


@pytest.fixture
def tmp_run(tmp_path: Path) -> Path:
    return tmp_path / "run"


def wandb_records(run_dir: Path) -> list:
    """The records of a run directory's W&B runs (asymq's own reader of the .wandb files)."""
    from asymq.recorder import wandb_records as read

    return read(run_dir)


REPO = Path(__file__).parents[1]


@pytest.fixture(scope="module")
def slurm():
    """The local SLURM cluster of test_slurm.py and test_packing.py (scripts/local_slurm.sh): started
    or reconfigured for the module, stopped afterwards unless it was already up."""
    running = shutil.which("sinfo") and subprocess.run(["sinfo", "-h"], capture_output=True).returncode == 0
    try:
        out = subprocess.run(
            [str(REPO / "scripts" / "local_slurm.sh"), "start"], capture_output=True, text=True, timeout=600
        )
        failed = out.returncode != 0 and f"SLURM could not start here: {(out.stderr or out.stdout).strip()[-300:]}"
    except (OSError, subprocess.TimeoutExpired) as err:
        failed = f"SLURM could not start here: {err}"
    if failed:
        if os.environ.get("ASYMQ_REQUIRE_SLURM") == "1":
            pytest.fail(failed)
        pytest.skip(failed)
    yield
    if not running:
        subprocess.run([str(REPO / "scripts" / "local_slurm.sh"), "stop"], capture_output=True)
