"""The paper's figures from finished runs, as PNG files (matplotlib, Agg backend).

Each ``fig_*`` function writes its files and returns ``(written, skipped)``: the paths, and a
sentence per figure whose data are absent (so the report's index can say why it is missing).
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import FuncFormatter, NullLocator  # noqa: E402

from asymq.report.runs import Runs, with_labels  # noqa: E402
from asymq.report.tables import learning_curves, steps_label, t_text  # noqa: E402

Result = tuple[list[Path], list[str]]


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


def _band(ax: plt.Axes, x: np.ndarray, m: np.ndarray, s: np.ndarray, label: str) -> None:
    """A mean line with a shaded band of ±s (no band where s is undefined, e.g. one seed)."""
    line, = ax.plot(x, m, label=label)
    s = np.nan_to_num(s)
    ax.fill_between(x, m - s, m + s, color=line.get_color(), alpha=0.2, linewidth=0)


def _train_curves(runs: Runs, column: str) -> pd.DataFrame:
    """Mean and std over seeds of a train.csv column at each step, per (env, group)."""
    tr = with_labels(runs.trains, runs.runs)
    if tr.empty or column not in tr:
        return pd.DataFrame()
    tr = tr[np.isfinite(tr[column])]
    return tr.groupby(["env", "env_id", "group", "method", "family", "loss", "loss_T", "clip", "step"], as_index=False,
                      dropna=False).agg(mean=(column, "mean"), std=(column, lambda x: x.std(ddof=1)))


def _per_env(curves: pd.DataFrame, out: Path, name: str, title: str, ylabel: str, scale: float = 1.0,
             **axes: str) -> list[Path]:
    """One figure per env of ``curves`` (env_id, method, step, mean, std): a line per method with a
    band of ±``scale`` std, saved as ``<name>_<env>.png``; ``title`` is formatted with the env_id."""
    return [_lines(c, out / f"{name}_{_slug(env_id)}.png", title.format(env_id), ylabel, scale, **axes)
            for env_id, c in curves.groupby("env_id")]


def _lines(curves: pd.DataFrame, path: Path, title: str, ylabel: str, scale: float = 1.0, **axes: str) -> Path:
    """One figure of ``curves`` (method, step, mean, std): a line per method with a band of
    ±``scale`` std, saved at ``path``."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for method, m in curves.groupby("method"):
        _band(ax, m.step.to_numpy(), m["mean"].to_numpy(), scale * m["std"].to_numpy(), method)
    ax.set(title=title, xlabel="environment steps", ylabel=ylabel, **axes)
    ax.legend(fontsize=7)
    return _save(fig, path)


def fig_learning_curves(runs: Runs, out: Path) -> Result:
    """Fig 5 (continuous: ±half a std over seeds) and Fig 6 (discrete games: ±one std)."""
    curves = learning_curves(runs)
    if curves.empty:
        return [], ["learning curves: no finished run has evaluations"]
    written = []
    for discrete, c in curves.groupby("discrete"):
        written += _per_env(c, out, "curves", "{}: evaluation return (±" + ("1" if discrete else "½") + " std over seeds)",
                            "return", scale=1.0 if discrete else 0.5)
    return sorted(written), []


def fig_curves_per_algo(runs: Runs, out: Path) -> Result:
    """Where an env ran more than one algorithm, a figure per (env, algorithm): its arms' evaluation
    return, mean ± one sample std over seeds, the seeds per arm in the legend. The per-env figures
    above draw every arm at once, at the paper's half std."""
    curves = learning_curves(runs)
    written = []
    for env_id, c in curves.groupby("env_id"):
        if c.algo.nunique() < 2:
            continue
        seeds = c.groupby("method").n.transform("max")
        c = c.assign(method=c.method + " (" + seeds.astype(str) + np.where(seeds == 1, " seed)", " seeds)"))
        written += [_lines(a, out / f"curves_{_slug(env_id)}_{_slug(algo)}.png",
                           f"{env_id}, {algo}: evaluation return (mean ± std over seeds)", "return")
                    for algo, a in c.groupby("algo")]
    return written, []


def fig_ebr(runs: Runs, out: Path) -> Result:
    """Fig 4c: the effective batch ratio over training, one line per temperature (and per
    asymmetric loss: SMSE*'s stays in its band; MSE's is 1 and left out)."""
    curves = _train_curves(runs, "ebr")
    curves = curves[curves.loss != "mse"] if len(curves) else curves
    if curves.empty:
        return [], ["EBR per temperature (Fig 4c): no finished run of an asymmetric loss logged EBR"]
    return _per_env(curves, out, "ebr", "{}: effective batch ratio (±1 std over seeds)", "EBR"), []


def fig_smse_star_T(runs: Runs, out: Path) -> Result:
    """Fig 4d: SMSE*'s temperature over training."""
    curves = _train_curves(runs, "T")
    curves = curves[curves.loss == "smse_star"] if len(curves) else curves
    if curves.empty:
        return [], ["SMSE* temperature (Fig 4d): no finished smse_star run"]
    return _per_env(curves, out, "smse_star_T", "{}: SMSE* temperature (±1 std over seeds)", "T", yscale="log"), []


