"""Golden runs: four short training runs (RUNS) whose train.csv, eval.csv and final weights are
committed under tests/golden/, checked two ways.

Bit-exact, on a recorded CPU (test_golden_run_is_unchanged): the run must reproduce its CPU's files
exactly (timing columns aside) and its weights' sha256. Floating-point kernels differ between CPU
models, so each CPU model keeps its own files, in a folder named after it
(`intel-r-xeon-r-processor`, `amd-epyc`); on a CPU without a folder this check is skipped, saying
so. One model name can cover CPUs whose torch kernels differ (an EPYC with AVX-512 beside one
without), so model.json records torch's CPU capability (AVX2, AVX512) where it is known, and a CPU
whose capability differs from its model folder's uses the folder with the capability appended
(`amd-epyc-avx512`), or skips where that has no files. The `amd-epyc` files of the MLP runs match
on two generations of AVX2 EPYC (family 23 and family 25); the MinAtar run's (the one with
convolutions) were recorded on family 25 and have not met a family 23 yet. `amd-epyc-avx512` was
recorded on a family 25, model 17 EPYC (Zen 4: AVX-512 with bf16), whose numbers match neither the
AVX2 EPYC's nor the Xeon's; a Zen 5 (family 26, also AVX512 to torch) has not met them yet.
model.json records the CPU's family and model where /proc/cpuinfo gives them, and a mismatch on a
CPU other than the recorded one says so: at a commit whose training code a recorded CPU still
confirms, that CPU's kernels differ and it needs a folder of its own.

Within a band, on every CPU (test_golden_run_is_within_band): the same training is compared with
the files of REFERENCE (`amd-epyc`, the one folder that holds all four runs). The step columns of
train.csv and eval.csv must be equal; the returns (train.csv's `episodes` and `episode_return`,
eval.csv's `return_mean`) and the losses (`critic_loss`, `actor_loss`; NaN where the reference has
NaN: before the first update, and `actor_loss` of DQN) must lie within a relative band of the
reference's value, row by row: |x - ref| <= rtol * |ref| (a 0 stays 0). These runs are chaotic
once learning starts: a kernel's last bit changes the weights, the weights change an action, an
action changes when a Hopper falls, and from then on the CPUs see different episodes. How soon and
how far that goes depends on the run, so the band depends on the run and on the row's phase:

  * warm-up rows (step <= algo.learning_starts: random actions, no update yet): every compared
    column within WARMUP_RTOL, on every run: what happens there is the environment, the seeding and
    the untrained nets, and no CPU differs by more than rounding;
  * the first interval with updates (learning_starts < step <= learning_starts + log_every): the
    losses within the run's `first_losses`: they are means over the interval's updates, on a buffer
    that is still mostly the warm-up's (which every CPU shares), and are the most sensitive numbers
    that stay put across CPUs;
  * later rows: the losses within `losses`, eval's return_mean within `eval_returns`, and once
    updates begin train.csv's episodes and episode_return within `train_returns`.

BANDS holds those numbers per run, each with the spread it was chosen from: the largest relative
difference from REFERENCE, over the rows of the phase, among the other recorded CPUs and stand-ins
for other CPUs on an AVX2 EPYC (torch's default, unvectorised, kernels: ATEN_CPU_CAPABILITY=default;
two intra-op threads; MKL_CBWR=COMPATIBLE; oneDNN held to SSE4.1; and pairs of these). A band is
at least 5 times its spread and at least 1e-4, so that a CPU whose rounding happens not to move a
run still has room; SAC's later losses and train returns, where the episodes themselves differ
between CPUs, at least twice.
test_recorded_cpus_are_within_band checks, without training, that every recorded folder lies
within BANDS of REFERENCE: a CPU's files recorded later must fit the bands, or the bands widen, with
the evidence named beside them.

What the bands catch, measured on throwaway changes: loss.T x 1.2, algo.lr x 1.2, algo.lr x 1.01
and an off-by-one in the target's done flag (the next transition's `terminated`) each fail every
run, except that SAC passes a different initial temperature (SMSE* tunes T from the batch: T x 2
moves its first losses by 2.1e-2, inside 5e-2). The warm-up rows hold the environment, the seeding
and the random actions to rounding.

A deliberate change of behaviour rewrites the files of this CPU with

    ASYMQ_WRITE_GOLDEN=1 python -m pytest tests/test_golden.py

The band then compares with REFERENCE's files: rewrite them on an AVX2 EPYC, or point REFERENCE at
the folder just rewritten (it must hold every run). The folders of other CPUs that could not be
rewritten go: they no longer match their CPU, and test_recorded_cpus_are_within_band says so.
Write a new CPU's files only at a commit whose behaviour a recorded CPU has just confirmed, and
name that commit (it is written into model.json).
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import re
from pathlib import Path
from typing import NamedTuple

import pandas as pd
import pytest
import torch

from asymq.config import compose
from asymq.machine import cpu_id, machine
from asymq.recorder import TIMING_COLUMNS, source_commit
from asymq.rundir import population
from asymq.train import train

GOLDEN = Path(__file__).parent / "golden"
RUNS = {
    "ddpg_smse_hopper": [
        "algo=ddpg",
        "loss=smse",
        "env=hopper",
        "total_steps=2000",
        "algo.learning_starts=1000",
        "eval_every=1000",
        "eval_episodes=2",
        "log_every=500",
    ],
    "sac_s_smse_star_hopper": [
        "algo=sac_s",
        "loss=smse_star",
        "env=hopper",
        "total_steps=2000",
        "algo.learning_starts=1000",
        "eval_every=1000",
        "eval_episodes=2",
        "log_every=500",
    ],
    "dqn_smse_cartpole": [
        "algo=dqn",
        "loss=smse",
        "env=cartpole",
        "total_steps=3000",
        "algo.learning_starts=1000",
        "eval_every=1000",
        "eval_episodes=2",
        "log_every=500",
    ],
    # the convolutional torso (EnsembleConv2d) and RMSprop, on MinAtar
    "dqn_smse_minatar_breakout": [
        "algo=dqn",
        "loss=smse",
        "loss.T=20",
        "env=minatar_breakout",
        "total_steps=2000",
        "algo.learning_starts=1000",
        "eval_every=1000",
        "eval_episodes=2",
        "log_every=500",
    ],
}
FIXED = ["seed=1", "device=cpu", "checkpoint_every=100000"]
WRITE = os.environ.get("ASYMQ_WRITE_GOLDEN") == "1"
CSVS = ("train.csv", "eval.csv")
# each run's two tests on one pytest-xdist worker (--dist loadgroup), so that it trains once
# the golden runs train (about 2 minutes of both cores): the full tier's; the band check of the
# recorded folders stays in the fast tier
NAMES = [
    pytest.param(name, marks=[pytest.mark.xdist_group(f"golden-{name}"), pytest.mark.slow]) for name in sorted(RUNS)
]

REFERENCE = "amd-epyc"  # the folder the band compares with, on every CPU
RETURNS = {"train.csv": ("episodes", "episode_return"), "eval.csv": ("return_mean",)}
LOSSES = ("critic_loss", "actor_loss")
# Warm-up rows, every run and column: the largest spread is 1.2e-8 (eval return_mean at step 1000,
# torch's default kernels; the Xeon's 1.1e-8), from the untrained actor; the rest agree to the bit.
WARMUP_RTOL = 1e-6


class Band(NamedTuple):
    """Relative bands of one run's rows once updates begin (see the module's docstring)."""

    first_losses: float  # critic_loss, actor_loss of the first interval with updates
    losses: float  # critic_loss, actor_loss of the later intervals
    eval_returns: float  # eval.csv's return_mean after the first update
    train_returns: float  # train.csv's episodes and episode_return after the first update


# Each band, and after it the largest spread from REFERENCE measured in that phase of the run, among
# the other recorded CPUs and the stand-ins (module docstring), and which one it was. Bands are at
# least 5 times the spread, and at least 1e-4; SAC's later losses and train returns at least twice.
BANDS = {
    "ddpg_smse_hopper": Band(
        first_losses=1e-4,  # 1.1e-5 (default kernels; the CPUs 8.6e-8)
        losses=1e-2,  # 1.0e-3 (MKL_CBWR=COMPATIBLE; the Xeon 6.3e-4, the AVX-512 EPYC 6.2e-4)
        eval_returns=1e-4,  # 2.4e-6 (MKL_CBWR=COMPATIBLE; the Xeon 5.1e-7)
        train_returns=1e-4,
    ),  # 6.0e-7 (two threads, default kernels; the Xeon 3.8e-8): the same episodes
    "sac_s_smse_star_hopper": Band(
        first_losses=5e-2,  # 8.4e-3 (the AVX-512 EPYC's critic_loss)
        losses=0.5,  # 0.18 (the Xeon's critic_loss at step 2000)
        eval_returns=0.25,  # 0.049 (default kernels; the AVX-512 EPYC 0.020)
        train_returns=1.0,
    ),  # 0.49 (two threads, default kernels: 9 episodes where the reference has 7)
    "dqn_smse_cartpole": Band(
        first_losses=1e-4,  # 1.5e-7 (the Xeon, the AVX-512 EPYC)
        losses=1e-4,  # 2.0e-7 (the Xeon, default kernels)
        eval_returns=1e-4,  # 0: every CPU's greedy policy is the same
        train_returns=1e-4,
    ),  # 0: ε is still near 1, and every CPU sees the same episodes
    "dqn_smse_minatar_breakout": Band(
        first_losses=1e-4,  # 1.7e-7 (default kernels; the AVX-512 EPYC 0)
        losses=1e-4,  # 0
        eval_returns=1e-4,  # 0
        train_returns=1e-4,
    ),  # 0: ε is 1 until step 5000
}


def fingerprint(model: Path) -> dict[str, str]:
    """sha256 of every tensor of a model.pt, by name."""
    state = torch.load(model, weights_only=True)
    return {k: hashlib.sha256(v.contiguous().numpy().tobytes()).hexdigest() for k, v in sorted(state.items())}


def cpu_folder(cpu: str) -> str:
    """The folder of a CPU model's files: its name in lower case, runs of other characters as "-"."""
    return re.sub(r"[^a-z0-9]+", "-", cpu.lower()).strip("-")


