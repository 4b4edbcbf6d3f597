"""The paper's sweep presets: every one composes into the runs it promises (a new preset without a
line here fails), the union sweeper, and a preset run end to end with Hydra's basic launcher."""

from __future__ import annotations

import json

import pytest
from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from omegaconf import OmegaConf

from asymq.config import CONF_DIR, compose
from asymq.build import wandb_group
from asymq.checks import validate
from hydra_plugins.asymq_plugins.union_sweeper import expand

from conftest import SHORT, SMALL_NETS, cli, summary

# preset: (runs, a sample of what some runs must be)
PRESETS = {
    "table1": (270, {("ddpg", "smse", "ant"): 20, ("sac_s", "smse", "hopper"): 5, ("ddpg", "l1", "swimmer"): 50}),
    "table2_temperature": (300, {}),
    "l2_grid": (90, {}),
    "fig3_bias": (70, {}),
    "fig8_clip": (25, {}),
    "fig9_multiplier": (9, {}),
    "table5_ensembles": (36, {}),
    "table3_atari": (280, {}),
    "table4_minatar": (200, {}),
}


def jobs_of(name: str, *arguments: str) -> list[list[str]]:
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = hydra_compose("config", [f"sweep={name}"], return_hydra_config=True)
    assert cfg.hydra.mode.name == "MULTIRUN" and cfg.hydra.sweeper._target_.endswith("UnionSweeper")
    assert cfg.hydra.sweep.dir == f"sweeps/{name}"
    return expand(cfg.hydra.sweeper.params, list(cfg.hydra.sweeper.grids), list(arguments))


def test_every_preset_is_tested_here():
    assert sorted(p.stem for p in (CONF_DIR / "sweep").glob("*.yaml")) == sorted(PRESETS)


FAST_PRESETS = ("fig8_clip", "fig9_multiplier")  # the fast tier composes the two small presets; the full tier, all


@pytest.mark.parametrize(
    "name", [n if n in FAST_PRESETS else pytest.param(n, marks=pytest.mark.slow) for n in sorted(PRESETS)]
)
def test_preset_composes_into_its_runs(name):
    count, temperatures = PRESETS[name]
    jobs = jobs_of(name)
    assert len(jobs) == count and len({tuple(sorted(j)) for j in jobs}) == count
    seen = {}
    for job in jobs:
        key = tuple(sorted(o for o in job if not o.startswith("seed=")))
        if key in seen:
            continue
        cfg = compose([f"sweep={name}", *job])
        validate(cfg)
        seen[key] = cfg
        T = temperatures.get((cfg.algo.name, cfg.loss.name, cfg.env.name))
        if T is not None:
            assert cfg.loss.T == T


def test_table1_holds_the_nine_methods_and_five_seeds():
    jobs = jobs_of("table1")
    methods = {(dict(o.split("=") for o in j)["algo"], dict(o.split("=") for o in j)["loss"]) for j in jobs}
    assert methods == {
        ("ddpg", "mse"),
        ("td3", "mse"),
        ("sac_d", "mse"),
        ("sac_s", "mse"),
        ("ddpg", "smse"),
        ("sac_s", "smse"),
        ("ddpg", "smse_star"),
        ("ddpg", "l1"),
        ("ddpg", "l2"),
    }
    assert {dict(o.split("=") for o in j)["seed"] for j in jobs} == {"1", "2", "3", "4", "5"}


def test_command_line_wins_over_the_preset_and_duplicates_run_once():
    assert len(jobs_of("table1", "seed=1")) == 54
    assert len(jobs_of("table1", "seed=1", "env=ant")) == 9
    assert expand({"seed": "1,2"}, [{"algo": "ddpg"}, {"algo": "ddpg,td3"}], []) == [
        ["seed=1", "algo=ddpg"],
        ["seed=2", "algo=ddpg"],
        ["seed=1", "algo=td3"],
        ["seed=2", "algo=td3"],
    ]


def test_wandb_group_is_everything_but_the_seed():
    a, b = (compose(["algo=td3", "env=walker2d", f"seed={s}", "total_steps=5000"]) for s in (1, 2))
    ga = wandb_group(a, ["algo=td3", "env=walker2d", "seed=1", "total_steps=5000", "hydra.run.dir=x"])
    gb = wandb_group(b, ["seed=2", "algo=td3", "env=walker2d", "total_steps=5000", "wandb.mode=offline"])
    assert ga == gb == "Walker2d-v4/td3/smse(T=10,clip=2),total_steps=5000"
    assert wandb_group(compose(["loss.T=5"]), ["loss.T=5"]) != wandb_group(compose(), [])


@pytest.mark.slow
def test_a_preset_runs_and_a_relaunch_completes_only_unfinished_runs(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["sweep=fig8_clip", f"hydra.sweep.dir={sweep}", "seed=1", *SHORT, SMALL_NETS]
    out = cli(*args, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    runs = sorted(p for p in sweep.iterdir() if p.is_dir())
    assert len(runs) == 5 and all(summary(r)["status"] == "finished" for r in runs)
    assert {json.loads((r / "summary.json").read_text())["seed"] for r in runs} == {1}
    clips = sorted(str(OmegaConf.load(r / ".hydra" / "config.yaml").loss.clip) for r in runs)
    assert clips == sorted(["2", "3", "5", "10", "None"])
    redo = runs[0]
    for name in ("summary.json", "model.pt"):
        (redo / name).unlink()  # as if this run had died before finishing, without a checkpoint
    kept = {r: (r / "train.csv").read_bytes() for r in runs[1:]}
    again = cli(*args, cwd=tmp_path)
    assert again.returncode == 0 and again.stdout.count("already holds a finished run") == 4
    assert summary(redo)["status"] == "finished"
    assert all((r / "train.csv").read_bytes() == b for r, b in kept.items())


@pytest.mark.slow
def test_a_failed_run_is_recorded_and_the_sweep_goes_on(tmp_path):
    """T so small that −td/T overflows: that job's critic loss is NaN at its first update."""
    sweep = tmp_path / "sweep"
    out = cli("-m", f"hydra.sweep.dir={sweep}", *SHORT, SMALL_NETS, "loss.clip=null", "loss.T=1e-45,3,5", cwd=tmp_path)
    assert out.returncode != 0  # the sweep reports its failure at the end ...
    status = {OmegaConf.load(r / ".hydra" / "config.yaml").loss.T: summary(r) for r in sweep.iterdir() if r.is_dir()}
    assert status[1e-45]["status"] == "failed" and "NaN or infinite at step" in status[1e-45]["error"]
    assert status[3.0]["status"] == status[5.0]["status"] == "finished"  # ... after the others ran
