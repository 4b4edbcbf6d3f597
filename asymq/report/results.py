"""The results page: the campaign's finished runs (``results/<stage>/<run>/``) beside the paper's
Table 1 and CleanRL's published returns, with the SMSE − MSE difference and a verdict per cell.

    python -m asymq.report results --out docs/results --page docs/results.md

Final return = a run's last evaluation (the deterministic policy over ``eval_episodes`` episodes;
DQN acts ε-greedily with ``env.eval_epsilon``, 0.05 on MinAtar as CleanRL's evaluation does; the
page reads both from the runs' configs); mean ± sample std over seeds. The difference of a loss against MSE (same env and algo) is the difference of the
two arms' means, with a 95% percentile-bootstrap interval (each arm's seeds redrawn with
replacement, ``REPS`` times, seeded: the page is the same on every regeneration). Verdicts:

- **reproduced**: the interval excludes 0 on the side of the paper's difference;
- **not reproduced**: the interval excludes 0 on the other side, or excludes the paper's
  difference while holding 0 (the paper's effect is ruled out, no effect is not);
- **inconclusive**: anything else (at this many seeds the data cannot tell).

Where the runs stop short of the paper's budget (stage 4 trains 1M of the 5M frames of the MinAtar
paper, whose hyperparameters the paper says its Table 4 runs used; it states no budget itself), only
the direction is judged: reproduced or the opposite direction, else inconclusive.

The paper's headline claim, DDPG with an asymmetric loss (one critic) comparable with TD3 (two),
gets its own table: each such DDPG arm against TD3 with MSE on the same env and precision, with the
same interval, judged *comparable* (it holds 0), *above* or *below* (it excludes 0).

A stage's notes, hand-written in ``results/<stage>/notes.md``, are placed under its section, followed
by ``standing.md``, where its unfinished runs stood when the campaign runner last stopped (written by
``asymq.campaign``).
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd

from asymq.recorder import read_summary
from asymq.report.iqm import MIN_SEEDS_FOR_INTERVAL, iqm
from asymq.report.runs import load
from asymq.report.tables import num, seeds_text, steps_label

REPS = 10_000
# Paper Table 1 (the paper ran -v3; x 10^3 there): (env, algo, loss) -> (mean, std) over 5 seeds.
PAPER = {
    ("hopper", "ddpg", "mse"): (1870, 330), ("hopper", "ddpg", "smse"): (3590, 270),
    ("hopper", "ddpg", "smse_star"): (3240, 180), ("hopper", "td3", "mse"): (3400, 410),
    ("hopper", "sac_s", "mse"): (1830, 240), ("hopper", "sac_s", "smse"): (3210, 160),
    ("walker2d", "ddpg", "mse"): (1670, 370), ("walker2d", "ddpg", "smse"): (4150, 460),
    ("walker2d", "ddpg", "smse_star"): (4160, 500), ("walker2d", "td3", "mse"): (3780, 330),
    ("walker2d", "sac_s", "mse"): (3070, 550), ("walker2d", "sac_s", "smse"): (4650, 180),
}
# Paper Table 4 (MinAtar, 5M frames; asymq's stage 4 stops at 1M): (env, algo, loss) -> (mean, std).
PAPER_MINATAR = {("minatar_breakout", "dqn", "mse"): (17.15, 0.94), ("minatar_breakout", "dqn", "smse"): (17.53, 2.28)}
# CleanRL's published returns on the v4 envs (CLEANRL_PAGES, read at cleanrl commit 35896b1 for
# DDPG and 33a5609 for TD3): (env, algo) -> (mean, std).
# Their DDPG/TD3 pages: "the average episodic returns ... (3 random seeds)", returns of the training
# episodes (with exploration noise), not of a deterministic evaluation. SAC-S has no CleanRL
# counterpart (CleanRL's SAC has two critics).
CLEANRL = {("hopper", "ddpg"): (1576.78, 818.98), ("walker2d", "ddpg"): (1240.16, 390.10),
           ("hopper", "td3"): (3134.61, 360.18), ("walker2d", "td3"): (4057.59, 658.78)}
CLEANRL_PAGES = ("https://docs.cleanrl.dev/rl-algorithms/ddpg/#experiment-results",
                 "https://docs.cleanrl.dev/rl-algorithms/td3/#experiment-results",
                 "https://docs.cleanrl.dev/rl-algorithms/sac/")
# Its SAC page (CLEANRL_PAGES[2], read at cleanrl commit 01bd173) gives -v2 returns only, of a
# SAC with two critics: quoted under the table, not put beside SAC-S.
CLEANRL_SAC_V2 = {"Hopper-v2": (2685.76, 762.16), "Walker2d-v2": (4418.15, 592.82)}


def bootstrap_difference(a: np.ndarray, b: np.ndarray, reps: int = REPS, seed: int = 0) -> tuple[float, float, float]:
    """mean(b) − mean(a) and its 95% percentile-bootstrap interval, each arm redrawn on its own."""
    rng = np.random.RandomState(seed)
    da = a[rng.randint(0, len(a), (reps, len(a)))].mean(1)
    db = b[rng.randint(0, len(b), (reps, len(b)))].mean(1)
    lo, hi = np.percentile(db - da, [2.5, 97.5])
    return float(b.mean() - a.mean()), float(lo), float(hi)


def verdict(lo: float, hi: float, paper: float | None, n: int, short_of: str | None = None) -> str:
    """``short_of``: where the runs stop short of the paper's budget (e.g. "1M of the paper's protocol's 5M
    steps"). Then only the direction is judged: a difference measured earlier in training says
    nothing about the size of the paper's."""
    if paper is None or paper == 0:
        return f"no paper number; the interval {'excludes' if lo > 0 or hi < 0 else 'holds'} 0"
    at = f" at {short_of}" if short_of else ""
    side = math.copysign(1, paper)
    if (lo > 0 and side > 0) or (hi < 0 and side < 0):
        size = "" if short_of or lo <= paper <= hi else \
            f" (a {'smaller' if abs(hi if side > 0 else lo) < abs(paper) else 'larger'} effect than the paper's)"
        return "reproduced" + size + at
    if lo > 0 or hi < 0:
        return "not reproduced: the opposite direction" + at
    if not short_of and not lo <= paper <= hi:
        return "not reproduced: the paper's difference lies outside the interval"
    return f"inconclusive at {n} seeds" + (f" and {short_of}" if short_of else "")


