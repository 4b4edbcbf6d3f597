"""The report's figures: one colour per method across every figure of a report, one kind of band
(``BAND``) said in each figure, the bias figure's seeds × pairs and spread across seeds, and a
curve of one point that still shows. Small synthetic run directories; each figure is caught
before it is saved (``figures._save``) so that its artists can be read."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_hex
from omegaconf import OmegaConf

from asymq.report import figures
from asymq.report.figures import BAND, band_text, bias_curves, colour_map, report_styles
from asymq.report.runs import load

STEPS = (1000, 2000, 3000)


def write_run(
    d: Path,
    *,
    algo: str,
    loss: str,
    env: str,
    seed: int,
    T: float | None = None,
    clip: float | None = 2.0,
    family: str = "mujoco",
    train_steps: tuple[int, ...] = STEPS,
    bias: float | None = None,
    pairs: int = 1000,
) -> None:
    """A finished run: evaluations ending at 100·seed, EBR 0.9 + 0.01·seed at ``train_steps``, and
    with ``bias`` a bias.csv at every step (seed mean ``bias + seed``, std over pairs 4) measured
    over ``pairs`` pairs at len(STEPS) points, as its config's ``bias`` section says."""
    (d / ".hydra").mkdir(parents=True)
    cfg = {
        "seed": seed,
        "total_steps": 3000,
        "algo": {"name": algo},
        "loss": {"name": loss, **({"T": T} if T is not None else {}), **({"clip": clip} if loss != "mse" else {})},
        "env": {"name": env, "id": env, "family": family},
        **({"bias": {"points": len(STEPS), "pairs": pairs}} if bias is not None else {}),
    }
    OmegaConf.save(OmegaConf.create(cfg), d / ".hydra" / "config.yaml")
    final = 100.0 * seed
    pd.DataFrame({"step": STEPS, "return_mean": [final - 50, final - 20, final], "time": [1.0, 2.0, 3.0]}).to_csv(
        d / "eval.csv", index=False
    )
    pd.DataFrame({"step": train_steps, "ebr": 0.9 + 0.01 * seed, "T": T if T is not None else np.inf}).to_csv(
        d / "train.csv", index=False
    )
    if bias is not None:
        pd.DataFrame(
            {
                "step": STEPS,
                "pairs": pairs,
                "method": "restore",
                "bias_mean": bias + seed,
                "bias_std": 4.0,
                "normalised_bias": (bias + seed) / 100,
            }
        ).to_csv(d / "bias.csv", index=False)
    (d / "summary.json").write_text(json.dumps({"status": "finished", "step": 3000}))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("figs")
    for seed in (1, 2, 3):
        write_run(root / f"hop_mse_{seed}", algo="ddpg", loss="mse", env="hopper", seed=seed, bias=20.0)
        write_run(root / f"hop_smse3_{seed}", algo="ddpg", loss="smse", T=3.0, env="hopper", seed=seed, bias=-2.0)
    for seed in (1, 2):
        write_run(root / f"hop_smse5_{seed}", algo="ddpg", loss="smse", T=5.0, env="hopper", seed=seed)
        write_run(root / f"ant_ddpg_{seed}", algo="ddpg", loss="mse", env="ant", seed=seed)
        write_run(root / f"ant_td3_{seed}", algo="td3", loss="mse", env="ant", seed=seed)
        write_run(root / f"brk_mse_{seed}", algo="dqn", loss="mse", env="breakout", family="minatar", seed=seed)
        for clip in (2.0, None):  # EBR logged once: a curve of one point
            write_run(
                root / f"walk_clip{clip}_{seed}",
                algo="td3",
                loss="smse",
                T=3.0,
                clip=clip,
                env="walker",
                seed=seed,
                train_steps=(3000,),
            )
    return load([root])


