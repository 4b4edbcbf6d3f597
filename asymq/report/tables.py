"""The paper's tables from finished runs: numbers as DataFrames, rendered as Markdown and LaTeX.

Final return = a run's last evaluation; mean ± sample std (ddof=1) over seeds. Table 1 has one
column per method family (algo + loss + parameters other than T); where a family ran several T
in an env, the cell is the best T by mean final return, and says which (the paper: "for SMSE we
report best performance from a fixed grid-searched temperature").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from asymq.report.iqm import MIN_SEEDS_FOR_INTERVAL, iqm_ci
from asymq.report.runs import Runs, whole, with_labels


@dataclass
class Table:
    """A rendered table: header, string cells, the (row, col) cells set in bold, a caption."""

    name: str
    caption: str
    header: list[str]
    rows: list[list[str]]
    bold: set[tuple[int, int]] = field(default_factory=set)

    def markdown(self) -> str:
        cell = lambda i, j, s: f"**{s}**" if (i, j) in self.bold and s else s
        lines = [
            f"**{self.caption}**",
            "",
            "| " + " | ".join(self.header) + " |",
            "|" + "|".join("---" for _ in self.header) + "|",
        ]
        lines += ["| " + " | ".join(cell(i, j, s) for j, s in enumerate(r)) + " |" for i, r in enumerate(self.rows)]
        return "\n".join(lines) + "\n"

    def latex(self) -> str:
        esc = lambda s: (
            s.replace("\\", "/")
            .replace("&", r"\&")
            .replace("%", r"\%")
            .replace("_", r"\_")
            .replace("#", r"\#")
            .replace("±", r"$\pm$")
            .replace("*", r"$^*$")
        )
        cell = lambda i, j, s: rf"\textbf{{{esc(s)}}}" if (i, j) in self.bold and s else esc(s)
        body = [" & ".join(cell(i, j, s) for j, s in enumerate(r)) + r" \\" for i, r in enumerate(self.rows)]
        return (
            "\n".join(
                [
                    r"\begin{table}[t]",
                    r"\centering",
                    rf"\caption{{{esc(self.caption)}}}",
                    rf"\begin{{tabular}}{{l{'r' * (len(self.header) - 1)}}}",
                    r"\toprule",
                    " & ".join(esc(h) for h in self.header) + r" \\",
                    r"\midrule",
                    *body,
                    r"\bottomrule",
                    r"\end{tabular}",
                    r"\end{table}",
                ]
            )
            + "\n"
        )


def num(x: float, ref: float | None = None) -> str:
    """A number with decimals chosen by the magnitude of ``ref`` (default: x itself)."""
    if x is None or not math.isfinite(x):
        return "–" if x is None or math.isnan(x) else str(x)
    r = abs(x if ref is None else ref)
    return f"{x:.0f}" if r >= 100 else f"{x:.2f}" if r >= 1 else f"{x:.3g}"


def steps_label(x: float, _: object = None) -> str:
    """A step count, short: 0, 250k, 1M, 1.5M (also the figures' tick formatter)."""
    return f"{x / 1e6:g}M" if abs(x) >= 1e6 else f"{x / 1e3:g}k" if abs(x) >= 1e3 else f"{x:g}"


def seeds_text(n: int) -> str:
    return f"{n} seed{'' if n == 1 else 's'}"


def mean_std(m: float, s: float) -> str:
    return num(m) if math.isnan(s) else f"{num(m)} ± {num(s, m)}"


def final_stats(runs: Runs) -> pd.DataFrame:
    """One row per (env, group) of finished runs: n, mean and sample std of the final return."""
    ok = runs.ok
    agg = ok.groupby(["env", "group"], sort=False).agg(
        env_id=("env_id", "first"),
        discrete=("discrete", "first"),
        method=("method", "first"),
        family=("family", "first"),
        algo=("algo", "first"),
        loss=("loss", "first"),
        T=("T", "first"),
        n=("final_return", "size"),
        mean=("final_return", "mean"),
        std=("final_return", lambda x: x.std(ddof=1)),
        seeds=("seed", lambda x: sorted(x)),
    )
    return agg.reset_index().sort_values(["env", "method"], ignore_index=True)


def t_text(T: float) -> str:
    """A temperature as the tables and figures write it ("3", "0.5"; "" for a loss without T)."""
    return "" if math.isnan(T) else f"{T:g}"


def _best_per_family(stats: pd.DataFrame) -> pd.DataFrame:
    """Per (env, family) the group with the best mean final return: among its groups of at least
    MIN_SEEDS_FOR_INTERVAL seeds where it has any (one lucky seed of a T does not hide five)."""
    ranked = stats.assign(enough=stats.n >= MIN_SEEDS_FOR_INTERVAL).sort_values(["enough", "mean"], ascending=False)
    return ranked.groupby(["env", "family"], sort=False).head(1).drop(columns="enough")


def _env_table(best: pd.DataFrame, name: str, caption: str, t_columns: bool) -> Table:
    """Env rows × family columns, best mean per env in bold among the cells of at least
    MIN_SEEDS_FOR_INTERVAL seeds; a cell of fewer seeds than that, or than its row's most, says how many.
    ``t_columns``: T in its own column (Tables 3–4), else beside the number (Table 1)."""
    fams = sorted(best.family.unique())
    t_fams = [f for f in fams if best[best.family == f]["T"].notna().any()] if t_columns else []
    header = ["env", *[f"T ({f})" for f in t_fams], *fams]
    rows, bold = [], set()
    for i, (env_id, g) in enumerate(best.groupby("env_id", sort=True)):
        by = g.set_index("family")
        row = [env_id, *[t_text(by.loc[f, "T"]) if f in by.index else "" for f in t_fams]]
        for f in fams:
            if f not in by.index:
                row.append("")
                continue
            r = by.loc[f]
            notes = [f"T={t_text(r['T'])}"] if not t_columns and "T=" in r.method else []
            if r.n < g.n.max() or r.n < MIN_SEEDS_FOR_INTERVAL:
                notes.append(seeds_text(r.n))
            row.append(mean_std(r["mean"], r["std"]) + (f" ({', '.join(notes)})" if notes else ""))
        ranked = g[g.n >= MIN_SEEDS_FOR_INTERVAL]
        bold |= {
            (i, 1 + len(t_fams) + j)
            for j, f in enumerate(fams)
            if f in ranked.family.values and by.loc[f, "mean"] == ranked["mean"].max()
        }
        rows.append(row)
    return Table(name, caption, header, rows, bold)


def table1(stats: pd.DataFrame) -> Table | None:
    cont = stats[~stats.discrete]
    if cont.empty:
        return None
    return _env_table(
        _best_per_family(cont),
        "table1_final_return",
        "Table 1 style: final evaluation return, mean ± std (ddof=1) over seeds; where a method ran "
        "several T in an env, its cell is the T with the best mean (named beside it), as the paper's "
        f"Table 1 reports the best of its grid; best per env in bold, among cells of {MIN_SEEDS_FOR_INTERVAL} "
        "or more seeds",
        False,
    )


def table34(stats: pd.DataFrame) -> Table | None:
    disc = stats[stats.discrete]
    if disc.empty:
        return None
    return _env_table(
        _best_per_family(disc),
        "table34_discrete",
        "Tables 3–4 style: discrete games, final return mean ± std over seeds at the best T; best in "
        f"bold, among cells of {MIN_SEEDS_FOR_INTERVAL} or more seeds",
        True,
    )


def table2(stats: pd.DataFrame) -> Table | None:
    """Best T per env and family, for families that ran more than one T there."""
    swept = stats[stats["T"].notna()].groupby(["env", "family"]).filter(lambda g: g["T"].nunique() > 1)
    if swept.empty:
        return None
    best = _best_per_family(swept)
    fams = sorted(best.family.unique())
    rows = []
    for env_id, g in best.groupby("env_id", sort=True):
        by = g.set_index("family")
        here = swept[swept.env_id == env_id]
        tried = lambda f: ", ".join(t_text(t) for t in sorted(here[here.family == f]["T"]))
        cell = lambda r, f: f"{t_text(r['T'])} ({mean_std(r['mean'], r['std'])}; T ∈ {{{tried(f)}}})"
        rows.append([env_id, *[cell(by.loc[f], f) if f in by.index else "" for f in fams]])
    return Table(
        "table2_best_temperature",
        "Table 2 style: best T per env by mean final return, among T of "
        f"{MIN_SEEDS_FOR_INTERVAL} or more seeds where there are any (its return; the T tried)",
        ["env", *fams],
        rows,
    )


def learning_curves(runs: Runs) -> pd.DataFrame:
    """Mean, sample std and count of the evaluation return over seeds at each step, per (env, group)."""
    ev = with_labels(runs.evals, runs.runs)
    if ev.empty:
        return pd.DataFrame(
            columns=["env", "env_id", "group", "method", "algo", "discrete", "step", "mean", "std", "n", "time"]
        )
    return ev.groupby(["env", "env_id", "group", "method", "algo", "discrete", "step"], as_index=False).agg(
        mean=("return_mean", "mean"),
        std=("return_mean", lambda x: x.std(ddof=1)),
        n=("return_mean", "size"),
        time=("time", "mean"),
    )


def table5(runs: Runs) -> Table | None:
    """Best mean evaluation return, the step and wall-clock where the seeds' mean curve reached it,
    and FLOPs per member over the whole run (per-env-step FLOPs × steps)."""
    curves = learning_curves(runs)
    if curves.empty:
        return None
    ok = runs.ok
    rows = []
    for _, c in sorted(curves.groupby(["env_id", "group"]), key=lambda kv: (kv[0][0], kv[1].method.iloc[0])):
        b = c.loc[c["mean"].idxmax()]
        members = ok[ok.group == b.group]
        est = (members.flops_estimate * members.total_steps).mean()
        cnt = (members.flops_counted * members.total_steps).mean()
        rows.append(
            [
                b.env_id,
                b.method,
                mean_std(b["mean"], b["std"]),
                f"{int(b.step):,}",
                f"{b.time / 3600:.3g}",
                f"{members.wall_time_s.mean() / 3600:.3g}",
                f"{est:.3g}" if np.isfinite(est) else "–",
                f"{cnt:.3g}" if np.isfinite(cnt) else "–",
            ]
        )
    return Table(
        "table5_compute",
        "Table 5 style: best mean evaluation return over seeds, steps and wall-clock "
        "(hours) to reach it, and FLOPs per run (paper's estimate G·(2·Fwd·M + N·(Fwd + 2·Bwd)) and counted)",
        [
            "env",
            "method",
            "best mean return",
            "steps",
            "hours to best",
            "hours total",
            "FLOPs (estimate)",
            "FLOPs (counted)",
        ],
        rows,
    )


def iqm_stats(runs: Runs, reps: int, seed: int) -> pd.DataFrame:
    """Per (env, group): IQM of the seeds' final returns and its 95% stratified-bootstrap CI."""
    out = []
    for (env_id, _group), g in runs.ok.groupby(["env_id", "group"], sort=True):
        point, lo, hi = iqm_ci(g.final_return.to_numpy(), reps=reps, seed=seed)
        out.append(
            {
                "env_id": env_id,
                "method": g.method.iloc[0],
                "n": len(g),
                "mean": g.final_return.mean(),
                "std": g.final_return.std(ddof=1),
                "iqm": point,
                "ci_low": lo,
                "ci_high": hi,
            }
        )
    return pd.DataFrame(out).sort_values(["env_id", "method"], ignore_index=True) if out else pd.DataFrame(out)


def iqm_table(stats: pd.DataFrame, reps: int) -> Table | None:
    if stats.empty:
        return None
    rows = [
        [
            r.env_id,
            r.method,
            str(r.n),
            mean_std(r.mean, r.std),
            f"{num(r.iqm)} [{num(r.ci_low, r.iqm)}, {num(r.ci_high, r.iqm)}]"
            if r.n >= MIN_SEEDS_FOR_INTERVAL
            else f"{num(r.iqm)} ({seeds_text(r.n)}: no interval)",
        ]
        for r in stats.itertuples()
    ]
    return Table(
        "iqm",
        f"Final return per method: IQM over seeds with a 95% stratified-bootstrap CI ({reps} "
        "replicates, percentile method, as rliable)",
        ["env", "method", "seeds", "mean ± std", "IQM [95% CI]"],
        rows,
    )


def excluded_table(runs: Runs) -> Table | None:
    ex = runs.excluded
    if ex.empty and not runs.unreadable:
        return None
    rows = [
        [r.run_dir, r.method, whole(r.seed), str(r.status), f"{whole(r.step)}/{whole(r.total_steps)}", r.why_excluded]
        for r in ex.itertuples()
    ]
    rows += [[d, "?", "?", "?", "?", f"damaged: {why}"] for d, why in runs.unreadable]
    return Table(
        "runs_not_included",
        "Runs not included in any number (not finished, no evaluation, a file damaged, "
        "or a duplicate of a run counted: same config and seed)",
        ["run dir", "method", "seed", "status", "step", "why"],
        rows,
    )