def _fmt(mean_std: tuple[float, float] | None) -> str:
    return "–" if mean_std is None else f"{num(mean_std[0])} ± {num(mean_std[1], mean_std[0])}"


def paper_of(env: str, algo: str, loss: str) -> tuple[float, float] | None:
    return PAPER.get((env, algo, loss)) or PAPER_MINATAR.get((env, algo, loss))


def paper_steps(env: str, algo: str) -> int:
    """The budget of the paper's number: Table 4 (MinAtar) at 5M frames, Table 1 at 1M steps."""
    return 5_000_000 if any(k[:2] == (env, algo) for k in PAPER_MINATAR) else 1_000_000


def _paper(mean_std: tuple[float, float] | None) -> str:
    """A paper cell as the paper prints it (Table 1 in thousands)."""
    if mean_std is None:
        return "–"
    if mean_std[0] < 100:  # Table 4
        return f"{mean_std[0]:.2f} ± {mean_std[1]:.2f} (at 5M)"
    return f"{mean_std[0] / 1000:.2f} ± {mean_std[1] / 1000:.2f} (×10³)"


def _finished(runs) -> pd.DataFrame:
    """The finished runs, each with its stage (the name of its run dir's parent) and an int seed."""
    return runs.ok.assign(stage=[Path(d).parent.name for d in runs.ok.run_dir], seed=runs.ok.seed.astype(int))


