"""The report: run directories → tables and figures (``python -m asymq.report``), and Fig 2's toy.

Run directories come from two short real runs (DDPG+SMSE* on Pendulum, a population of two
seeds) and synthetic ones with known final returns, written in the recorder's formats: the
tables must show the hand-computed means and sample stds, the IQM and its CI rliable's numbers,
and failed or unfinished runs must be listed and left out of every number.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import matplotlib.pyplot as plt
import pandas as pd
import pytest
from omegaconf import OmegaConf

from asymq.report import toy
from asymq.report.build import main, write_report
from asymq.report.figures import bias_curves, return_vs_T_figure
from asymq.report.iqm import iqm_ci
from asymq.report.runs import load
from asymq.report.tables import final_stats, iqm_stats
from asymq.rundir import population
from asymq.train import train

from conftest import short_cfg

ROOT = Path(__file__).resolve().parents[1]
EVAL_STEPS = (1000, 2000, 3000)
HOPPER_MSE = [100.0, 200.0, 300.0, 400.0, 1000.0]  # IQM 300
HOPPER_SMSE = {3.0: [3000.0, 3300.0, 3600.0], 5.0: [2000.0, 2500.0, 2600.0]}
ANT = {
    ("ddpg", "smse", 3.0): [1000.0, 1100.0],
    ("ddpg", "smse", 5.0): [1500.0, 1700.0],
    ("ddpg", "mse", None): [1200.0, 1300.0],
    ("td3", "mse", None): [1600.0, 1650.0],
}
BREAKOUT = {
    ("dqn", "mse", None): [10.0, 12.0],
    ("double_dqn", "mse", None): [9.0, 11.0],
    ("dqn", "smse", 1.0): [15.0, 17.0],
    ("dqn", "smse", 10.0): [13.0, 13.0],
}
# rliable 1.2.0 (arch 7.2.0, pandas 2.3.3): np.random.seed(0); get_interval_estimates(
# {"a": x}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=2000) → point, [low, high]
RLIABLE = {
    "a": (np.array(HOPPER_MSE)[:, None], 300.0, [133.33333333333334, 800.0]),
    "b": (np.arange(12, dtype=float).reshape(4, 3) ** 1.5, 13.370184490387716, [5.735300740704061, 23.026614882369643]),
}


def write_run(
    d: Path,
    *,
    algo: str,
    loss: str,
    env: str,
    seed: int,
    final: float,
    T: float | None = None,
    clip: float | None = 2.0,
    family: str = "mujoco",
    env_id: str = "",
    status: str = "finished",
    error: str | None = None,
    bias: tuple[float, float] | None = None,
    eval_epsilon: float | None = None,
) -> Path:
    """A run directory in the recorder's formats whose evaluations end at ``final`` (the best,
    final + 50, comes one evaluation before; 1 hour of wall-clock per 1000 steps)."""
    (d / ".hydra").mkdir(parents=True)
    loss_cfg = {"name": loss, **({"T": T} if T is not None else {}), **({"clip": clip} if loss != "mse" else {})}
    cfg = {
        "seed": seed,
        "device": "cpu",
        "total_steps": 3000,
        "eval_every": 1000,
        "eval_episodes": 10,
        "threads": 1,
        "algo": {
            "name": algo,
            "batch_size": 256,
            **({"eval_epsilon": eval_epsilon} if eval_epsilon is not None else {}),
        },
        "loss": loss_cfg,
        "env": {"name": env, "id": env_id or env, "family": family},
    }
    OmegaConf.save(OmegaConf.create(cfg), d / ".hydra" / "config.yaml")
    returns = [final - 100, final + 50, final]
    pd.DataFrame(
        {
            "step": EVAL_STEPS,
            "return_mean": returns,
            "return_std": 0.0,
            "return_min": returns,
            "return_max": returns,
            "length_mean": 1000.0,
            "time": [3600.0 * s / 1000 for s in EVAL_STEPS],
        }
    ).to_csv(d / "eval.csv", index=False)
    pd.DataFrame(
        {
            "step": EVAL_STEPS,
            "episodes": 1,
            "episode_return": returns,
            "ebr": [0.90 + 0.01 * seed] * 3,
            "T": [T if T is not None else math.inf] * 3,
            "sps": 100.0,
            "time": 1.0,
        }
    ).to_csv(d / "train.csv", index=False)
    if bias is not None:
        pd.DataFrame(
            {
                "step": EVAL_STEPS,
                "method": "restore",
                "bias_mean": bias[0],
                "bias_std": bias[1],
                "normalised_bias": bias[0] / 100,
            }
        ).to_csv(d / "bias.csv", index=False)
    summary = {
        "status": status,
        "error": error,
        "step": 3000 if status == "finished" else 2000,
        "total_steps": 3000,
        "final_eval_return": final,
        "wall_time_s": 3 * 3600.0,
        "flops_per_env_step": {"counted_total": 2e8, "paper_estimate": 3e8},
    }
    (d / "summary.json").write_text(json.dumps(summary))
    return d


def edit_config(run_dir: Path, edit) -> Path:
    """Apply ``edit`` to a run directory's saved ``.hydra/config.yaml``, as a run with other settings saves it."""
    path = run_dir / ".hydra" / "config.yaml"
    cfg = OmegaConf.load(path)
    edit(cfg)
    OmegaConf.save(cfg, path)
    return run_dir


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("synthetic")
    for seed, f in enumerate(HOPPER_MSE, 1):
        write_run(
            root / f"hopper/mse_{seed}",
            algo="ddpg",
            loss="mse",
            env="hopper",
            env_id="Hopper-v4",
            seed=seed,
            final=f,
            bias=(20.0 + seed, 4.0),
        )
    for T, finals in HOPPER_SMSE.items():
        for seed, f in enumerate(finals, 1):
            write_run(
                root / f"hopper/smse_T{T}_{seed}",
                algo="ddpg",
                loss="smse",
                T=T,
                env="hopper",
                env_id="Hopper-v4",
                seed=seed,
                final=f,
                bias=(-2.0 * seed, 3.0),
            )
    write_run(
        root / "hopper/smse_failed",
        algo="ddpg",
        loss="smse",
        T=3.0,
        env="hopper",
        env_id="Hopper-v4",
        seed=4,
        final=99999.0,
        status="failed",
        error="critic loss is nan at step 2000",
    )
    write_run(
        root / "hopper/smse_running",
        algo="ddpg",
        loss="smse",
        T=3.0,
        env="hopper",
        env_id="Hopper-v4",
        seed=5,
        final=88888.0,
        status="running",
    )
    for (algo, loss, T), finals in ANT.items():
        for seed, f in enumerate(finals, 1):
            write_run(
                root / f"ant/{algo}_{loss}_{T}_{seed}",
                algo=algo,
                loss=loss,
                T=T,
                env="ant",
                env_id="Ant-v4",
                seed=seed,
                final=f,
            )
    for clip, finals in ((2.0, [4000.0, 4100.0]), (None, [3000.0, 2000.0])):
        for seed, f in enumerate(finals, 1):
            write_run(
                root / f"walker/clip{clip}_{seed}",
                algo="ddpg",
                loss="smse",
                T=3.0,
                clip=clip,
                env="walker2d",
                env_id="Walker2d-v4",
                seed=seed,
                final=f,
            )
    for (algo, loss, T), finals in BREAKOUT.items():
        for seed, f in enumerate(finals, 1):
            write_run(
                root / f"breakout/{algo}_{loss}_{T}_{seed}",
                algo=algo,
                loss=loss,
                T=T,
                env="minatar_breakout",
                env_id="MinAtar/Breakout-v0",
                family="minatar",
                seed=seed,
                final=f,
            )
    return root