def recorded_capability(golden: Path) -> str | None:
    """The torch CPU capability a run's files were recorded with (None: not recorded, or no files)."""
    model = golden / "model.json"
    return json.loads(model.read_text()).get("capability") if model.exists() else None


def golden_dir(cpu: str, capability: str, name: str) -> Path:
    """Where this CPU's files of a run are: the model's folder, unless that holds files of another
    torch capability, in which case the model's folder with the capability appended."""
    plain = GOLDEN / cpu_folder(cpu) / name
    if plain.exists() and recorded_capability(plain) not in (None, capability):
        return GOLDEN / f"{cpu_folder(cpu)}-{capability.lower()}" / name
    return plain


def csv_without_timing(path: Path) -> pd.DataFrame:
    df = pd.read_csv(path)
    return df.drop(columns=[c for c in TIMING_COLUMNS if c in df.columns])


def read_csvs(folder: Path) -> dict[str, pd.DataFrame]:
    return {csv: csv_without_timing(folder / csv) for csv in CSVS}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A golden run's directory, trained on the first request: the module's tests share it."""
    runs: dict[str, Path] = {}

    def run_dir(name: str) -> Path:
        if name not in runs:
            run = tmp_path_factory.mktemp("golden") / name
            [final] = train(population([compose([*RUNS[name], *FIXED])], [run]))
            assert final is not None
            runs[name] = run
        return runs[name]

    return run_dir


@functools.cache
def first_update(name: str) -> tuple[int, int]:
    """A run's last warm-up step (algo.learning_starts) and the last step of its first interval with updates."""
    cfg = compose(RUNS[name])
    return cfg.algo.learning_starts, cfg.algo.learning_starts + cfg.log_every