def arms(runs) -> pd.DataFrame:
    """One row per (env, algo, loss, precision, method) of finished runs: their stages, seeds, returns,
    mean ± std, IQM."""
    ok = _finished(runs)
    rows = []
    for (env, algo, loss, precision, method), g in ok.groupby(["env", "algo", "loss", "precision", "method"], sort=True):
        r = g.final_return.to_numpy(float)
        rows.append({"stage": ", ".join(sorted(set(g.stage))), "env": env, "env_id": g.env_id.iloc[0], "algo": algo,
                     "loss": loss, "T": g["T"].iloc[0], "precision": precision, "method": method, "n": len(r),
                     "seeds": sorted(int(s) for s in g.seed),
                     "steps": int(g.step.max()), "returns": r, "mean": r.mean(),
                     "std": r.std(ddof=1) if len(r) > 1 else math.nan, "iqm": iqm(r)})
    return pd.DataFrame(rows)


Planned = dict[tuple[str, str, str, str], int]  # (env, algo, loss, precision) -> seeds the campaign plans


def _due(planned: Planned, *arms: pd.Series) -> int:
    """The seeds the campaign plans for the least-planned of ``arms``."""
    return min(planned.get((a.env, a.algo, a.loss, a.precision), 0) for a in arms)


def _versus(arm: pd.Series, base: pd.Series, planned: Planned, judge) -> dict:
    """``arm`` − ``base``: the difference of their means, its bootstrap interval, and
    ``judge(diff, lo, hi, n)`` once every planned seed of both arms is in (else "no verdict yet")."""
    diff, lo, hi = bootstrap_difference(base.returns, arm.returns)
    n, due = min(arm.n, base.n), _due(planned, arm, base)
    return {"env_id": arm.env_id, "vs": f"{arm.method} − {base.method}", "diff": diff, "lo": lo, "hi": hi, "n": n,
            "scale": max(abs(arm["mean"]), abs(base["mean"])),
            "verdict": f"no verdict yet: {n} of {due} seeds finished" if n < due else
                       f"no verdict: {seeds_text(n)}" if n < MIN_SEEDS_FOR_INTERVAL else judge(diff, lo, hi, n)}


def _interval(c: dict, ref: float | None = None) -> str:
    """A comparison's difference and its bootstrap interval ("d [lo, hi]"); with fewer than
    MIN_SEEDS_FOR_INTERVAL seeds in an arm, the difference alone. All at one precision, set by
    ``ref`` or else by the largest of the arms' means and the three numbers (a Hopper difference
    of 42 is printed as returns are, "42", not "41.76")."""
    r = ref if ref is not None else max(abs(c["diff"]), abs(c["lo"]), abs(c["hi"]), c.get("scale", 0))
    if c["n"] < MIN_SEEDS_FOR_INTERVAL:
        return f"{num(c['diff'], r)} ({seeds_text(c['n'])}: no interval)"
    return f"{num(c['diff'], r)} [{num(c['lo'], r)}, {num(c['hi'], r)}]"


def _paper_difference(env: str, arm: tuple[str, str], base: tuple[str, str]) -> float | None:
    """The paper's mean of (algo, loss) ``arm`` minus that of ``base`` on ``env``, where it gives both."""
    p_arm, p_base = paper_of(env, *arm), paper_of(env, *base)
    return p_arm[0] - p_base[0] if p_arm and p_base else None


