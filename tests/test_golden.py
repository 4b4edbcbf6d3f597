"""Golden runs: short runs whose train.csv, eval.csv and final weights were committed in
tests/golden/<cpu>/ before a refactor; the same runs now must match them exactly (timing columns
aside). A change of behaviour fails here; a deliberate one rewrites them with

    ASYMQ_WRITE_GOLDEN=1 python -m pytest tests/test_golden.py

Floating-point kernels differ between CPU models, so each CPU model keeps its own files, in a
folder named after it (`intel-r-xeon-r-processor`, `amd-epyc`); on a CPU without a folder the
comparison is skipped, saying so. One model name can cover CPUs whose torch kernels differ (an EPYC
with AVX-512 beside one without), so model.json records torch's CPU capability (AVX2, AVX512) where
it is known, and a CPU whose capability differs from its model folder's uses the folder with the
capability appended (`amd-epyc-avx512`), or skips where that has no files. The `amd-epyc` files of the
MLP runs match on two generations of AVX2 EPYC (family 23 and family 25); the MinAtar run's (the one
with convolutions) were recorded on family 25 and have not met a family 23 yet. `amd-epyc-avx512` was
recorded on a family 25, model 17 EPYC (Zen 4: AVX-512 with bf16), whose numbers match neither the
AVX2 EPYC's nor the Xeon's; a Zen 5 (family 26, also AVX512 to torch) has not met them yet. model.json
records the CPU's family and model where /proc/cpuinfo gives them, and a mismatch on a CPU other
than the recorded one says so: at a commit whose training code a recorded CPU still confirms, that
CPU's kernels differ and it needs a folder of its own. Write a new CPU's files only at a commit
whose behaviour a recorded CPU has just confirmed, and name that commit (it is written into
model.json).
"""
from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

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
    "ddpg_smse_hopper": ["algo=ddpg", "loss=smse", "env=hopper", "total_steps=2000", "algo.learning_starts=1000",
                         "eval_every=1000", "eval_episodes=2", "log_every=500"],
    "sac_s_smse_star_hopper": ["algo=sac_s", "loss=smse_star", "env=hopper", "total_steps=2000",
                               "algo.learning_starts=1000", "eval_every=1000", "eval_episodes=2", "log_every=500"],
    "dqn_smse_cartpole": ["algo=dqn", "loss=smse", "env=cartpole", "total_steps=3000", "algo.learning_starts=1000",
                          "eval_every=1000", "eval_episodes=2", "log_every=500"],
    # the convolutional torso (EnsembleConv2d) and RMSprop, on MinAtar
    "dqn_smse_minatar_breakout": ["algo=dqn", "loss=smse", "loss.T=20", "env=minatar_breakout", "total_steps=2000",
                                  "algo.learning_starts=1000", "eval_every=1000", "eval_episodes=2", "log_every=500"],
}
WRITE = os.environ.get("ASYMQ_WRITE_GOLDEN") == "1"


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


@pytest.mark.parametrize("name", sorted(RUNS))
def test_golden_run_is_unchanged(name, tmp_path):
    cpu = machine()["cpu"]
    capability = torch.backends.cpu.get_cpu_capability()
    golden = golden_dir(cpu, capability, name)
    if not WRITE and not golden.exists():
        recorded = sorted(p.parent.name for p in GOLDEN.glob(f"*/{name}"))
        pytest.skip(f"no golden files of {name} for this CPU ({cpu!r}, torch's {capability} kernels); "
                    f"they are recorded for {', '.join(recorded)}")
    recorded_on = json.loads((golden / "model.json").read_text()) if golden.exists() else {}
    run = tmp_path / name
    [final] = train(population([compose([*RUNS[name], "seed=1", "device=cpu", "checkpoint_every=100000"])], [run]))
    assert final is not None
    if WRITE:
        golden.mkdir(parents=True, exist_ok=True)
        for csv in ("train.csv", "eval.csv"):
            csv_without_timing(run / csv).to_csv(golden / csv, index=False)
        record = {"cpu": cpu, "cpu_id": cpu_id(), "capability": capability, "commit": source_commit(),
                  "tensors": fingerprint(run / "model.pt")}
        (golden / "model.json").write_text(json.dumps(record, indent=1))
        return
    here, there = cpu_id(), recorded_on.get("cpu_id")
    other = (f" These files were recorded on CPU family/model {there} and this one is {here}: if the "
             f"training code is unchanged since {recorded_on.get('commit', '?')[:7]}, its kernels differ "
             f"and it needs a folder of its own (see this file's docstring).") if there and here != there else ""
    for csv in ("train.csv", "eval.csv"):
        try:
            pd.testing.assert_frame_equal(csv_without_timing(run / csv), pd.read_csv(golden / csv), check_exact=True)
        except AssertionError as e:
            raise AssertionError(f"{csv} of {name} differs from {golden}.{other}\n{e}") from None
    assert fingerprint(run / "model.pt") == recorded_on["tensors"], f"the weights of {name} differ.{other}"