def bias_curves(runs: Runs) -> pd.DataFrame:
    """Per (env, group, step): mean bias over seeds, the std of the bias over all seeds' pairs
    (pooled: mean within-seed variance + variance of the seed means), mean normalised bias."""
    b = with_labels(runs.biases, runs.runs)
    keys = ["env_id", "group", "method", "step"]
    rows = [{**dict(zip(keys, k)), "bias": x.bias_mean.mean(), "normalised": x.normalised_bias.mean(),
             "std": math.sqrt((x.bias_std ** 2).mean() + ((x.bias_mean - x.bias_mean.mean()) ** 2).mean())}
            for k, x in b.groupby(keys)] if len(b) else []
    return pd.DataFrame(rows)


def fig_bias(runs: Runs, out: Path) -> Result:
    """Fig 3 (mean of Q_pred − Q_true, shaded 0.25 std) beside Fig 12's normalised bias."""
    curves = bias_curves(runs)
    if curves.empty:
        return [], ["estimation bias (Figs 3, 12): no finished run has a bias.csv"]
    written = []
    for env_id, c in curves.groupby("env_id"):
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
        for method, m in c.groupby("method"):
            _band(ax, m.step.to_numpy(), m.bias.to_numpy(), 0.25 * m["std"].to_numpy(), method)
            ax2.plot(m.step, m.normalised, label=method)
        for a in (ax, ax2):
            a.axhline(0, color="k", lw=0.6)
            a.set_xlabel("environment steps")
        ax.set(title=f"{env_id}: estimation bias Q_pred − Q_true (±0.25 std)", ylabel="bias")
        ax2.set(title="normalised bias (REDQ's: per pair, then the mean)", ylabel="bias / max(|Q_true|, 10)")
        ax.legend(fontsize=7)
        written.append(_save(fig, out / f"bias_{_slug(env_id)}.png"))
    return written, []


def return_vs_T_figure(env_id: str, runs: pd.DataFrame) -> plt.Figure:
    """Final return (mean ± std over seeds) against T, a line per family, for the included runs
    ``runs`` of one env; the T axis (symlog, as T spans decades) has a tick at each T present."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for family, f in runs.groupby("family"):
        s = f.groupby("T").final_return.agg(["mean", lambda x: x.std(ddof=1)]).sort_index()
        ax.errorbar(s.index, s["mean"], yerr=np.nan_to_num(s.iloc[:, 1]), marker="o", capsize=3, label=family)
    ax.set(title=f"{env_id}: final return vs T (±1 std over seeds)", xlabel="T", ylabel="final return")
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
    return [_save(return_vs_T_figure(env_id, e), out / f"return_vs_T_{_slug(env_id)}.png")
            for env_id, e in swept.groupby("env_id")], []


def _without_clip(group: str) -> str:
    return json.dumps({k: v for k, v in json.loads(group).items() if k != "loss.clip"}, sort_keys=True)


def _no_clip(method: str) -> str:
    return re.sub(r",?clip=[^,)\]]*", "", method).replace("(,", "(").replace("()", "")


def fig_clip(runs: Runs, out: Path) -> Result:
    """Fig 8: return and EBR over training per clip range, where an SMSE setting ran several clips."""
    ebr = _train_curves(runs, "ebr")
    curves = learning_curves(runs)
    if ebr.empty:
        return [], ["EBR vs clip range (Fig 8): no finished run logged EBR"]
    ebr = ebr[ebr["clip"] != ""].assign(setting=lambda d: d.group.map(_without_clip), label=lambda d: d.method.map(_no_clip))
    swept = ebr.groupby(["env_id", "setting"]).filter(lambda g: g["clip"].nunique() > 1)
    if swept.empty:
        return [], ["EBR vs clip range (Fig 8): no SMSE setting ran more than one clip"]
    written = []
    for (env_id, _), s in swept.groupby(["env_id", "setting"]):
        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4))
        for (method, clip), m in s.groupby(["method", "clip"]):
            c = curves[curves.method == method]
            c = c[c.env_id == env_id]
            _band(ax, c.step.to_numpy(), c["mean"].to_numpy(), 0.5 * c["std"].to_numpy(), f"clip={clip}")
            _band(ax2, m.step.to_numpy(), m["mean"].to_numpy(), m["std"].to_numpy(), f"clip={clip}")
        ax.set(title=f"{env_id}: {s['label'].iloc[0]} return (±½ std)", xlabel="environment steps", ylabel="return")
        ax2.set(title="effective batch ratio (±1 std)", xlabel="environment steps", ylabel="EBR")
        ax.legend(fontsize=7)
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
    ax.set(ylabel="ms per training step (median block)",
           title=f"Update time per training step (Ant sizes, batch 256){whiskers}")
    ax.tick_params(axis="x", labelrotation=20)
    return _save(fig, path)