def comparisons(table: pd.DataFrame, planned: Planned | None = None) -> list[dict]:
    """Each non-MSE arm against the MSE arm of its env, algo and precision. ``planned``: the seeds
    the campaign plans per cell; a cell with fewer finished gets no verdict yet."""
    out, planned = [], planned or {}
    for _, arm in table[table.loss != "mse"].iterrows():
        base = table[(table.env == arm.env) & (table.algo == arm.algo) & (table.loss == "mse")
                     & (table.precision == arm.precision)]
        if base.empty:
            continue
        base = base.iloc[0]
        paper = _paper_difference(arm.env, (arm.algo, arm.loss), (arm.algo, "mse"))
        steps, full = min(arm.steps, base.steps), paper_steps(arm.env, arm.algo)
        short_of = f"{steps_label(steps)} of the paper's protocol's {steps_label(full)} steps" if steps < full else None
        out.append({**_versus(arm, base, planned, lambda d, lo, hi, n: verdict(lo, hi, paper, n, short_of)),
                    "iqm": (base.iqm, arm.iqm), "paper": paper})
    return out


def match_verdict(lo: float, hi: float) -> str:
    """The paper's headline claim is a match, not a win: DDPG with one critic and an asymmetric loss
    is "comparable with" TD3's two critics (Table 1 gives DDPG+SMSE 3.59 against TD3 3.40 on Hopper)."""
    if lo > 0:
        return "above TD3: the interval excludes 0"
    if hi < 0:
        return "below TD3: the interval excludes 0"
    return "comparable: the interval holds 0"


def against_td3(table: pd.DataFrame, planned: Planned | None = None) -> list[dict]:
    """The paper's headline: each DDPG arm with an asymmetric loss (one critic) against TD3 with MSE
    (two critics, clipped double Q) on the same env and precision, judged by ``match_verdict`` once
    every planned seed of both arms is in."""
    out, planned = [], planned or {}
    for _, arm in table[(table.algo == "ddpg") & (table.loss != "mse")].iterrows():
        base = table[(table.env == arm.env) & (table.algo == "td3") & (table.loss == "mse")
                     & (table.precision == arm.precision)]
        if base.empty:
            continue
        base = base.iloc[0]
        out.append({**_versus(arm, base, planned, lambda d, lo, hi, n: match_verdict(lo, hi)),
                    "means": (base["mean"], arm["mean"]),
                    "paper": _paper_difference(arm.env, ("ddpg", arm.loss), ("td3", "mse"))})
    return out


PARITY_WITHIN = 0.10  # the README's rule for bf16: the CI of bf16 − fp32 holds 0 and the means are within 10%


def precision_checks(table: pd.DataFrame, planned: Planned | None = None) -> list[dict]:
    """Each arm trained at another precision than fp32 against the fp32 arm of the same env, algo,
    loss and T, judged by the parity rule (``PARITY_WITHIN``) once every planned seed is in."""
    out, planned = [], planned or {}
    for _, arm in table[table.precision != "fp32"].iterrows():
        same_t = table["T"].isna() if math.isnan(arm["T"]) else table["T"] == arm["T"]
        base = table[(table.env == arm.env) & (table.algo == arm.algo) & (table.loss == arm.loss)
                     & (table.precision == "fp32") & same_t]
        if base.empty:
            continue
        base = base.iloc[0]
        relative = lambda d: d / abs(base["mean"]) if base["mean"] else math.nan  # noqa: E731
        c = _versus(arm, base, planned, lambda d, lo, hi, n: parity_verdict(arm.precision, relative(d), lo, hi))
        out.append({**c, "fp32": (base["mean"], base["std"]), "other": (arm["mean"], arm["std"]), "rel": relative(c["diff"])})
    return out


def parity_verdict(precision: str, rel: float, lo: float, hi: float) -> str:
    """The parity rule: the interval of other − fp32 holds 0 and the means are within ``PARITY_WITHIN``."""
    holds, close = lo <= 0 <= hi, abs(rel) <= PARITY_WITHIN
    if holds and close:
        return f"{precision} learns as fp32: the interval holds 0 and the means are within {PARITY_WITHIN:.0%}"
    return f"{precision} does not pass: " + " and ".join(
        w for w, bad in (("the interval excludes 0", not holds),
                         (f"the means differ by more than {PARITY_WITHIN:.0%}", not close)) if bad)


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
    return f"{m.get('cpu', '?')}{ident}, {m.get('cores', '?')} cores"


