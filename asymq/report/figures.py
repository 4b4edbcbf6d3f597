"""The paper's figures from finished runs, as PNG files (matplotlib, Agg backend).

Each ``fig_*`` function writes its files and returns ``(written, skipped)``: the paths, and a
sentence per figure whose data are absent (so the report's index can say why it is missing).

One colour per method: every figure of a report takes its colours from ``report_styles(runs)``,
which maps the sorted method labels of the report's finished runs onto ``PALETTE`` (and, after
them, the family labels that the return-vs-T figure draws), so a figure that draws a subset of
the methods keeps each method's colour. One kind of band: every band and error bar is ``BAND``,
for every family, and each figure says so with the seeds behind it ("band: ±1 std over seeds (n=5)").
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.colors import to_hex
from matplotlib.ticker import FuncFormatter, NullLocator
from omegaconf import OmegaConf

from asymq.report.runs import Runs, with_labels
from asymq.report.tables import learning_curves, steps_label, t_text

Result = tuple[list[Path], list[str]]
Styles = dict[str, dict[str, str]]  # label → matplotlib line keywords: color, linestyle

BAND = "±1 std over seeds"  # what every band and error bar of the figures shows (sample std, ddof=1)
# tab10's ten colours, then tab20's ten lighter shades: the first ten labels get ten distinct hues, and
# neighbours in sorted order (ddpg+mse, ddpg+smse(T=3)) never get a dark and a light shade of one hue
PALETTE = tuple(to_hex(c) for c in colormaps["tab20"].colors[0::2] + colormaps["tab20"].colors[1::2])
LINESTYLES = ("-", "--", ":", "-.")  # past len(PALETTE) labels the colours come round again, dashed


def _style(i: int) -> dict[str, str]:
    n = len(PALETTE)
    return {"color": PALETTE[i % n], "linestyle": LINESTYLES[(i // n) % len(LINESTYLES)]}


def colour_map(labels: Iterable[str]) -> Styles:
    """Label → line style: the i-th of the sorted distinct ``labels`` gets ``PALETTE[i % 20]`` (and
    ``LINESTYLES[i // 20]``), a function of the set of labels alone (no hash, no drawing order)."""
    return {lab: _style(i) for i, lab in enumerate(sorted(set(labels)))}


def report_styles(runs: Runs) -> Styles:
    """The styles of one report: its finished runs' method labels, sorted, then the family labels
    that are no method label (the return-vs-T figure draws families), so families never move a
    method's colour. Every ``fig_*`` calls this on the same ``runs``: one map per report."""
    methods = sorted(set(runs.ok.method))
    families = sorted(set(runs.ok.family) - set(methods))
    return {lab: _style(i) for i, lab in enumerate(methods + families)}


def band_text(n: Iterable[int], what: str = "band") -> str:
    """``band: ±1 std over seeds (n=5)``, with the range of seeds where the lines differ (n=2–5),
    and saying where one seed leaves no band."""
    ns = sorted({int(x) for x in n if x == x})
    if not ns:
        return f"{what}: {BAND}"
    seeds = f"n={ns[0]}" if len(ns) == 1 else f"n={ns[0]}–{ns[-1]}"
    note = f"; one seed: no {what}" if ns[0] == 1 else ""
    return f"{what}: {BAND} ({seeds}{note})"


def _slug(s: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in s).strip("_")


def _save(fig: plt.Figure, path: Path) -> Path:
    """Save as PNG; every axis of environment steps gets short tick labels (250k, 1M)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    for ax in fig.axes:
        if ax.get_xlabel() == "environment steps":
            ax.xaxis.set_major_formatter(FuncFormatter(steps_label))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _band(ax: plt.Axes, x: np.ndarray, m: np.ndarray, s: np.ndarray, label: str, style: dict[str, str]) -> None:
    """A mean line with a shaded band of ±s (no band where s is undefined, e.g. one seed), in
    ``style``; a curve of one point is a marker with an error bar, as a line of one point draws nothing."""
    s = np.nan_to_num(np.asarray(s, dtype=float))
    if len(x) == 1:
        ax.errorbar(x, m, yerr=s, marker="o", capsize=3, label=label, color=style["color"], linestyle="none")
        return
    ax.plot(x, m, label=label, **style)
    ax.fill_between(x, m - s, m + s, color=style["color"], alpha=0.2, linewidth=0)


def _train_curves(runs: Runs, column: str) -> pd.DataFrame:
    """Mean, std and count over seeds of a train.csv column at each step, per (env, group)."""
    tr = with_labels(runs.trains, runs.runs)
    if tr.empty or column not in tr:
        return pd.DataFrame()
    tr = tr[np.isfinite(tr[column])]
    return tr.groupby(
        ["env", "env_id", "group", "method", "family", "loss", "loss_T", "clip", "step"], as_index=False, dropna=False
    ).agg(mean=(column, "mean"), std=(column, lambda x: x.std(ddof=1)), n=(column, "size"))


def _seeds(curves: pd.DataFrame) -> pd.Series:
    """Seeds per line (method) of ``curves``: the most at any step."""
    return curves.groupby("method").n.max()


def _per_env(
    curves: pd.DataFrame, out: Path, name: str, title: str, ylabel: str, styles: Styles, **axes: str
) -> list[Path]:
    """One figure per env of ``curves`` (env_id, method, step, mean, std, n): a line per method with a
    band of ``BAND``, saved as ``<name>_<env>.png``; ``title`` is formatted with the env_id."""
    return [
        _lines(c, out / f"{name}_{_slug(env_id)}.png", title.format(env_id), ylabel, styles, **axes)
        for env_id, c in curves.groupby("env_id")
    ]


def _lines(curves: pd.DataFrame, path: Path, title: str, ylabel: str, styles: Styles, **axes: str) -> Path:
    """One figure of ``curves`` (method, step, mean, std, n; optionally label, the legend's text): a
    line per method in its report colour with a band of ``BAND``, saved at ``path``."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for method, m in curves.groupby("method"):
        label = m["label"].iloc[0] if "label" in m else method
        _band(ax, m.step.to_numpy(), m["mean"].to_numpy(), m["std"].to_numpy(), label, styles[method])
    ax.set(title=f"{title}\n{band_text(_seeds(curves))}", xlabel="environment steps", ylabel=ylabel, **axes)
    ax.legend(fontsize=7)
    return _save(fig, path)


def fig_learning_curves(runs: Runs, out: Path) -> Result:
    """Figs 5 (continuous control) and 6 (discrete games): evaluation return over training, a line per
    method, a band of ``BAND`` for every family (the paper draws ±½ std in Fig 5 and ±1 std in Fig 6)."""
    curves = learning_curves(runs)
    if curves.empty:
        return [], ["learning curves: no finished run has evaluations"]
    return sorted(_per_env(curves, out, "curves", "{}: evaluation return", "return", report_styles(runs))), []


def fig_curves_per_algo(runs: Runs, out: Path) -> Result:
    """Where an env ran more than one algorithm, a figure per (env, algorithm): its arms' evaluation
    return, mean and a band of ``BAND``, the seeds per arm in the legend, each arm in the colour it
    has in the per-env figure that draws every arm at once."""
    curves = learning_curves(runs)
    styles = report_styles(runs)
    written = []
    for env_id, c in curves.groupby("env_id"):
        if c.algo.nunique() < 2:
            continue
        seeds = c.groupby("method").n.transform("max")
        c = c.assign(label=c.method + " (" + seeds.astype(str) + np.where(seeds == 1, " seed)", " seeds)"))
        written += [
            _lines(
                a,
                out / f"curves_{_slug(env_id)}_{_slug(algo)}.png",
                f"{env_id}, {algo}: evaluation return",
                "return",
                styles,
            )
            for algo, a in c.groupby("algo")
        ]
    return written, []


def fig_ebr(runs: Runs, out: Path) -> Result:
    """Fig 4c: the effective batch ratio over training, one line per temperature (and per
    asymmetric loss: SMSE*'s stays in its band; MSE's is 1 and left out)."""
    curves = _train_curves(runs, "ebr")
    curves = curves[curves.loss != "mse"] if len(curves) else curves
    if curves.empty:
        return [], ["EBR per temperature (Fig 4c): no finished run of an asymmetric loss logged EBR"]
    return _per_env(curves, out, "ebr", "{}: effective batch ratio", "EBR", report_styles(runs)), []


def fig_smse_star_T(runs: Runs, out: Path) -> Result:
    """Fig 4d: SMSE*'s temperature over training."""
    curves = _train_curves(runs, "T")
    curves = curves[curves.loss == "smse_star"] if len(curves) else curves
    if curves.empty:
        return [], ["SMSE* temperature (Fig 4d): no finished smse_star run"]
    return _per_env(curves, out, "smse_star_T", "{}: SMSE* temperature", "T", report_styles(runs), yscale="log"), []


def _bias_settings(runs: Runs) -> pd.DataFrame:
    """Per run with a bias.csv: ``points`` and ``pairs``, from its saved config's ``bias.points`` and
    ``bias.pairs`` (else what its bias.csv holds: the steps measured, its ``pairs`` column)."""
    rows, dirs = [], runs.runs.set_index("run").run_dir
    for run, b in runs.biases.groupby("run"):
        run_dir = Path(dirs[run])
        try:
            cfg = OmegaConf.to_container(OmegaConf.load(run_dir / ".hydra" / "config.yaml"), resolve=False)
            bias = cfg.get("bias") or {}
        except (OSError, ValueError):
            bias = {}
        points = bias.get("points") or b.step.nunique()
        pairs = bias.get("pairs") or (int(b.pairs.max()) if "pairs" in b and b.pairs.notna().any() else math.nan)
        rows.append({"run": run, "cfg_points": int(points), "cfg_pairs": pairs})
    return pd.DataFrame(rows, columns=["run", "cfg_points", "cfg_pairs"])


def _span(x: pd.Series) -> str:
    """The one value of ``x`` ("1000"), or its range where it differs ("1000–10000"); "?" if none."""
    v = sorted({int(y) for y in x if y == y})
    return "?" if not v else str(v[0]) if len(v) == 1 else f"{v[0]}–{v[-1]}"


def bias_curves(runs: Runs) -> pd.DataFrame:
    """Per (env, group, step): over the seeds that measured it, the mean of each seed's mean bias
    (``bias``), the std of those seed means (``seed_std``, ddof=1: the spread across seeds), the std
    of the bias over all seeds' pairs (``std``, pooled: mean within-seed variance + variance of the
    seed means), the mean normalised bias and its std across seeds; ``n`` seeds, and ``points`` and
    ``pairs`` per seed (a range "1000–10000" where the seeds differ)."""
    b = with_labels(runs.biases, runs.runs)
    if b.empty:
        return pd.DataFrame()
    b = b.merge(_bias_settings(runs), on="run")
    settings = b.groupby(["env_id", "group"]).agg(points=("cfg_points", _span), pairs=("cfg_pairs", _span))
    keys = ["env_id", "group", "method", "step"]
    rows = [
        {
            **dict(zip(keys, k)),
            "bias": x.bias_mean.mean(),
            "seed_std": x.bias_mean.std(ddof=1),
            "std": math.sqrt((x.bias_std**2).mean() + ((x.bias_mean - x.bias_mean.mean()) ** 2).mean()),
            "normalised": x.normalised_bias.mean(),
            "normalised_std": x.normalised_bias.std(ddof=1),
            "n": x.run.nunique(),
            **settings.loc[k[:2]].to_dict(),
        }
        for k, x in b.groupby(keys)
    ]
    return pd.DataFrame(rows)


def _seeds_x_pairs(n: int, pairs: str, points: str) -> str:
    return f"{n} seed{'' if n == 1 else 's'} × {pairs} pairs, at {points} points"


def fig_bias(runs: Runs, out: Path) -> Result:
    """Fig 3 (Q_pred − Q_true) beside Fig 12's normalised bias: per method the mean over seeds of
    each seed's mean bias over its pairs, with a band of ``BAND`` (the spread across seeds); the
    seeds × pairs behind each line in the title, or per line in the legend where they differ."""
    curves = bias_curves(runs)
    if curves.empty:
        return [], ["estimation bias (Figs 3, 12): no finished run has a bias.csv"]
    styles = report_styles(runs)
    written = []
    for env_id, c in curves.groupby("env_id"):
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.3))
        per = {
            method: _seeds_x_pairs(int(m.n.max()), m.pairs.iloc[0], m.points.iloc[0])
            for method, m in c.groupby("method")
        }
        same = len(set(per.values())) == 1
        for method, m in c.groupby("method"):
            label = method if same else f"{method} ({per[method]})"
            x = m.step.to_numpy()
            _band(ax, x, m.bias.to_numpy(), m.seed_std.to_numpy(), label, styles[method])
            _band(ax2, x, m.normalised.to_numpy(), m.normalised_std.to_numpy(), label, styles[method])
        for a in (ax, ax2):
            a.axhline(0, color="k", lw=0.6)
            a.set_xlabel("environment steps")
        n = c.groupby("method").n.max()
        what = next(iter(per.values())) if same else "seeds × pairs per line in the legend"
        ax.set(
            title=f"{env_id}: estimation bias Q_pred − Q_true (each seed's mean over its pairs)\n"
            f"{what}\n{band_text(n)}",  # three lines: two overrun the axes' width
            ylabel="bias",
        )
        ax2.set(
            title=f"normalised bias (REDQ's: per pair, then the mean)\n{band_text(n)}",
            ylabel="bias / max(|Q_true|, 10)",
        )
        ax.legend(fontsize=7)
        written.append(_save(fig, out / f"bias_{_slug(env_id)}.png"))
    return written, []


def return_vs_T_figure(env_id: str, runs: pd.DataFrame, styles: Styles | None = None) -> plt.Figure:
    """Final return (mean, error bars of ``BAND``) against T, a line per family, for the included
    runs ``runs`` of one env, in ``styles`` (default: a map of these families alone); the T axis
    (symlog, as T spans decades) has a tick at each T present."""
    styles = styles if styles is not None else colour_map(runs.family)
    fig, ax = plt.subplots(figsize=(6, 4))
    for family, f in runs.groupby("family"):
        s = f.groupby("T").final_return.agg(["mean", lambda x: x.std(ddof=1)]).sort_index()
        ax.errorbar(
            s.index, s["mean"], yerr=np.nan_to_num(s.iloc[:, 1]), marker="o", capsize=3, label=family, **styles[family]
        )
    n = runs.groupby(["family", "T"]).size()
    ax.set(title=f"{env_id}: final return vs T\n{band_text(n, 'bars')}", xlabel="T", ylabel="final return")
    ax.set_xscale("symlog", linthresh=1)
    ts = sorted(runs["T"].unique())
    ax.set_xticks(ts, [t_text(t) for t in ts])
    ax.xaxis.set_minor_locator(NullLocator())
    ax.legend(fontsize=7)
    return fig


def fig_return_vs_T(runs: Runs, out: Path) -> Result:
    """Final return against T, per family that ran more than one T in an env."""
    ok = runs.ok[runs.ok["T"].notna()]
    swept = ok.groupby(["env", "family"]).filter(lambda g: g["T"].nunique() > 1)
    if swept.empty:
        return [], ["final return vs temperature: no family ran more than one T in an env"]
    styles = report_styles(runs)
    return [
        _save(return_vs_T_figure(env_id, e, styles), out / f"return_vs_T_{_slug(env_id)}.png")
        for env_id, e in swept.groupby("env_id")
    ], []


def _without_clip(group: str) -> str:
    return json.dumps({k: v for k, v in json.loads(group).items() if k != "loss.clip"}, sort_keys=True)


def _no_clip(method: str) -> str:
    return re.sub(r",?clip=[^,)\]]*", "", method).replace("(,", "(").replace("()", "")


def fig_clip(runs: Runs, out: Path) -> Result:
    """Fig 8: return and EBR over training per clip range, where an SMSE setting ran several clips;
    each clip's line in its method's report colour, bands of ``BAND``."""
    ebr = _train_curves(runs, "ebr")
    curves = learning_curves(runs)
    if ebr.empty:
        return [], ["EBR vs clip range (Fig 8): no finished run logged EBR"]
    ebr = ebr[ebr["clip"] != ""].assign(
        setting=lambda d: d.group.map(_without_clip), label=lambda d: d.method.map(_no_clip)
    )
    swept = ebr.groupby(["env_id", "setting"]).filter(lambda g: g["clip"].nunique() > 1)
    if swept.empty:
        return [], ["EBR vs clip range (Fig 8): no SMSE setting ran more than one clip"]
    styles = report_styles(runs)
    written = []
    for (env_id, _), s in swept.groupby(["env_id", "setting"]):
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.3))
        returns = curves[(curves.env_id == env_id) & curves.method.isin(s.method.unique())]
        for (method, clip), m in s.groupby(["method", "clip"]):
            c = returns[returns.method == method]
            _band(ax, c.step.to_numpy(), c["mean"].to_numpy(), c["std"].to_numpy(), f"clip={clip}", styles[method])
            _band(ax2, m.step.to_numpy(), m["mean"].to_numpy(), m["std"].to_numpy(), f"clip={clip}", styles[method])
        ax.set(
            title=f"{env_id}: {s['label'].iloc[0]} return\n{band_text(_seeds(returns))}",
            xlabel="environment steps",
            ylabel="return",
        )
        ax2.set(title=f"effective batch ratio\n{band_text(_seeds(s))}", xlabel="environment steps", ylabel="EBR")
        ax.legend(fontsize=7)
        ax2.legend(fontsize=7)
        written.append(_save(fig, out / f"clip_{_slug(env_id)}_{_slug(s['label'].iloc[0])}.png"))
    return written, []


def fig_update_time(table: pd.DataFrame, path: Path) -> Path:
    """Fig 10: update time per training step (ms) per method, a bar each; ``table`` has columns
    method, ms (median) and optionally ms_low/ms_high (the spread over blocks)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    err = None
    if {"ms_low", "ms_high"} <= set(table.columns):
        err = np.vstack([table.ms - table.ms_low, table.ms_high - table.ms])
    ax.bar(table.method, table.ms, yerr=err, capsize=4, color="tab:blue")
    for x, v in enumerate(table.ms):
        ax.text(x, v / 2, f"{v:.2f}", ha="center", va="center", fontsize=8, color="white")
    whiskers = "; whiskers: fastest–slowest block" if err is not None else ""
    ax.set(
        ylabel="ms per training step (median block)",
        title=f"Update time per training step (Ant sizes, batch 256){whiskers}",
    )
    ax.tick_params(axis="x", labelrotation=20)
    return _save(fig, path)