@pytest.fixture(scope="module")
def real(tmp_path_factory) -> Path:
    """Two seeds of DDPG+SMSE* on Pendulum, 300 steps, trained as one population."""
    root = tmp_path_factory.mktemp("real")
    cfgs = [
        short_cfg("loss=smse_star", f"seed={s}", "total_steps=300", "eval_every=150", "eval_episodes=1") for s in (1, 2)
    ]
    train(population(cfgs, [root / "s1", root / "s2"]))
    return root


@pytest.fixture(scope="module")
def report(synthetic, real, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report")
    pd.DataFrame(
        {"method": ["DDPG", "DDPG+SMSE"], "ms": [5.0, 5.1], "ms_low": [4.9, 5.0], "ms_high": [5.2, 5.3]}
    ).to_csv(out / "times.csv", index=False)
    assert main([str(synthetic), str(real), "--out", str(out), "--update-time", str(out / "times.csv")]) == 0
    return out


def test_labels_group_seeds_by_everything_but_the_seed(synthetic):
    runs = load([synthetic]).runs
    hop = runs[runs.env == "hopper"]
    assert set(hop.method) == {"ddpg+mse", "ddpg+smse(T=3,clip=2)", "ddpg+smse(T=5,clip=2)"}
    assert set(hop[hop.loss == "smse"].family) == {"ddpg+smse(clip=2)"}  # clip varies (Walker2d), so it is shown
    assert hop[hop.method == "ddpg+mse"].group.nunique() == 1  # five seeds, one group
    assert set(runs[runs.env == "minatar_breakout"].method) == {
        "dqn+mse",
        "double_dqn+mse",
        "dqn+smse(T=1)",
        "dqn+smse(T=10)",
    }  # no clip: one clip among dqn+smse


def test_final_return_is_the_last_evaluation_mean_and_sample_std(synthetic):
    stats = final_stats(load([synthetic])).set_index(["env", "method"])
    cases = {
        ("hopper", "ddpg+mse"): HOPPER_MSE,
        ("hopper", "ddpg+smse(T=3,clip=2)"): HOPPER_SMSE[3.0],
        ("ant", "td3+mse"): ANT[("td3", "mse", None)],
        ("minatar_breakout", "dqn+smse(T=1)"): [15.0, 17.0],
    }
    for key, finals in cases.items():
        row = stats.loc[key]
        assert row.n == len(finals)
        assert row["mean"] == pytest.approx(np.mean(finals), rel=1e-12)
        assert row["std"] == pytest.approx(np.std(finals, ddof=1), rel=1e-12)
    assert stats.loc[("hopper", "ddpg+smse(T=3,clip=2)")].n == 3  # the failed and the running seed are out


@pytest.mark.slow
def test_tables_show_the_numbers_best_per_env_in_bold(report):
    t1 = (report / "table1_final_return.md").read_text()
    hopper = next(line for line in t1.splitlines() if line.startswith("| Hopper-v4"))
    assert f"| {np.mean(HOPPER_MSE):.0f} ± {np.std(HOPPER_MSE, ddof=1):.0f} |" in hopper  # 400 ± 354, 5 seeds
    assert "**3300 ± 300 (T=3, 3 seeds)**" in hopper  # best T of the SMSE family, in bold; fewer seeds than MSE's 5
    ant = next(line for line in t1.splitlines() if line.startswith("| Ant-v4"))
    assert "| 1625 ± 35 (2 seeds) |" in ant and "1600 ± 141 (T=5, 2 seeds)" in ant and "**" not in ant  # none ranked
    assert "99999" not in t1 and "88888" not in t1
    assert r"\textbf{3300 $\pm$ 300 (T=3, 3 seeds)}" in (report / "table1_final_return.tex").read_text()
    t2 = (report / "table2_best_temperature.md").read_text()
    assert "| Hopper-v4 | 3 (3300 ± 300; T ∈ {3, 5}) |" in t2 and "| Ant-v4 | 5 (1600 ± 141; T ∈ {3, 5}) |" in t2
    t34 = (report / "table34_discrete.md").read_text()
    assert (
        "| MinAtar/Breakout-v0 | 1 | 10.00 ± 1.41 (2 seeds) | 11.00 ± 1.41 (2 seeds) | 16.00 ± 1.41 (2 seeds) |" in t34
    )
    assert "Breakout" not in t1  # discrete games have their own table
    iqm_rows = (report / "iqm.md").read_text()
    assert "| Hopper-v4 | ddpg+mse | 5 | 400 ± 354 | 300 [133, 800] |" in iqm_rows  # rliable's interval (RLIABLE["a"])
    assert "| Ant-v4 | td3+mse | 2 | 1625 ± 35 | 1625 (2 seeds: no interval) |" in iqm_rows


def test_a_cell_of_fewer_seeds_is_not_ranked_above_cells_of_more():
    """A 2-seed arm with the highest mean is labelled with its seeds and not bold; the best arm of
    at least MIN_SEEDS_FOR_INTERVAL seeds is (the stage-3 situation: TD3 at 2 of 5 seeds). A family's
    cell is its best T among the T of that many seeds: one lucky seed at T = 5 does not hide T = 3's five."""
    from asymq.report.tables import table1, table2

    arms = [
        ("ddpg+mse", 5, 1600.0, 470.0),
        ("ddpg+smse(T=3)", 5, 3260.0, 150.0),
        ("td3+mse", 2, 3540.0, 200.0),
        ("sac_s+mse", 1, 796.0, math.nan),
        ("ddpg+smse(T=5)", 1, 3400.0, math.nan),
    ]
    stats = pd.DataFrame(
        [
            {
                "env": "hopper",
                "env_id": "Hopper-v4",
                "discrete": False,
                "method": m,
                "family": m.split("(")[0],
                "T": float(m[-2]) if "T=" in m else math.nan,
                "n": n,
                "mean": mean,
                "std": std,
            }
            for m, n, mean, std in arms
        ]
    )
    [row] = [line for line in table1(stats).markdown().splitlines() if line.startswith("| Hopper-v4")]
    assert row == "| Hopper-v4 | 1600 ± 470 | **3260 ± 150 (T=3)** | 796 (1 seed) | 3540 ± 200 (2 seeds) |"
    [best_t] = [line for line in table2(stats).markdown().splitlines() if line.startswith("| Hopper-v4")]
    assert best_t == "| Hopper-v4 | 3 (3260 ± 150; T ∈ {3, 5}) |"


@pytest.mark.slow
def test_table5_best_mean_return_steps_hours_and_flops(report):
    t5 = (report / "table5_compute.md").read_text()
    row = next(line for line in t5.splitlines() if "| Hopper-v4 | ddpg+smse(T=3,clip=2) |" in line)
    # mean curve peaks at the middle evaluation (final + 50), 2000 steps = 2 hours; 3e8 FLOPs × 3000 steps
    assert f"| {np.mean(HOPPER_SMSE[3.0]) + 50:.0f} ± 300 | 2,000 | 2 | 3 | 9e+11 | 6e+11 |" in row


def test_iqm_and_ci_equal_rliable(synthetic):
    for scores, point, (low, high) in RLIABLE.values():
        assert iqm_ci(scores, reps=2000, seed=0) == pytest.approx((point, low, high), rel=1e-12)
    row = iqm_stats(load([synthetic]), reps=2000, seed=0).set_index(["env_id", "method"]).loc[("Hopper-v4", "ddpg+mse")]
    assert (row.iqm, row.ci_low, row.ci_high) == pytest.approx((300.0, *RLIABLE["a"][2]), rel=1e-12)


def test_iqm_and_ci_equal_rliable_run_live():
    x = np.random.default_rng(1).normal(size=(6, 4))
    np.random.seed(3)
    try:
        from rliable import library, metrics

        point, ci = library.get_interval_estimates({"x": x}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=500)
    except Exception as err:  # noqa: BLE001 - rliable 1.2.0 needs arch < 8, and arch 7 does not import under pandas 3
        pytest.skip(
            f"rliable does not run here ({type(err).__name__}: {str(err).splitlines()[0]}); "
            "test_iqm_and_ci_equal_rliable checks against numbers it computed"
        )
    assert iqm_ci(x, reps=500, seed=3) == pytest.approx((point["x"][0], *ci["x"].ravel()), rel=1e-12)


def test_pooled_bias_over_seeds(synthetic):
    b = bias_curves(load([synthetic])).set_index(["method", "step"])
    row = b.loc[("ddpg+mse", 3000)]
    means = 20.0 + np.arange(1, 6)
    assert row.bias == pytest.approx(means.mean())
    assert row["std"] == pytest.approx(math.sqrt(16 + means.var()))  # within-seed 4² + spread of the seed means


@pytest.mark.slow
def test_every_figure_is_written_and_failed_runs_are_listed(report):
    figs = report / "figures"
    expected = [
        "curves_Hopper-v4",
        "curves_Ant-v4",
        "curves_MinAtar_Breakout-v0",
        "curves_Pendulum-v1",
        "ebr_Hopper-v4",
        "ebr_Pendulum-v1",
        "smse_star_T_Pendulum-v1",
        "bias_Hopper-v4",
        "return_vs_T_Hopper-v4",
        "return_vs_T_MinAtar_Breakout-v0",
        "clip_Walker2d-v4_ddpg_smse_T_3",
        "curves_Ant-v4_ddpg",
        "curves_Ant-v4_td3",
        "curves_MinAtar_Breakout-v0_dqn",
        "curves_MinAtar_Breakout-v0_double_dqn",
    ]  # a figure per algorithm where an env ran several
    for name in expected:
        assert (figs / f"{name}.png").stat().st_size > 5000, name
    assert (figs / "fig10_update_time.png").stat().st_size > 5000
    assert not list(figs.glob("curves_Hopper-v4_*.png"))  # Hopper ran DDPG alone: its per-env figure is that
    text = (report / "report.md").read_text()
    assert all(f"figures/{name}.png" in text for name in expected)
    excluded = (report / "runs_not_included.md").read_text()
    assert "smse_failed" in excluded and "status failed: critic loss is nan at step 2000" in excluded
    assert "smse_running" in excluded and "status running" in excluded
    assert "Runs not included" in text and "99999" not in text.replace("smse_failed", "")
    assert "finished and evaluated (in the numbers), 2 not included" in text


@pytest.mark.slow
def test_a_finished_run_shows_in_the_report_with_its_real_numbers(real, tmp_path):
    write_report([real], tmp_path / "rep")
    finals = [json.loads((real / s / "summary.json").read_text())["final_eval_return"] for s in ("s1", "s2")]
    t1 = (tmp_path / "rep" / "table1_final_return.md").read_text()
    assert f"{np.mean(finals):.0f} ± {np.std(finals, ddof=1):.0f}" in t1
    assert (
        "- estimation bias (Figs 3, 12): no finished run has a bias.csv" in (tmp_path / "rep" / "report.md").read_text()
    )


@pytest.mark.slow
@pytest.mark.parametrize("entry", [["-m", "asymq.report"], [str(ROOT / "scripts" / "report.py")]])
def test_bad_input_names_the_fix_and_writes_nothing(entry, tmp_path):
    (tmp_path / "empty").mkdir()
    for path, words in ((tmp_path / "nowhere", "does not exist"), (tmp_path / "empty", "no run directories")):
        r = subprocess.run(
            [sys.executable, *entry, str(path), "--out", str(tmp_path / "out")],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert r.returncode == 2 and words in r.stderr and "python -m asymq" in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "out").exists()


def test_python_m_asymq_report_refuses_a_missing_folder_in_one_sentence(tmp_path, monkeypatch, capsys):
    """``python -m asymq.report`` (asymq/report/__main__.py, run in this process as ``-m`` runs it)
    on a folder that does not exist: exit status 2, one sentence that names the fix, nothing written."""
    import runpy

    monkeypatch.setattr(sys, "argv", ["asymq.report", str(tmp_path / "nowhere"), "--out", str(tmp_path / "out")])
    with pytest.raises(SystemExit) as stopped:
        runpy.run_module("asymq.report", run_name="__main__", alter_sys=True)
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and "python -m asymq" in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists()


def test_toy_gradient_is_eq15_and_mse_is_the_limit():
    d = np.linspace(-3, 3, 61)
    for T in (0.5, 2.0, -3.0):
        h = 1e-6
        numeric = (toy.landscape(d + h, T) - toy.landscape(d - h, T)) / (2 * h)
        assert np.allclose(numeric, d * np.exp(-d / T), rtol=1e-5, atol=1e-6)  # Eq 15
        assert np.allclose(toy.gradient(d, T), d * np.exp(-d / T))
    assert np.allclose(toy.landscape(d, 1e4), d**2 / 2, rtol=1e-3)  # T → ∞ is MSE (δ²/2)
    assert (
        toy.landscape(np.array([-1.0]), 1.0)[0] > toy.landscape(np.array([1.0]), 1.0)[0]
    )  # over-estimation costs more


def test_toy_negative_td_errors_shrink_faster_the_smaller_positive_T(tmp_path):
    d0 = toy.initial_td(256)
    assert (d0 < 0).all()
    lr = 0.05
    one = {T: toy.simulate(d0, T, 1, lr)[1] for T in (-2.0, 1.0, 2.0, 5.0, math.inf)}
    assert np.allclose(one[math.inf], d0 * (1 - lr))  # MSE: every error shrinks by the same factor
    assert (np.abs(one[1.0]) < np.abs(one[2.0])).all() and (np.abs(one[2.0]) < np.abs(one[5.0])).all()
    assert (np.abs(one[5.0]) < np.abs(one[math.inf])).all() and (np.abs(one[-2.0]) > np.abs(one[math.inf])).all()
    summary = toy.run(tmp_path, [0.5, 1.0, 5.0, math.inf], steps=10, lr=0.1).set_index("T")
    assert summary["mean"].is_monotonic_decreasing  # after 10 steps: smaller T, less over-estimation left
    assert summary.share_nonnegative[0.5] > 0 and summary.share_nonnegative[math.inf] == 0  # small T overshoots past 0
    for name in ("fig2a_landscape", "fig2bc_trajectories", "fig2d_final_histograms"):
        assert (tmp_path / f"{name}.png").stat().st_size > 5000


@pytest.mark.slow
def test_the_same_run_twice_counts_one_seed_and_warns(real, tmp_path, capsys):
    a, b, c = (shutil.copytree(real / "s1", tmp_path / sweep / "s1") for sweep in ("a", "b", "c"))
    edit_config(c, lambda cfg: OmegaConf.update(cfg, "wandb.mode", "offline"))  # a run-time key: the same experiment
    out = tmp_path / "rep"
    write_report([tmp_path / "a", tmp_path / "b", tmp_path / "c"], out)
    [warning] = [line for line in capsys.readouterr().err.splitlines() if "duplicate" in line]
    assert str(b) in warning and str(c) in warning and f"as {a}" in warning
    text = (out / "report.md").read_text()
    assert warning in text and "1 finished and evaluated (in the numbers), 2 not included" in text
    [row] = [line for line in (out / "iqm.md").read_text().splitlines() if line.startswith("| Pendulum-v1")]
    assert row.startswith("| Pendulum-v1 | ddpg+smse_star | 1 |") and "±" not in row  # one seed: no std
    excluded = (out / "runs_not_included.md").read_text()
    assert all(
        f"| {d} | ddpg+smse_star | 1 | finished | 300/300 | duplicate of {a} (same config and seed) |" in excluded
        for d in (b, c)
    )
    summary_b = json.loads((b / "summary.json").read_text())
    (b / "summary.json").write_text(json.dumps({**summary_b, "step": 301}))  # more steps than its eval.csv holds
    runs = load([tmp_path])  # not the run that trained furthest: a damaged one, left out with its reason
    assert list(runs.ok.run_dir) == [str(a)] and set(runs.duplicates.run_dir) == {str(c)}
    assert (
        runs.runs.set_index("run_dir").why_excluded[str(b)] == "damaged: eval.csv ends at step 300, summary.json at 301"
    )
    assert final_stats(runs).n.tolist() == [1]


def test_labels_name_only_what_a_run_sets_and_counts_print_as_integers(tmp_path):
    hop = dict(algo="ddpg", loss="smse", env="hopper", env_id="Hopper-v4")
    for T in (3.0, 5.0):
        for seed in (1, 2):
            write_run(tmp_path / f"smse_T{T}_{seed}", **hop, T=T, seed=seed, final=1000.0 * T + seed)
    edit_config(
        write_run(tmp_path / "smse_TT", **hop, T=3.0, seed=1, final=1.0),
        lambda cfg: OmegaConf.update(cfg, "loss.TT", 3),
    )  # started with +loss.TT=3
    unseeded = edit_config(
        write_run(tmp_path / "unseeded", **hop, T=3.0, seed=9, final=2.0), lambda cfg: cfg.pop("seed")
    )
    for name in ("summary.json", "eval.csv", "train.csv"):  # never got as far as its first log
        (unseeded / name).unlink()
    cut = write_run(tmp_path / "cut", **hop, T=3.0, seed=3, final=3.0)
    (cut / "summary.json").unlink()
    for name in ("eval.csv", "train.csv"):  # logs up to step 2000, then no summary
        (cut / name).write_text("".join((cut / name).read_text().splitlines(keepends=True)[:-1]))
    runs = load([tmp_path]).runs
    labels = dict(zip(runs.run_dir.map(lambda d: Path(d).name), runs.method))
    assert labels["smse_TT"] == "ddpg+smse(T=3,TT=3)" and labels["smse_T3.0_1"] == "ddpg+smse(T=3)"
    assert set(runs.method) == {"ddpg+smse(T=3)", "ddpg+smse(T=5)", "ddpg+smse(T=3,TT=3)"}
    assert set(runs.family) == {"ddpg+smse", "ddpg+smse(TT=3)"}
    write_report([tmp_path], tmp_path / "rep")
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "none" not in text and "nan" not in text
    excluded = (tmp_path / "rep" / "runs_not_included.md").read_text()
    assert f"| {unseeded} | ddpg+smse(T=3) | unknown | no summary.json | unknown/3000 |" in excluded
    assert f"| {cut} | ddpg+smse(T=3) | 3 | no summary.json | 2000/3000 |" in excluded


def test_return_vs_T_has_a_tick_per_temperature(synthetic):
    ok = load([synthetic]).ok
    for env_id, ts in (("Hopper-v4", ["3", "5"]), ("MinAtar/Breakout-v0", ["1", "10"])):
        fig = return_vs_T_figure(env_id, ok[(ok.env_id == env_id) & (ok.loss == "smse")])
        ax = fig.axes[0]
        assert ax.get_xticks().tolist() == [float(t) for t in ts]
        assert [t.get_text() for t in ax.get_xticklabels()] == ts
        assert len(ax.get_xticklabels(minor=True)) == 0
        plt.close(fig)


DAMAGES = [
    (
        lambda d: (d / "eval.csv").write_text((d / "eval.csv").read_text().rsplit("\n", 2)[0] + "\n3000,-15"),
        "damaged: eval.csv has a row cut short (step 3000)",
    ),
    (lambda d: (d / "summary.json").write_text('{"status": "fini'), "damaged: summary.json does not parse"),
    (
        lambda d: (d / "eval.csv").write_text(
            (d / "eval.csv").read_text().replace("\n3000,", "\n3000,-15.0,0,0,0,0,1#").split("#")[0] + "\n"
        ),
        "damaged: eval.csv's last return (-15) is not summary.json's final_eval_return (-1300)",
    ),
    (
        lambda d: (d / "eval.csv").write_text((d / "eval.csv").read_text().replace("\n2000,", "\n2500,")),
        "damaged: eval.csv's steps are not the eval_every=1000 schedule of a 3000-step run",
    ),
    (
        lambda d: (d / ".hydra" / "config.yaml").write_text("algo: [unclosed"),
        "damaged: .hydra/config.yaml does not parse",
    ),
]


@pytest.mark.parametrize("damage, why", [DAMAGES[0], *(pytest.param(*d, marks=pytest.mark.slow) for d in DAMAGES[1:])])
def test_a_damaged_run_is_left_out_of_every_number_with_its_reason(tmp_path, capsys, damage, why):
    """A finished run whose files disagree (a last eval row cut to "3000,-15", a summary.json cut
    short, a final return that is not the last row's, an evaluation off the schedule, a config that
    does not parse) enters no number: the report says which and why, and goes on with the rest."""
    for seed, final in ((1, -1200.0), (2, -1300.0)):
        write_run(
            tmp_path / "sw" / f"s{seed}",
            algo="ddpg",
            loss="mse",
            env="pendulum",
            env_id="Pendulum-v1",
            seed=seed,
            final=final,
        )
    damage(tmp_path / "sw" / "s2")
    out = tmp_path / "rep"
    write_report([tmp_path / "sw"], out)
    assert "left out of every number, a file damaged" in capsys.readouterr().err
    excluded = (out / "runs_not_included.md").read_text()
    assert str(tmp_path / "sw" / "s2") in excluded and why in excluded, excluded
    table = (out / "table1_final_return.md").read_text()
    assert "-1200" in table and "-15" not in table and "-1300" not in table  # seed 1 alone, one seed: no std


def test_bad_report_arguments_are_one_sentence(tmp_path, capsys):
    (tmp_path / "afile").write_text("")
    assert main([str(tmp_path), "--out", str(tmp_path / "afile")]) == 2
    assert main([str(tmp_path), "--out", str(tmp_path / "rep"), "--reps", "0"]) == 2
    err = capsys.readouterr().err
    assert "--out " in err and "is a file; give a folder" in err and "--reps must be a whole number >= 1 (got 0)" in err


def test_table1_says_it_picks_the_best_t(tmp_path):
    for T in (3.0, 5.0):
        for seed in (1, 2, 3):
            write_run(
                tmp_path / f"T{T}_{seed}",
                algo="ddpg",
                loss="smse",
                env="hopper",
                env_id="Hopper-v4",
                T=T,
                seed=seed,
                final=1000.0 * T + seed,
            )
    from asymq.report.tables import table1

    caption = table1(final_stats(load([tmp_path]))).caption
    assert "its cell is the T with the best mean (named beside it)" in caption