AS_FP32 = "as fp32 products"  # a bf16 run's segments on a CPU without bf16 instructions (nets.BF16_AS_FP32)


def precision_label(precision: str, segments: list[dict]) -> str:
    """A run's precision as the run table shows it: a bf16 run that trained on a CPU without bf16
    instructions says so (its bf16 layers multiplied their bf16 operands in fp32), "in part" where
    another segment recorded a CPU with them. A segment from before machines recorded it claims nothing."""
    flags = {g.get("machine", {}).get("bf16_instructions") for g in segments}
    if precision != "bf16" or False not in flags:
        return precision
    return f"bf16 ({AS_FP32}{' in part' if True in flags else ''})"


def run_rows(runs) -> list[list[str]]:
    """Per finished run: where, how long, how fast, at what precision, on which machine and commit."""
    rows = []
    for r in runs.ok.sort_values(["run_dir"]).itertuples():
        s = read_summary(Path(r.run_dir)) or {}
        segments = s.get("segments") or []
        # each machine and commit once, in the order the run's segments first trained on them
        commits = list(dict.fromkeys(short_commit(g.get("commit")) for g in segments)) or ["(not recorded)"]
        machines = list(dict.fromkeys(machine_label(g["machine"]) for g in segments if g.get("machine"))) or ["(not recorded)"]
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
        rows.append([f"{Path(r.run_dir).parent.name}/{Path(r.run_dir).name}", str(int(r.seed)), num(r.final_return),
                     f"{wall / 3600:.1f}", f"{int(r.step) / wall:.0f}" if wall > 0 else "–",
                     f"{member_steps / wall:.0f}" if wall > 0 and member_steps == member_steps else "–", pack,
                     precision_label(str(s.get("precision", "?")), segments), "; ".join(machines), ", ".join(commits)])
    return rows


def table_md(header: list[str], rows: list[list[str]]) -> str:
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|",
                      *["| " + " | ".join(r) + " |" for r in rows]]) + "\n"


def planned_seeds() -> Planned:
    """How many seeds the campaign plans per (env, algo, loss, precision) cell."""
    from asymq.campaign import stage_jobs

    seeds: dict[tuple[str, str, str, str], set] = {}
    for jobs in stage_jobs().values():
        for j in jobs:
            seeds.setdefault((j["env"], j["algo"], j["loss"], j["precision"]), set()).add(j["seed"])
    return {cell: len(s) for cell, s in seeds.items()}