def rtol(name: str, csv: str, column: str, step: int) -> float:
    """The relative band of one value of a run (see the module's docstring)."""
    warmup_end, first_end = first_update(name)
    band = BANDS[name]
    if step <= warmup_end:
        return WARMUP_RTOL
    if column in LOSSES:
        return band.first_losses if step <= first_end else band.losses
    return band.eval_returns if csv == "eval.csv" else band.train_returns


def outside_band(name: str, got: dict[str, pd.DataFrame], reference: dict[str, pd.DataFrame]) -> list[str]:
    """What of a run's csvs lies outside BANDS of the reference's: one line per value."""
    problems = []
    for csv in CSVS:
        mine, ref = got[csv], reference[csv]
        if list(mine["step"]) != list(ref["step"]):
            problems.append(f"{csv}: steps {list(mine['step'])}, the reference's {list(ref['step'])}")
            continue
        for column in (*RETURNS[csv], *LOSSES):
            if column not in ref:
                continue
            if column not in mine:
                problems.append(f"{csv}: no {column} column")
                continue
            for step, x, r in zip(ref["step"], mine[column], ref[column]):
                tol = rtol(name, csv, column, int(step))
                if math.isnan(r) or math.isnan(x):
                    ok = math.isnan(r) and math.isnan(x)
                else:
                    ok = abs(x - r) <= tol * abs(r)
                if not ok:
                    off = abs(x - r) / abs(r) if r and not math.isnan(x - r) else math.inf
                    problems.append(
                        f"{csv} {column} at step {step}: {x!r}, the reference's {r!r} "
                        f"(off by {off:.2g} of it; the band is {tol:g})"
                    )
    return problems