@pytest.fixture(scope="module")
def drawn(runs, tmp_path_factory):
    """Every figure of the report of ``runs``, by file stem, unsaved and open."""
    out, caught = tmp_path_factory.mktemp("out"), {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(figures, "_save", lambda fig, path: caught.setdefault(path.stem, fig) and path)
        for fig in (
            figures.fig_learning_curves,
            figures.fig_curves_per_algo,
            figures.fig_ebr,
            figures.fig_bias,
            figures.fig_return_vs_T,
            figures.fig_clip,
        ):
            fig(runs, out)
    yield caught
    for f in caught.values():
        plt.close(f)


def colours(ax: plt.Axes) -> dict[str, str]:
    """Legend label → colour of each line (or one-point error bar) drawn on ``ax``."""
    handles, labels = ax.get_legend_handles_labels()
    return {lab: to_hex((h.lines[0] if hasattr(h, "lines") else h).get_color()) for h, lab in zip(handles, labels)}


def titles(fig: plt.Figure) -> str:
    return "\n".join(ax.get_title() for ax in fig.axes)


def test_colour_map_is_sorted_order_into_the_palette_whatever_the_subset():
    assert colour_map(["c", "a", "b", "a"]) == colour_map(["a", "b", "c"])
    assert [s["color"] for s in colour_map(["b", "a"]).values()] == list(figures.PALETTE[:2])
    many = colour_map([f"m{i:02d}" for i in range(25)])
    assert len({s["color"] for s in many.values()}) == 20 and many["m20"]["linestyle"] == "--"


def test_a_method_has_one_colour_in_every_figure(runs, drawn):
    styles = report_styles(runs)
    assert set(styles) >= set(runs.ok.method)
    seen: dict[str, set[str]] = {}
    for name, fig in drawn.items():
        if name.startswith(("curves_", "ebr_", "bias_")):
            for label, colour in colours(fig.axes[0]).items():
                seen.setdefault(label.split(" (")[0], set()).add(colour)  # per-algo legends add " (2 seeds)"
    for method, cs in seen.items():
        assert cs == {styles[method]["color"]}, method
    # the figures draw different subsets: EBR leaves MSE out, the per-algo figures one algorithm each
    hop, ebr = colours(drawn["curves_hopper"].axes[0]), colours(drawn["ebr_hopper"].axes[0])
    assert "ddpg+mse" in hop and "ddpg+mse" not in ebr and hop["ddpg+smse(T=3)"] == ebr["ddpg+smse(T=3)"]
    td3 = colours(drawn["curves_ant"].axes[0])["td3+mse"]
    assert colours(drawn["curves_ant_td3"].axes[0]) == {"td3+mse (2 seeds)": td3}
    # clip figure: each clip in its method's colour, return vs T: a family in the report's map
    clip = colours(drawn["clip_walker_td3_smse_T_3"].axes[0])
    assert clip == {
        "clip=2": styles["td3+smse(T=3,clip=2)"]["color"],
        "clip=none": styles["td3+smse(T=3,clip=none)"]["color"],
    }
    assert colours(drawn["return_vs_T_hopper"].axes[0]) == {"ddpg+smse": styles["ddpg+smse"]["color"]}


def test_every_figure_says_its_band_and_it_is_one_std_for_every_family(runs, drawn):
    assert BAND == "±1 std over seeds"
    assert band_text([5, 5]) == f"band: {BAND} (n=5)" and band_text([2, 5]) == f"band: {BAND} (n=2–5)"
    for name, fig in drawn.items():
        assert BAND in titles(fig), name
    assert "(n=2)" in titles(drawn["curves_ant"]) and "(n=2–3)" in titles(drawn["curves_hopper"])
    for env, method in (("hopper", "ddpg+mse"), ("breakout", "dqn+mse")):  # MuJoCo and MinAtar alike
        finals = runs.ok[(runs.ok.method == method) & (runs.ok.env_id == env)].final_return
        ax = drawn[f"curves_{env}"].axes[0]
        top = ax.collections[sorted(colours(ax)).index(method)].get_paths()[0].vertices[:, 1].max()
        assert top == pytest.approx(finals.mean() + finals.std(ddof=1))


def test_bias_figure_names_seeds_by_pairs_and_its_band_is_the_spread_across_seeds(runs, drawn):
    fig = drawn["bias_hopper"]
    assert "3 seeds × 1000 pairs, at 3 points" in fig.axes[0].get_title()
    b = bias_curves(runs).set_index(["method", "step"]).loc[("ddpg+mse", 3000)]
    means = 20.0 + np.array([1, 2, 3])
    assert b.bias == pytest.approx(means.mean()) and b.seed_std == pytest.approx(means.std(ddof=1))
    assert (b.n, b.pairs, b.points) == (3, "1000", "3")
    ax = fig.axes[0]
    band = ax.collections[sorted(colours(ax)).index("ddpg+mse")].get_paths()[0].vertices[:, 1]
    assert (band.min(), band.max()) == pytest.approx((means.mean() - 1.0, means.mean() + 1.0))  # ±1 std of 21, 22, 23


def test_bias_figure_puts_seeds_by_pairs_in_the_legend_where_methods_differ(tmp_path, monkeypatch):
    write_run(tmp_path / "a1", algo="ddpg", loss="mse", env="hopper", seed=1, bias=1.0)
    write_run(tmp_path / "a2", algo="ddpg", loss="mse", env="hopper", seed=2, bias=1.0)
    write_run(tmp_path / "b1", algo="ddpg", loss="smse", T=3.0, env="hopper", seed=1, bias=1.0, pairs=10000)
    caught = {}
    monkeypatch.setattr(figures, "_save", lambda fig, path: caught.setdefault(path.stem, fig) and path)
    figures.fig_bias(load([tmp_path]), tmp_path / "out")
    ax = caught["bias_hopper"].axes[0]
    assert set(colours(ax)) == {
        "ddpg+mse (2 seeds × 1000 pairs, at 3 points)",
        "ddpg+smse(T=3) (1 seed × 10000 pairs, at 3 points)",
    }
    assert "seeds × pairs per line in the legend" in ax.get_title() and "one seed: no band" in ax.get_title()
    plt.close(caught["bias_hopper"])


def test_a_curve_of_one_point_draws_a_marker(drawn):
    ebr = drawn["clip_walker_td3_smse_T_3"].axes[1]
    points = [line for line in ebr.lines if line.get_marker() == "o"]  # (the caps are one-point lines too)
    assert len(points) == 2 and all(len(line.get_xdata()) == 1 for line in points)
    assert sorted(float(line.get_ydata()[0]) for line in points) == pytest.approx([0.915, 0.915])