def campaign_plan(results: Path) -> list[list[str]]:
    """Per stage of conf/campaign: what it runs (its preset's first comment line), at what precision,
    how many runs, how many of them results/ holds finished, and the paper's numbers for its cells."""
    from asymq.campaign import CONF, stage_jobs

    rows = []
    for stage, jobs in stage_jobs().items():
        path = CONF / f"{stage}.yaml"
        comment = " ".join(ln.lstrip("# ") for ln in path.read_text().splitlines()[1:] if ln.startswith("#"))
        what = re.split(r" \(paper Table [14]", comment.split(": ", 1)[-1].split(". ")[0])[0]  # its paper cells have a column
        cells = sorted({(j["env"], j["algo"], j["loss"]) for j in jobs})
        done = [p for p in (results / stage).glob("*/summary.json")
                if (read_summary(p.parent) or {}).get("status") == "finished"]
        paper = "; ".join(f"{a}+{l}: {_paper(paper_of(e, a, l))}" for e, a, l in cells if paper_of(e, a, l))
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

    runs = load([results]) if any(results.glob("**/.hydra/config.yaml")) else None
    table = arms(runs) if runs is not None else pd.DataFrame()
    rel = lambda p: Path(p).resolve().relative_to(page.parent.resolve()).as_posix()  # noqa: E731
    lines = ["# asymq results", "",
             "The paper's headline cells, trained by asymq from its own presets (`scripts/campaign.sh STAGE`), "
             "regenerated by `python -m asymq.report results --out docs/results --page docs/results.md`. "
             f"Final return = the last evaluation ({evaluation_protocol(runs)}) after the run's budget; "
             "mean ± sample std over the seeds finished of seeds 1–5 (fixed in the presets; the tables give how many). "
             "No run is left out or rerun with another seed; a run whose checkpoints were lost with its machine "
             "started over from step 0, as its stage's notes say. The paper "
             "ran the -v3 envs (mujoco-py); asymq runs -v4 (same dynamics, gymnasium's MuJoCo bindings).", ""]
    lines += ["## The campaign", "", table_md(["stage", "what", "precision", "runs", "finished", "paper (Table 1 on -v3; Table 4)"],
                                             campaign_plan(results)),
              "Each stage runs 1M steps per run, checkpointed every 50k, in a fixed dir outside the work tree; "
              "`scripts/campaign.sh STAGE` resumes what is unfinished and copies finished runs here.", ""]
    if table.empty:
        lines += ["No finished run yet.", ""]
    else:
        header = ["env", "method", "stage", "seeds", "steps", "precision", "asymq", "asymq IQM", "paper (Table 1; Table 4)",
                  "CleanRL"]
        rows = [[r.env_id, r.method, r.stage, str(r.n), steps_label(r.steps), r.precision, _fmt((r["mean"], r["std"])), num(r.iqm),
                 _paper(paper_of(r.env, r.algo, r.loss)), _fmt(CLEANRL.get((r.env, r.algo)) if r.loss == "mse" else None)]
                for _, r in table.iterrows()]
        lines += ["## Final returns", "", table_md(header, rows),
                  "CleanRL: the returns of training episodes (with exploration noise) over 3 seeds, as its "
                  f"[DDPG]({CLEANRL_PAGES[0]}) and [TD3]({CLEANRL_PAGES[1]}) pages report them; asymq and the "
                  f"paper report deterministic evaluations. Its [SAC]({CLEANRL_PAGES[2]}) page gives only -v2 "
                  "returns, of a SAC with two critics (asymq's `sac_d`, not stage 3's single-critic SAC-S): "
                  + ", ".join(f"{env} {_fmt(v)}" for env, v in CLEANRL_SAC_V2.items()) + ".", ""]
        lines += ["Every seed's final return (a seed not finished yet: –):", "", table_md(*seed_rows(runs))]
        comps = comparisons(table, planned_seeds())
        if comps:
            header = ["env", "difference", "asymq (95% bootstrap CI)", "IQM (MSE → loss)", "paper", "verdict"]
            rows = [[c["env_id"], c["vs"], _interval(c),
                     f"{num(c['iqm'][0])} → {num(c['iqm'][1])}", "–" if c["paper"] is None else num(c["paper"]),
                     c["verdict"]] for c in comps]
            lines += ["## Against MSE", "", table_md(header, rows),
                      "Verdicts, once every planned seed of both arms has finished: *reproduced* when the interval "
                      "excludes 0 on the paper's side; *not reproduced* when it excludes 0 on the other side, or holds 0 "
                      "and excludes the paper's difference; else *inconclusive*. Where the runs stop short of the "
                      "paper's budget (stage 4: 1M of the MinAtar paper's 5M frames, whose hyperparameters the paper says "
                      "its Table 4 runs used; it states no budget itself), only the direction is judged.", ""]
        matches = against_td3(table, planned_seeds())
        if matches:
            header = ["env", "difference", "means (TD3 → DDPG)", "asymq (95% bootstrap CI)", "paper", "verdict"]
            rows = [[m["env_id"], m["vs"], f"{num(m['means'][0])} → {num(m['means'][1])}",
                     _interval(m),
                     "–" if m["paper"] is None else num(m["paper"]), m["verdict"]] for m in matches]
            lines += ["## One critic against TD3's two", "", table_md(header, rows),
                      "The paper's headline claim: DDPG with an asymmetric loss and one critic performs comparably with "
                      "TD3, which trains two critics and takes the smaller target (Table 1). *Comparable* when the "
                      "interval holds 0 (at 5 seeds this rules out only large gaps); *above* or *below* when it excludes "
                      "0. Each DDPG arm is set against TD3 at the same precision.", ""]
        checks = precision_checks(table, planned_seeds())
        if checks:
            header = ["env", "difference", "fp32", "other precision", "difference (95% bootstrap CI)", "relative", "verdict"]
            rows = [[c["env_id"], c["vs"], _fmt(c["fp32"]), _fmt(c["other"]),
                     _interval(c, c["fp32"][0]), f"{c['rel']:+.1%}", c["verdict"]]
                    for c in checks]
            lines += ["## Precision: does bf16 learn as fp32?", "", table_md(header, rows),
                      "The learning-parity rule of the speed work (docs/benchmarks.md#precision): bf16 trains the "
                      "campaign's later stages only if, at 1M steps and every planned seed, the interval of bf16 − fp32 "
                      f"holds 0 and the means are within {PARITY_WITHIN:.0%}; else they stay at fp32.", ""]
    kinds = ("curves_", "ebr_", "smse_star_T_", "bias_")  # in the order the section's text names them
    rank = lambda p: next((i for i, k in enumerate(kinds) if p.name.startswith(k)), len(kinds))  # noqa: E731
    figures = sorted((report_dir / "figures").glob("*.png"), key=lambda p: (rank(p), p.name)) \
        if (report_dir / "figures").is_dir() else []
    if figures:
        lines += ["## Curves", "", "Learning curves: per env every arm at once, as the paper's Figs 5 and 6 draw them "
                  "(a band of ±½ std over seeds for MuJoCo, ±1 std for MinAtar), and, where an env ran several "
                  "algorithms, one figure per algorithm with a band of ±1 std and each arm's seeds in its legend. Then "
                  "EBR and T over training and, where a run measured it, the estimation bias of Fig 3; every table of "
                  f"the paper's layout is in [the report]({rel(report_dir / 'report.md')}).", ""]
        lines += [f"![{p.stem}]({rel(p)})" for p in figures] + [""]
    stages = sorted(p for p in results.iterdir() if p.is_dir()) if results.is_dir() else []
    for stage in stages:
        texts = [(stage / name).read_text().strip() for name in ("notes.md", STANDING) if (stage / name).exists()]
        if texts:
            lines += [f"## {stage.name}: notes", "", "\n\n".join(texts), ""]
    if runs is not None and len(runs.ok):
        header = ["run", "seed", "final return", "wall h", "env steps/s", "member-steps/s (pack)", "pack size",
                  "precision", "machine", "asymq commit"]
        legend = ("Wall h is the run's training time summed over its segments (evaluations and checkpoints "
                  "included, the time between a stop and its resume not); env steps/s is its env steps over that "
                  "time, so it is lower than the median `sps` of train.csv that the notes quote. "
                  "Member-steps/s counts the steps of every run in the run's pack, weighted by segment; pack "
                  "size lists the pack's size per segment where a relaunch re-split it. Machines and commits "
                  "are listed once each, in the order the run's segments first trained on them.")
        rows = run_rows(runs)
        if any(AS_FP32 in r[header.index("precision")] for r in rows):
            legend += (f" bf16 ({AS_FP32}): the run trained on a CPU without bf16 instructions, where a bf16 "
                       "layer multiplies its bf16 operands in fp32 and rounds the result once, a bf16 kernel's "
                       "arithmetic up to the order of its sums ([benchmarks](benchmarks.md#bf16-layers-as-fp32-products)).")
        lines += ["## Every run", "", legend, "", table_md(header, rows)]
    page.parent.mkdir(parents=True, exist_ok=True)
    page.write_text("\n".join(lines))
    return page
