"""The results page: the campaign's finished runs (``results/<stage>/<run>/``) beside the paper's
Table 1 and CleanRL's published returns (``published.yaml``, a source per table), with each
difference, its interval and a verdict; the page's prose is ``page.md``, a template.

    python -m asymq.report results --out docs/results --page docs/results.md

Final return = a run's last evaluation (the deterministic policy over ``eval_episodes`` episodes;
DQN acts ε-greedily with ``env.eval_epsilon``, 0.05 on MinAtar as CleanRL's evaluation does; the
page reads both from the runs' configs); mean ± sample std over seeds. Every difference of two arms'
means has Welch's 95% interval (asymq/report/stats.py says why), the percentile bootstrap beside it.
Verdicts of a loss against MSE (same env, algo and precision):

- **reproduced**: the interval excludes 0 on the side of the paper's difference;
- **not reproduced**: the interval excludes 0 on the other side, or excludes the paper's
  difference while holding 0 (the paper's effect is ruled out, no effect is not);
- **inconclusive**: anything else (at this many seeds the data cannot tell).

Each also says whether the paper's difference lies inside the interval, and each arm's mean as a
share of the paper's. Where the runs stop short of the paper's budget (stage 4 trains 1M of the 5M
frames of the MinAtar paper) only the direction is judged.

"Comparable" (DDPG with an asymmetric loss and one critic against TD3) and the bf16 parity rule are
equivalence tests (TOST) with a margin of ±10% of the reference arm's mean. The final return is the
headline; the mean over the last 10% of training and over all evaluations stand beside it, and the
page says where they point another way. Lost stretches (asymq/report/stretches.py) are listed per run.

A stage's notes, hand-written in ``results/<stage>/notes.md``, are placed under its section, followed
by ``standing.md``, where its unfinished runs stood when the campaign runner last stopped (written by
``asymq.campaign``).
"""

from __future__ import annotations

import functools
import math
import re
from pathlib import Path
from string import Template

import numpy as np
import pandas as pd
import yaml

from asymq.recorder import read_summary
from asymq.report import stats, stretches
from asymq.report.iqm import MIN_SEEDS_FOR_INTERVAL, iqm
from asymq.report.runs import T_LOSSES, load
from asymq.report.tables import num, seeds_text, steps_label

HERE = Path(__file__).parent
REPS = 10_000  # bootstrap replicates of the extra column


@functools.cache
def published() -> dict:
    """``published.yaml``: the paper's Tables 1 and 4 and CleanRL's returns, keyed for look-up."""
    raw = yaml.safe_load((HERE / "published.yaml").read_text())
    t1, t4 = raw["paper_table1"], raw["paper_table4"]
    paper = {
        (env, m["algo"], m["loss"]): tuple(cell)
        for env, row in t1["envs"].items()
        for m, cell in zip(t1["methods"], row["cells"])
    }
    minatar = {(c["env"], c["algo"], c["loss"]): (c["mean"], c["std"]) for c in t4["cells"]}
    return {
        "paper": paper,
        "minatar": minatar,
        "table1": t1,
        "table4": t4,
        "scale": {env: row["scale"] for env, row in t1["envs"].items()},
        "cleanrl": {(c["env"], c["algo"]): (c["mean"], c["std"]) for c in raw["cleanrl"]["cells"]},
        "cleanrl_meta": raw["cleanrl"],
        "cleanrl_sac": raw["cleanrl_sac_v2"],
    }


@functools.cache
def template() -> dict[str, Template]:
    """``page.md``'s blocks by name."""
    parts = re.split(r"^<!-- block: (\w+) -->\n", (HERE / "page.md").read_text(), flags=re.M)
    return {name: Template(body.rstrip("\n")) for name, body in zip(parts[1::2], parts[2::2])}


def block(name: str, **values) -> list[str]:
    return [template()[name].substitute(values), ""]


def _fmt(mean_std: tuple[float, float] | None) -> str:
    return "–" if mean_std is None else f"{num(mean_std[0])} ± {num(mean_std[1], mean_std[0])}"


def paper_of(env: str, algo: str, loss: str) -> tuple[float, float] | None:
    p = published()
    return p["paper"].get((env, algo, loss)) or p["minatar"].get((env, algo, loss))


def paper_steps(env: str, algo: str) -> int:
    """The budget of the paper's number: Table 4 (MinAtar) at 5M frames, Table 1 at 1M steps."""
    p = published()
    table = p["table4"] if any(k[:2] == (env, algo) for k in p["minatar"]) else p["table1"]
    return int(table["steps"])