@pytest.mark.parametrize("name", NAMES)
def test_golden_run_is_unchanged(name, trained):
    cpu = machine()["cpu"]
    capability = torch.backends.cpu.get_cpu_capability()
    golden = golden_dir(cpu, capability, name)
    if not WRITE and not golden.exists():
        recorded = sorted(p.parent.name for p in GOLDEN.glob(f"*/{name}"))
        pytest.skip(
            f"no golden files of {name} for this CPU ({cpu!r}, torch's {capability} kernels); "
            f"they are recorded for {', '.join(recorded)} (test_golden_run_is_within_band runs here)"
        )
    recorded_on = json.loads((golden / "model.json").read_text()) if golden.exists() else {}
    run = trained(name)
    if WRITE:
        golden.mkdir(parents=True, exist_ok=True)
        for csv in CSVS:
            csv_without_timing(run / csv).to_csv(golden / csv, index=False)
        record = {
            "cpu": cpu,
            "cpu_id": cpu_id(),
            "capability": capability,
            "commit": source_commit(),
            "tensors": fingerprint(run / "model.pt"),
        }
        (golden / "model.json").write_text(json.dumps(record, indent=1))
        return
    here, there = cpu_id(), recorded_on.get("cpu_id")
    other = (
        (
            f" These files were recorded on CPU family/model {there} and this one is {here}: if the "
            f"training code is unchanged since {recorded_on.get('commit', '?')[:7]}, its kernels differ "
            f"and it needs a folder of its own (see this file's docstring)."
        )
        if there and here != there
        else ""
    )
    for csv in CSVS:
        try:
            pd.testing.assert_frame_equal(csv_without_timing(run / csv), pd.read_csv(golden / csv), check_exact=True)
        except AssertionError as e:
            raise AssertionError(f"{csv} of {name} differs from {golden}.{other}\n{e}") from None
    assert fingerprint(run / "model.pt") == recorded_on["tensors"], f"the weights of {name} differ.{other}"


@pytest.mark.parametrize("name", NAMES)
def test_golden_run_is_within_band(name, trained):
    reference = GOLDEN / REFERENCE / name
    problems = outside_band(name, read_csvs(trained(name)), read_csvs(reference))
    commit = json.loads((reference / "model.json").read_text()).get("commit", "?")[:7]
    assert not problems, (
        f"{name} is outside the band of {reference} (recorded at {commit}; see this file's "
        f"docstring for a deliberate change):\n  " + "\n  ".join(problems)
    )


@pytest.mark.parametrize("name", sorted(RUNS))
def test_recorded_cpus_are_within_band(name):
    """Every recorded CPU's files of a run lie within BANDS of REFERENCE's (no training)."""
    reference = read_csvs(GOLDEN / REFERENCE / name)
    for folder in sorted(GOLDEN.glob(f"*/{name}")):
        problems = outside_band(name, read_csvs(folder), reference)
        assert not problems, (
            f"{folder} is outside the band of {REFERENCE}'s files: a stale folder, or a CPU "
            f"whose spread BANDS does not cover yet:\n  " + "\n  ".join(problems)
        )