def _power(n: int) -> str:
    """×10ⁿ as the paper's Table 1 heads its rows."""
    return "×10" + str(n).translate(str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹"))


def _paper(env: str, mean_std: tuple[float, float] | None) -> str:
    """A paper cell as the paper prints it (Table 1 per row in 10^scale; Table 4 at 5M frames)."""
    if mean_std is None:
        return "–"
    scale = published()["scale"].get(env)
    if scale is None:
        return f"{mean_std[0]:.2f} ± {mean_std[1]:.2f} (at {steps_label(paper_steps(env, 'dqn'))})"
    return f"{mean_std[0] / 10**scale:.2f} ± {mean_std[1] / 10**scale:.2f} ({_power(scale)})"


def _finished(runs) -> pd.DataFrame:
    """The finished runs, each with its stage (the name of its run dir's parent), an int seed and its
    three metrics (stats.run_metrics)."""
    ok = runs.ok.assign(stage=[Path(d).parent.name for d in runs.ok.run_dir], seed=runs.ok.seed.astype(int))
    metrics = [
        stats.run_metrics(
            runs.evals[runs.evals.run == r.run], int(r.total_steps if pd.notna(r.total_steps) else r.step)
        )
        for r in ok.itertuples()
    ]
    return ok.assign(**{k: [m[k] for m in metrics] for k in stats.METRICS})


def arithmetic(runs, run_ids) -> dict[str, int]:
    """How a bf16 arm's runs computed: runs with every segment on a CPU with bf16 instructions
    ("native"), any segment without ("as fp32 products"), or nothing recorded."""
    counts = {"native": 0, "as fp32 products": 0, "not recorded": 0}
    for d in runs.runs[runs.runs.run.isin(run_ids)].run_dir:
        flags = {
            (g.get("machine") or {}).get("bf16_instructions") for g in (read_summary(Path(d)) or {}).get("segments", [])
        }
        counts["as fp32 products" if False in flags else "native" if flags == {True} else "not recorded"] += 1
    return counts


def arms(runs) -> pd.DataFrame:
    """One row per (env, algo, loss, precision, method) of finished runs: their stages, seeds, final
    returns and the other two metrics per seed, mean ± std, IQM, and for bf16 how its runs computed."""
    ok = _finished(runs)
    rows = []
    for (env, algo, loss, precision, method), g in ok.groupby(
        ["env", "algo", "loss", "precision", "method"], sort=True
    ):
        r = g.final_return.to_numpy(float)
        rows.append(
            {
                "stage": ", ".join(sorted(set(g.stage))),
                "env": env,
                "env_id": g.env_id.iloc[0],
                "algo": algo,
                "loss": loss,
                "T": g["T"].iloc[0],
                "precision": precision,
                "method": method,
                "n": len(r),
                "seeds": sorted(int(s) for s in g.seed),
                "runs": list(g.run),
                "steps": int(g.step.max()),
                "returns": r,
                "mean": r.mean(),
                **{f"m_{k}": g[k].to_numpy(float) for k in stats.METRICS},
                "std": r.std(ddof=1) if len(r) > 1 else math.nan,
                "iqm": iqm(r),
                "arithmetic": arithmetic(runs, g.run) if precision == "bf16" else None,
            }
        )
    return pd.DataFrame(rows)


def _env_id(env: str) -> str:
    """The gymnasium id asymq's conf/env/<env>.yaml trains (Swimmer-v4)."""
    from omegaconf import OmegaConf

    from asymq.config import CONF_DIR, option_value

    raw = OmegaConf.to_container(OmegaConf.load(CONF_DIR / "env" / f"{env}.yaml"), resolve=False)["id"]
    return str(raw).replace("${.version}", str(option_value("env", env, "version")))


def table1_layout(table: pd.DataFrame) -> tuple[list[str], list[list[str]], list[str]]:
    """The paper's Table 1 as it prints it: its six envs as rows (in its order, in its units per row),
    its nine methods as columns; each cell asymq's mean ± std over seeds beside the paper's, or "–"
    where asymq has no finished run. Where an env holds several arms of one method (another T, another
    precision), the cell takes the fp32 arm with the most seeds and then the best mean, and says which;
    the notes returned name every such choice."""
    t1 = published()["table1"]
    header = ["env", *(m["label"] for m in t1["methods"])]
    rows, notes = [], []
    for env, row in t1["envs"].items():
        scale = 10 ** row["scale"]
        env_id = next(iter(table[table.env == env].env_id), None) or _env_id(env)
        cells = []
        for m, (pm, ps) in zip(t1["methods"], row["cells"]):
            arms = table[(table.env == env) & (table.algo == m["algo"]) & (table.loss == m["loss"])]
            paper = f"paper {pm / scale:.2f} ± {ps / scale:.2f}"
            if arms.empty:
                cells.append(f"– ({paper})")
                continue
            ranked = arms.assign(fp32=arms.precision == "fp32").sort_values(["fp32", "n", "mean"], ascending=False)
            a = ranked.iloc[0]
            which = [
                w
                for w in (
                    f"T={a['T']:g}" if a.loss in T_LOSSES and not math.isnan(a["T"]) else "",
                    a.precision if a.precision != "fp32" else "",
                    seeds_text(a.n) if a.n < 5 else "",
                )
                if w
            ]
            spread = "" if math.isnan(a["std"]) else f" ± {a['std'] / scale:.2f}"  # one seed: no std
            cells.append(
                f"{a['mean'] / scale:.2f}{spread}" + (f" [{', '.join(which)}]" if which else "") + f" ({paper})"
            )
            if len(arms) > 1:
                notes.append(f"{env_id} {m['label']}: {a.method} of {', '.join(arms.method)}")
        rows.append([f"{env_id} ({_power(row['scale'])})", *cells])
    return header, rows, notes


def precision_cell(arm: pd.Series) -> str:
    """The precision of an arm, and for bf16 how many of its runs multiplied as fp32 products."""
    a = arm.get("arithmetic")
    if not isinstance(a, dict) or not a["as fp32 products"]:
        return arm.precision
    return f"{arm.precision} ({a['as fp32 products']} of {arm.n} as fp32 products)"


Planned = dict[tuple[str, str, str, str], int]  # (env, algo, loss, precision) -> seeds the campaign plans


def _due(planned: Planned, *arms: pd.Series) -> int:
    """The seeds the campaign plans for the least-planned of ``arms``."""
    return min(planned.get((a.env, a.algo, a.loss, a.precision), 0) for a in arms)


def _versus(arm: pd.Series, base: pd.Series, planned: Planned, judge) -> dict:
    """``arm`` − ``base``: Welch's difference of their final returns (and of the other two metrics),
    the bootstrap beside it, and ``judge(welch)`` once every planned seed of both arms is in (else
    "no verdict yet")."""
    n, due = min(arm.n, base.n), _due(planned, arm, base)
    enough = n >= MIN_SEEDS_FOR_INTERVAL
    welch = {k: stats.welch(base[f"m_{k}"], arm[f"m_{k}"]) if enough else None for k in stats.METRICS}
    diff = float(arm.returns.mean() - base.returns.mean())
    mixed = arithmetic_note(arm, base)
    return {
        "env_id": arm.env_id,
        "vs": f"{arm.method} − {base.method}",
        "diff": diff,
        "n": n,
        "welch": welch,
        "boot": stats.bootstrap(base.returns, arm.returns, REPS) if enough else None,
        "scale": max(abs(arm["mean"]), abs(base["mean"])),
        "judged": enough and n >= due,
        "verdict": f"no verdict yet: {n} of {due} seeds finished"
        if n < due
        else f"no verdict: {seeds_text(n)}"
        if not enough
        else judge(welch["final"]) + mixed,
    }


def arithmetic_note(arm: pd.Series, base: pd.Series) -> str:
    """Where two bf16 arms computed differently (one's runs as fp32 products more than the other's), the
    verdict says so: it then compares two kinds of arithmetic as well as two methods."""
    a, b = arm.get("arithmetic"), base.get("arithmetic")
    if not isinstance(a, dict) or not isinstance(b, dict) or a == b:
        return ""
    counts = lambda c: ", ".join(f"{n} {kind}" for kind, n in c.items() if n)
    return f" (bf16 arithmetic differs: {base.method} {counts(b)}; {arm.method} {counts(a)})"


def _interval(c: dict, d: stats.Difference | None = None, ref: float | None = None) -> str:
    """A difference and its interval ("d [lo, hi]"), Welch's of the final return unless ``d``; with
    fewer than MIN_SEEDS_FOR_INTERVAL seeds in an arm, the difference alone. All at one precision, set
    by ``ref`` or else by the largest of the arms' means and the three numbers (a Hopper difference of
    42 is printed as returns are, "42", not "41.76")."""
    if c["n"] < MIN_SEEDS_FOR_INTERVAL:
        return f"{num(c['diff'], ref or c['scale'])} ({seeds_text(c['n'])}: no interval)"
    d = d or c["welch"]["final"]
    r = ref if ref is not None else max(abs(d.diff), abs(d.lo), abs(d.hi), c.get("scale", 0))
    return f"{num(d.diff, r)} [{num(d.lo, r)}, {num(d.hi, r)}]"


def _paper_difference(env: str, arm: tuple[str, str], base: tuple[str, str]) -> float | None:
    """The paper's mean of (algo, loss) ``arm`` minus that of ``base`` on ``env``, where it gives both."""
    p_arm, p_base = paper_of(env, *arm), paper_of(env, *base)
    return p_arm[0] - p_base[0] if p_arm and p_base else None


def verdict(lo: float, hi: float, paper: float | None, n: int, short_of: str | None = None) -> str:
    """A loss against MSE from the interval [lo, hi] of their difference. ``short_of``: where the runs
    stop short of the paper's budget (e.g. "1M of the paper's protocol's 5M steps"); then only the
    direction is judged: a difference measured earlier in training says nothing about the size of the
    paper's."""
    if paper is None:
        return f"no paper number; the interval {'lies above' if lo > 0 else 'lies below' if hi < 0 else 'holds'} 0"
    if paper == 0:
        return f"the paper's difference is 0; the interval {'excludes' if lo > 0 or hi < 0 else 'holds'} it"
    at = f" at {short_of}" if short_of else ""
    side = math.copysign(1, paper)
    if (lo > 0 and side > 0) or (hi < 0 and side < 0):
        return "reproduced" + at
    if lo > 0 or hi < 0:
        return "not reproduced: the opposite direction" + at
    if not short_of and not lo <= paper <= hi:
        return "not reproduced: the paper's difference lies outside the interval"
    return f"inconclusive at {n} seeds" + (f" and {short_of}" if short_of else "")


def consistency(c: dict, paper: float | None, short_of: str | None) -> str:
    """Whether the paper's difference lies inside asymq's interval of the final return."""
    if paper is None:
        return "–"
    if short_of:
        return "not judged: the paper's is at its own budget"
    if c["n"] < MIN_SEEDS_FOR_INTERVAL:
        return "–"
    d = c["welch"]["final"]
    if d.holds(paper):
        return "consistent with the paper"
    return f"not consistent with the paper: its {num(paper, c['scale'])} lies {'above' if paper > d.hi else 'below'} the interval"


def standing(arm: pd.Series, short_of: str | None) -> str:
    """An arm's mean against the paper's number for it: "2946 of 4150 (71%)"."""
    p = paper_of(arm.env, arm.algo, arm.loss)
    if p is None:
        return f"{num(arm['mean'])} (no paper number)"
    at = f" at {steps_label(paper_steps(arm.env, arm.algo))}" if short_of else ""
    return f"{num(arm['mean'])} of {num(p[0])}{at} ({arm['mean'] / p[0]:.0%})"


def _base(table: pd.DataFrame, arm: pd.Series, algo: str) -> pd.Series | None:
    """The MSE arm of ``algo`` on ``arm``'s env at its precision."""
    base = table[
        (table.env == arm.env) & (table.algo == algo) & (table.loss == "mse") & (table.precision == arm.precision)
    ]
    return None if base.empty else base.iloc[0]


def comparisons(table: pd.DataFrame, planned: Planned | None = None) -> list[dict]:
    """Each non-MSE arm against the MSE arm of its env, algo and precision. ``planned``: the seeds
    the campaign plans per cell; a cell with fewer finished gets no verdict yet."""
    out, planned = [], planned or {}
    for _, arm in table[table.loss != "mse"].iterrows():
        base = _base(table, arm, arm.algo)
        if base is None:
            continue
        paper = _paper_difference(arm.env, (arm.algo, arm.loss), (arm.algo, "mse"))
        steps, full = min(arm.steps, base.steps), paper_steps(arm.env, arm.algo)
        short_of = f"{steps_label(steps)} of the paper's protocol's {steps_label(full)} steps" if steps < full else None
        c = _versus(arm, base, planned, lambda w: verdict(w.lo, w.hi, paper, min(arm.n, base.n), short_of))
        out.append(
            {
                **c,
                "iqm": (base.iqm, arm.iqm),
                "paper": paper,
                "short_of": short_of,
                "consistent": consistency(c, paper, short_of),
                "standing": f"{standing(base, short_of)}; {standing(arm, short_of)}",
            }
        )
    return out


def equivalences(base: pd.Series, arm: pd.Series, judge) -> dict[str, str] | None:
    """The equivalence verdict of each metric (stats.METRICS), each with a margin of ±10% of the
    reference arm's mean of that metric; None with fewer than MIN_SEEDS_FOR_INTERVAL seeds."""
    if min(arm.n, base.n) < MIN_SEEDS_FOR_INTERVAL:
        return None
    out = {}
    for k in stats.METRICS:
        a, b = base[f"m_{k}"], arm[f"m_{k}"]
        out[k] = judge(stats.equivalence(a, b, stats.EQUIVALENCE_MARGIN * abs(a.mean())))
    return out


def _tost_versus(arm: pd.Series, base: pd.Series, planned: Planned, verdict_of) -> dict:
    """``arm`` − ``base`` (``_versus``) judged by ``verdict_of(Equivalence)`` with a margin of ±10% of
    ``base``'s mean, with the 90% interval and each metric's verdict (``equivalences``)."""
    margin = stats.EQUIVALENCE_MARGIN * abs(base["mean"])
    e = stats.equivalence(base.returns, arm.returns, margin) if min(arm.n, base.n) >= MIN_SEEDS_FOR_INTERVAL else None
    c = _versus(arm, base, planned, lambda w: verdict_of(e))  # judged only with enough seeds, so e is there
    return {**c, "margin": margin, "tost90": e.at90 if e else None, "equivalence": equivalences(base, arm, verdict_of)}


def against_td3(table: pd.DataFrame, planned: Planned | None = None) -> list[dict]:
    """The paper's headline: each DDPG arm with an asymmetric loss (one critic) against TD3 with MSE
    (two critics, clipped double Q) on the same env and precision, by the equivalence test, once every
    planned seed of both arms is in."""
    out, planned = [], planned or {}
    for _, arm in table[(table.algo == "ddpg") & (table.loss != "mse")].iterrows():
        base = _base(table, arm, "td3")
        if base is None:
            continue
        c = _tost_versus(arm, base, planned, lambda e: stats.equivalence_verdict(e, "TD3"))
        paper = _paper_difference(arm.env, ("ddpg", arm.loss), ("td3", "mse"))
        out.append(
            {
                **c,
                "means": (base["mean"], arm["mean"]),
                "paper": paper,
                "consistent": consistency(c, paper, None),
                "standing": f"{standing(base, None)}; {standing(arm, None)}",
            }
        )
    return out


def precision_checks(table: pd.DataFrame, planned: Planned | None = None) -> list[dict]:
    """Each arm trained at another precision than fp32 against the fp32 arm of the same env, algo,
    loss and T, by the equivalence test, once every planned seed is in."""
    out, planned = [], planned or {}
    for _, arm in table[table.precision != "fp32"].iterrows():
        same_t = table["T"].isna() if math.isnan(arm["T"]) else table["T"] == arm["T"]
        base = table[
            (table.env == arm.env)
            & (table.algo == arm.algo)
            & (table.loss == arm.loss)
            & (table.precision == "fp32")
            & same_t
        ]
        if base.empty:
            continue
        base = base.iloc[0]
        c = _tost_versus(arm, base, planned, lambda e, p=arm.precision: parity_verdict(p, e))
        out.append(
            {
                **c,
                "fp32": (base["mean"], base["std"]),
                "other": (arm["mean"], arm["std"]),
                "rel": c["diff"] / abs(base["mean"]) if base["mean"] else math.nan,
                "arithmetic": arm.get("arithmetic"),
                "what": f"{arm.env_id} {arm.method}",
            }
        )
    return out


def unmatched_ddpg(table: pd.DataFrame, planned: Planned | None = None) -> str:
    """A sentence naming the DDPG arms with an asymmetric loss that have no finished TD3 arm at their
    precision: those whose TD3 arm the campaign plans (``planned``) apart from those with none planned."""
    planned = planned or {}
    due, none = [], []
    for _, a in table[(table.algo == "ddpg") & (table.loss != "mse")].iterrows():
        if _base(table, a, "td3") is None:
            (due if planned.get((a.env, "td3", "mse", a.precision)) else none).append(f"{a.env_id} {a.method}")
    sentences = [
        (due, "Their TD3 arm still training, so not set against one yet"),
        (none, "Without a TD3 arm at their precision, so not set against one"),
    ]
    return " ".join(f"{text}: {', '.join(arms)}." for arms, text in sentences if arms)


def untested_bf16(table: pd.DataFrame) -> str:
    """A sentence naming the bf16 arms whose (env, algo) no parity row measured."""
    tested = {
        (a.env, a.algo)
        for _, a in table[table.precision != "fp32"].iterrows()
        if not table[
            (table.env == a.env) & (table.algo == a.algo) & (table.loss == a.loss) & (table.precision == "fp32")
        ].empty
    }
    left = [
        f"{a.env_id} {a.method}"
        for _, a in table[table.precision == "bf16"].iterrows()
        if (a.env, a.algo) not in tested
    ]
    return (
        "The bf16 arms whose env and algorithm no parity row measured, trained at bf16 on this row's verdict: "
        f"{', '.join(left)}; their comparisons are between bf16 arms, and no claim here covers their precision."
        if left
        else ""
    )


def parity_verdict(precision: str, e: stats.Equivalence) -> str:
    """The parity rule: bf16 learns as fp32 when the equivalence test passes."""
    if e.equivalent:
        side = {1: "above", -1: "below", 0: ""}[e.at95.side()]
        return f"{precision} learns as fp32: equivalent within the margin" + (
            f", though {side} fp32 (the 95% interval excludes 0)" if side else ""
        )
    return f"{precision} does not pass: " + stats.equivalence_verdict(e, "fp32").replace(
        "not shown equivalent", "not shown equivalent to fp32"
    )


SIDE = {1: "lies above 0", -1: "lies below 0", 0: "holds 0"}


def sparse_windows(runs) -> str:
    """A sentence naming the envs whose runs hold a single evaluation in the last 10% of training
    (evaluations far apart, as MinAtar's 100k): there that metric is the final return."""
    single = set()
    for r in runs.ok.itertuples():
        ev = runs.evals[runs.evals.run == r.run]
        total = int(r.total_steps if pd.notna(r.total_steps) else r.step)
        if (ev.step > (1 - stats.LAST_FRACTION) * total).sum() <= 1:
            single.add(r.env_id)
    return (
        f"On {', '.join(sorted(single))} the evaluations are too far apart for the last 10% to hold more than "
        "the final one: there it is the final return again."
        if single
        else ""
    )


def direction(d: stats.Difference | None) -> str:
    return "–" if d is None else SIDE[d.side()]


def disagreements(comps: list[dict]) -> list[str]:
    """A sentence per judged comparison where the last-10% or all-evaluations interval lies on
    another side of 0 than the final return's."""
    out = []
    for c in comps:
        if not c["judged"]:
            continue
        final = c["welch"]["final"]
        other = [
            f"{stats.METRICS[k]} it {direction(c['welch'][k])} ({_interval(c, c['welch'][k])})"
            for k in ("last10", "auc")
            if c["welch"][k].side() != final.side()
        ]
        if other:
            out.append(
                f"- {c['env_id']}, {c['vs']}: the final return's interval {direction(final)} "
                f"({_interval(c)}), but for the " + ", and for the ".join(other) + "."
            )
        eq = c.get("equivalence")
        kind = lambda v: v.split(":")[0].split(",")[0]
        changed = [k for k in ("last10", "auc") if eq and kind(eq[k]) != kind(eq["final"])]
        if changed:
            out.append(
                f'- {c["env_id"]}, {c["vs"]}: the equivalence test gives "{kind(eq["final"])}" on the final '
                "return, but "
                + ", and ".join(f'"{kind(eq[k])}" on the {stats.METRICS[k]}' for k in changed)
                + " (each with a margin of ±10% of the reference arm's mean of that metric): the verdict holds for "
                "the final return only."
            )
    return out


def loss_asymmetry(runs, table: pd.DataFrame) -> tuple[list[list[str]], list[str]]:
    """Per arm with an asymmetric loss: the range of its softmax weights and its EBR over training
    (train.csv), and a sentence for each arm whose EBR stayed above 0.99 (then the loss is nearly MSE)."""
    rows, nearly = [], []
    for _, arm in table[table.loss != "mse"].iterrows():
        tr = runs.trains[runs.trains.run.isin(arm.runs)]
        if tr.empty or "ebr" not in tr or tr.ebr.dropna().empty:
            continue
        ebr = tr.ebr.dropna().to_numpy(float)
        lo, hi = (
            (float(np.nanmin(tr.w_min)), float(np.nanmax(tr.w_max)))
            if "w_min" in tr and tr.w_min.notna().any()
            else (math.nan, math.nan)
        )
        p5, med, p95 = np.percentile(ebr, [5, 50, 95])
        weights = "–" if math.isnan(lo) else f"[{lo:.3g}, {hi:.3g}]"
        rows.append([arm.env_id, arm.method, weights, f"{med:.3f} ({p5:.3f}–{p95:.3f})"])
        if med > 0.99:
            nearly.append(
                f"{arm.method} on {arm.env_id}: the weights stay within {weights} and the EBR is {med:.3f}, so "
                "at this T the loss is nearly MSE, and its difference from MSE says little about asymmetry."
            )
    return rows, nearly


def seed_rows(runs) -> tuple[list[str], list[list[str]]]:
    """Every finished run's final return, one row per arm (env, method, stage) and a column per seed,
    so no seed's number needs copying by hand into a stage's notes."""
    ok = _finished(runs)
    seeds = sorted(set(ok.seed))
    rows = []
    for (env_id, method, stage), g in ok.groupby(["env_id", "method", "stage"], sort=True):
        by_seed = dict(zip(g.seed, g.final_return))
        rows.append([env_id, method, stage, *(num(by_seed[k]) if k in by_seed else "–" for k in seeds)])
    return ["env", "method", "stage", *(f"seed {k}" for k in seeds)], rows


def short_commit(commit: str | None) -> str:
    """A commit as 12 hex digits, keeping the ``+dirty`` mark of uncommitted changes."""
    return "?" if not commit else commit[:12] + ("+dirty" if commit.endswith("+dirty") else "")


def machine_label(m: dict) -> str:
    """A segment's machine as the run table shows it: CPU model, x86 family/model where recorded, cores."""
    ident = f" (family/model {m['cpu_id']})" if m.get("cpu_id") else ""
    cores = m.get("cores", "?")
    return f"{m.get('cpu', '?')}{ident}, {cores} core{'' if cores == 1 else 's'}"


AS_FP32 = "as fp32 products"  # a bf16 run's segments on a CPU without bf16 instructions (nets.BF16_AS_FP32)
NOT_RECORDED = "bf16 instructions not recorded"  # segments from before the recorder noted them


def precision_label(precision: str, segments: list[dict]) -> str:
    """A run's precision as the run table shows it: a bf16 run that trained on a CPU without bf16
    instructions says so (its bf16 layers multiplied their bf16 operands in fp32), "in part" where
    another segment recorded a CPU with them; one whose segments predate the record says that."""
    flags = {g.get("machine", {}).get("bf16_instructions") for g in segments}
    if precision != "bf16" or flags == {True}:
        return precision
    if False not in flags:
        return f"bf16 ({NOT_RECORDED})"
    return f"bf16 ({AS_FP32}{' in part' if True in flags else ''})"


def run_rows(runs) -> list[list[str]]:
    """Per finished run: where, how long, how fast, at what precision, on which machine and commit."""
    rows = []
    for r in runs.ok.sort_values(["run_dir"]).itertuples():
        s = read_summary(Path(r.run_dir)) or {}
        segments = s.get("segments") or []
        # each machine and commit once, in the order the run's segments first trained on them
        commits = list(dict.fromkeys(short_commit(g.get("commit")) for g in segments)) or ["(not recorded)"]
        machines = list(dict.fromkeys(machine_label(g["machine"]) for g in segments if g.get("machine"))) or [
            "(not recorded)"
        ]
        wall = float(s.get("wall_time_s") or math.nan)
        members = int(s.get("members") or 1)
        # pack sizes per start or resume (a relaunch can re-split a pack): member-steps weighted by steps.
        # A segment from before summaries recorded its pack size shows "?", and then member-steps/s is unknown.
        sizes = [g["members"] if g.get("members") else None for g in segments] or [members]
        starts = [int(g.get("from_step") or 0) for g in segments] or [0]
        spans = np.diff(starts + [int(r.step)]).clip(0)
        if None in sizes:
            member_steps = math.nan
        else:
            member_steps = float((np.array(sizes) * spans).sum()) if spans.sum() else members * int(r.step)
        pack = " → ".join("?" if m is None else str(m) for i, m in enumerate(sizes) if i == 0 or m != sizes[i - 1])
        train, logs = _logs_of(runs, r.run)
        split = stretches.wall_split(train, s, logs)
        hours = [f"{split[k] / 3600:.1f}" for k in ("trained_s", "retrained_s", "stalled_s")]
        rows.append(
            [
                f"{Path(r.run_dir).parent.name}/{Path(r.run_dir).name}",
                str(int(r.seed)),
                num(r.final_return),
                f"{wall / 3600:.1f}",
                *hours,
                f"{int(r.step) / wall:.0f}" if wall > 0 else "–",
                f"{member_steps / wall:.0f}" if wall > 0 and member_steps == member_steps else "–",
                pack,
                precision_label(str(s.get("precision", "?")), segments),
                "; ".join(machines),
                ", ".join(commits),
            ]
        )
    return rows


def _logs_of(runs, run: int) -> tuple[pd.DataFrame, list[pd.DataFrame]]:
    """A run's train.csv rows and its other logs (whose rows stretches.py reads as time spent too)."""
    return runs.trains[runs.trains.run == run], [runs.evals[runs.evals.run == run], runs.biases[runs.biases.run == run]]


def lost_rows(runs) -> list[list[str]]:
    """One row per lost stretch of a finished run (stretches.lost_stretches)."""
    rows = []
    for r in runs.ok.sort_values(["run_dir"]).itertuples():
        s = read_summary(Path(r.run_dir)) or {}
        train, logs = _logs_of(runs, r.run)
        for st in stretches.lost_stretches(train, s, logs):
            to = (
                f"{st.to_step:,}"
                if st.exact
                else "unknown"
                if st.to_step is None
                else f"about {steps_label(round(st.to_step, -3))} or more"
            )
            rows.append(
                [
                    f"{Path(r.run_dir).parent.name}/{Path(r.run_dir).name}",
                    f"{st.from_step:,}",
                    to,
                    f"{st.lost_s / 3600:.2f}",
                    "recorded" if st.exact else "estimated from the time jump",
                ]
            )
    return rows


def table_md(header: list[str], rows: list[list[str]]) -> str:
    return (
        "\n".join(
            [
                "| " + " | ".join(header) + " |",
                "|" + "|".join("---" for _ in header) + "|",
                *["| " + " | ".join(r) + " |" for r in rows],
            ]
        )
        + "\n"
    )


def planned_seeds() -> Planned:
    """How many seeds the campaign plans per (env, algo, loss, precision) cell."""
    from asymq.campaign import stage_jobs

    seeds: dict[tuple[str, str, str, str], set] = {}
    for jobs in stage_jobs().values():
        for j in jobs:
            seeds.setdefault((j["env"], j["algo"], j["loss"], j["precision"]), set()).add(j["seed"])
    return {cell: len(s) for cell, s in seeds.items()}


def _status(run_dir: Path) -> str | None:
    from asymq.campaign import summary_of  # {} for a damaged summary.json: not finished; listed under "Runs left out"

    return summary_of(run_dir).get("status")


def campaign_plan(results: Path) -> list[list[str]]:
    """Per stage of conf/campaign: what it runs (its preset's first comment line), at what precision,
    how many runs, how many of them results/ holds finished, and the paper's numbers for its cells."""
    from asymq.campaign import CONF, stage_jobs

    rows = []
    for stage, jobs in stage_jobs().items():
        path = CONF / f"{stage}.yaml"
        comment = " ".join(ln.lstrip("# ") for ln in path.read_text().splitlines()[1:] if ln.startswith("#"))
        what = re.split(r" \(paper Table [14]", comment.split(": ", 1)[-1].split(". ")[0])[
            0
        ]  # its paper cells have a column
        cells = sorted({(j["env"], j["algo"], j["loss"]) for j in jobs})
        done = [p for p in (results / stage).glob("*/summary.json") if _status(p.parent) == "finished"]
        paper = "; ".join(
            f"{a}+{loss}: {_paper(e, paper_of(e, a, loss))}" for e, a, loss in cells if paper_of(e, a, loss)
        )
        precision = ", ".join(sorted({j["precision"] for j in jobs}))
        rows.append([stage, what, precision, str(len(jobs)), str(len(done)), paper or "–"])
    return rows


def evaluation_protocol(runs) -> str:
    """How the final evaluations were run, read from the runs' configs: episodes per evaluation, and
    the ε of the ε-greedy evaluation where an algorithm has one (DQN)."""
    if runs is None or runs.runs.empty:
        return "no run yet"
    df = runs.runs
    episodes = "/".join(str(int(n)) for n in sorted(df.eval_episodes.dropna().unique())) or "?"
    greedy = df[df.eval_epsilon.notna()]
    text = f"{episodes} episodes, deterministic policy"
    for algo, eps in sorted({(a, float(e)) for a, e in zip(greedy.algo, greedy.eval_epsilon)}):
        text += f"; {algo.upper()} ε-greedy with ε = {eps:g}"
    return text


def write_page(results: Path, page: Path, report_dir: Path) -> Path:
    """Write the results page for the runs under ``results`` (the report's files in ``report_dir``)."""
    from asymq.campaign import STANDING
    from asymq.report.figures import BAND

    runs = load([results]) if any(results.glob("**/.hydra/config.yaml")) else None
    table = arms(runs) if runs is not None else pd.DataFrame()
    rel = lambda p: Path(p).resolve().relative_to(page.parent.resolve()).as_posix()
    pub, margin = published(), f"{stats.EQUIVALENCE_MARGIN:.0%}"
    level = f"{stats.LEVEL:.0%}"
    excluded = 0 if runs is None else len(runs.excluded) + len(runs.unreadable)
    left_out = (
        f"{excluded} run director{'y is' if excluded == 1 else 'ies are'} left out of every number, each with "
        "its reason under [Runs left out](#runs-left-out)."
        if excluded
        else "No run is left out."
    )
    lines = block("intro", protocol=evaluation_protocol(runs), level=level, margin=margin, left_out=left_out)
    lines += block(
        "campaign",
        table=table_md(
            ["stage", "what", "precision", "runs", "finished", "paper (Table 1 on -v3; Table 4)"],
            campaign_plan(results),
        ),
    )
    if table.empty:
        lines += block("no_runs")
    else:
        header = [
            "env",
            "method",
            "stage",
            "seeds",
            "steps",
            "precision",
            "asymq",
            "asymq IQM",
            "paper (Table 1; Table 4)",
            "CleanRL",
        ]
        rows = [
            [
                r.env_id,
                r.method,
                r.stage,
                str(r.n),
                steps_label(r.steps),
                precision_cell(r),
                _fmt((r["mean"], r["std"])),
                num(r.iqm),
                _paper(r.env, paper_of(r.env, r.algo, r.loss)),
                _fmt(pub["cleanrl"].get((r.env, r.algo)) if r.loss == "mse" else None),
            ]
            for _, r in table.iterrows()
        ]
        meta, sac = pub["cleanrl_meta"], pub["cleanrl_sac"]
        t1_header, t1_rows, t1_notes = table1_layout(table)
        lines += block(
            "table1",
            table=table_md(t1_header, t1_rows),
            source=pub["table1"]["source"],
            choices=(
                "Where an env holds several arms of a method, the cell is: " + "; ".join(t1_notes) + "."
                if t1_notes
                else ""
            ),
        )
        lines += block(
            "final_returns",
            table=table_md(header, rows),
            seeds=table_md(*seed_rows(runs)),
            cleanrl_source=meta["source"],
            cleanrl_ddpg=meta["pages"]["ddpg"]["url"],
            cleanrl_td3=meta["pages"]["td3"]["url"],
            cleanrl_sac_source=sac["source"],
            cleanrl_sac_url=sac["page"]["url"],
            paper_source=pub["table1"]["source"],
            cleanrl_sac=", ".join(f"{c['env_id']} {_fmt((c['mean'], c['std']))}" for c in sac["cells"]),
        )
        planned = planned_seeds()
        comps, matches, checks = (
            comparisons(table, planned),
            against_td3(table, planned),
            precision_checks(table, planned),
        )
        if comps:
            header = [
                "env",
                "difference",
                f"asymq (Welch {level})",
                f"bootstrap {level}",
                "IQM (MSE → loss)",
                "paper",
                "verdict",
                "the paper's difference",
                "against the paper (MSE; loss)",
            ]
            rows = [
                [
                    c["env_id"],
                    c["vs"],
                    _interval(c),
                    _interval(c, c["boot"]) if c["boot"] else "–",
                    f"{num(c['iqm'][0])} → {num(c['iqm'][1])}",
                    "–" if c["paper"] is None else num(c["paper"]),
                    c["verdict"],
                    c["consistent"],
                    c["standing"],
                ]
                for c in comps
            ]
            short = sorted({f"{c['env_id']}: {c['short_of']}" for c in comps if c["short_of"]})
            lines += block(
                "against_mse", table=table_md(header, rows), level=level, short_of="; ".join(short) or "no arm today"
            )
        if matches:
            header = [
                "env",
                "difference",
                "means (TD3 → DDPG)",
                f"asymq (Welch {level})",
                "90% interval",
                "margin",
                "paper",
                "verdict",
                "the paper's difference",
                "against the paper (TD3; DDPG)",
            ]
            rows = [
                [
                    m["env_id"],
                    m["vs"],
                    f"{num(m['means'][0])} → {num(m['means'][1])}",
                    _interval(m),
                    _interval(m, m["tost90"]) if m["tost90"] else "–",
                    f"±{num(m['margin'])}",
                    "–" if m["paper"] is None else num(m["paper"]),
                    m["verdict"],
                    m["consistent"],
                    m["standing"],
                ]
                for m in matches
            ]
            lines += block(
                "one_critic",
                table=table_md(header, rows),
                level=level,
                margin=margin,
                unmatched=unmatched_ddpg(table, planned),
            )
        every = comps + matches + checks
        judged = [c for c in every if c["n"] >= MIN_SEEDS_FOR_INTERVAL]
        if judged:
            header = [
                "env",
                "difference",
                *(f"{stats.METRICS[k]} (Welch {level})" for k in stats.METRICS),
                "direction (final; last 10%; all)",
            ]
            rows = [
                [
                    c["env_id"],
                    c["vs"],
                    *(_interval(c, c["welch"][k]) for k in stats.METRICS),
                    "; ".join(direction(c["welch"][k]) for k in stats.METRICS),
                ]
                for c in judged
            ]
            said = disagreements(every)
            lines += block(
                "metrics",
                table=table_md(header, rows),
                level=level,
                sparse=sparse_windows(runs),
                disagreements="Where they point another way than the final return:\n\n" + "\n".join(said)
                if said
                else "For every judged comparison the three intervals lie on the same side of 0.",
            )
        asym_rows, nearly = loss_asymmetry(runs, table)
        if asym_rows:
            lines += block(
                "near_mse",
                table=table_md(["env", "method", "weights (w_min, w_max)", "EBR median (5th–95th)"], asym_rows),
                nearly=" ".join(nearly),
            )
        if checks:
            header = [
                "env",
                "difference",
                "fp32",
                "other precision",
                f"difference (Welch {level})",
                "90% interval",
                "margin",
                "relative",
                "verdict",
            ]
            rows = [
                [
                    c["env_id"],
                    c["vs"],
                    _fmt(c["fp32"]),
                    _fmt(c["other"]),
                    _interval(c, ref=c["fp32"][0]),
                    _interval(c, c["tost90"], ref=c["fp32"][0]) if c["tost90"] else "–",
                    f"±{num(c['margin'])}",
                    f"{c['rel']:+.1%}",
                    c["verdict"],
                ]
                for c in checks
            ]
            lines += block(
                "precision",
                table=table_md(header, rows),
                margin=margin,
                level=level,
                scope=" ".join(precision_scope(c) for c in checks),
                untested=untested_bf16(table),
            )
    kinds = ("curves_", "ebr_", "smse_star_T_", "bias_")  # in the order the section's text names them
    rank = lambda p: next((i for i, k in enumerate(kinds) if p.name.startswith(k)), len(kinds))
    figures = (
        sorted((report_dir / "figures").glob("*.png"), key=lambda p: (rank(p), p.name))
        if (report_dir / "figures").is_dir()
        else []
    )
    if figures:
        lines += block(
            "curves",
            band=BAND,
            report=rel(report_dir / "report.md"),
            figures="\n".join(f"![{p.stem}]({rel(p)})" for p in figures),
        )
    stages = sorted(p for p in results.iterdir() if p.is_dir()) if results.is_dir() else []
    for stage in stages:
        texts = [(stage / name).read_text().strip() for name in ("notes.md", STANDING) if (stage / name).exists()]
        if texts:
            lines += [f"## {stage.name}: notes", "", "\n\n".join(texts), ""]
    if runs is not None and (len(runs.excluded) or runs.unreadable):
        left = [[r.run_dir, r.why_excluded] for r in runs.excluded.itertuples()] + [
            [d, f"damaged: {why}"] for d, why in runs.unreadable
        ]
        lines += block("left_out", table=table_md(["run", "why"], left))
    if runs is not None and len(runs.ok):
        lost = lost_rows(runs)
        lines += block(
            "lost",
            table=table_md(["run", "resumed at", "had reached", "retrained h", "how known"], lost)
            if lost
            else template()["no_lost"].template + "\n",
        )
        header = [
            "run",
            "seed",
            "final return",
            "wall h",
            "trained h",
            "retrained h",
            "stalled h",
            "env steps/s",
            "member-steps/s (pack)",
            "pack size",
            "precision",
            "machine",
            "asymq commit",
        ]
        rows = run_rows(runs)
        emulated = any(AS_FP32 in r[header.index("precision")] for r in rows)
        lines += block(
            "every_run",
            table=table_md(header, rows),
            emulated=" " + template()["emulated"].template if emulated else "",
        )
    page.parent.mkdir(parents=True, exist_ok=True)
    page.write_text("\n".join(lines))
    return page


def precision_scope(c: dict) -> str:
    """What a parity verdict covers: its row, and how its bf16 runs computed."""
    a = c.get("arithmetic") or {}
    words = {
        "native": "recorded with bf16 instructions",
        "as fp32 products": "as fp32 products (no bf16 instructions)",
        "not recorded": "on machines whose summaries do not record their bf16 instructions (the run table names "
        "them; the stage's notes say what they had)",
    }
    return f"{c['what']}: " + ", ".join(f"{n} run{'s' if n > 1 else ''} {words[k]}" for k, n in a.items() if n) + "."
