"""Run directories → pandas frames: one row per run, plus its eval/train/bias CSVs in long form.

A run directory is a folder holding ``.hydra/config.yaml`` (found recursively under the paths
given). Seeds are grouped by everything in the config except the seed and run-time keys, and a
group counts each seed once: of several runs with the same group and seed (a run copied into two
sweeps, or rerun with only ``wandb.mode`` changed) one enters the numbers and the others are
listed as duplicates. The method label is algo + loss + the loss parameters that tell its groups
apart (``ddpg+smse(T=3)``).
"""

from __future__ import annotations

import json
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from omegaconf import OmegaConf

from asymq.config import keys_where
from asymq.recorder import DamagedFile, read_summary

RUNTIME_KEYS = keys_where("report")  # asymq/config.py NOT_EXPERIMENT: what seeds of one group may differ in
DISCRETE_FAMILIES = ("minatar", "atari")
T_LOSSES = ("smse", "l1", "l2")  # losses whose T is always part of the label


@dataclass
class Runs:
    """Everything the report reads. ``runs`` has one row per run directory (all of them);
    ``ok`` marks those that finished with at least one evaluation: only they enter the numbers."""

    runs: pd.DataFrame
    evals: pd.DataFrame
    trains: pd.DataFrame
    biases: pd.DataFrame
    unreadable: list[tuple[str, str]] = field(default_factory=list)  # run dirs whose config does not parse, and why

    def damage_warning(self) -> str | None:
        """One line naming every run left out because a file of it is damaged."""
        bad = [(r.run_dir, r.damage) for r in self.runs.itertuples() if isinstance(r.damage, str)] + self.unreadable
        if not bad:
            return None
        return (
            f"warning: {len(bad)} run director{'y' if len(bad) == 1 else 'ies'} left out of every number, a file "
            "damaged: " + "; ".join(f"{d} ({why})" for d, why in bad)
        )

    @property
    def ok(self) -> pd.DataFrame:
        return self.runs[self.runs.included]

    @property
    def excluded(self) -> pd.DataFrame:
        return self.runs[~self.runs.included]

    @property
    def duplicates(self) -> pd.DataFrame:
        return self.runs[self.runs.duplicate_of != ""]

    def duplicate_warning(self) -> str | None:
        """One line naming every duplicate run directory and the run counted in its place."""
        d = self.duplicates
        if d.empty:
            return None
        dirs = "; ".join(f"{r.run_dir} (seed {whole(r.seed)}, as {r.duplicate_of})" for r in d.itertuples())
        return (
            f"warning: {len(d)} duplicate run director{'y' if len(d) == 1 else 'ies'} (same config and seed "
            f"as a run counted) left out of the numbers: {dirs}"
        )


class ReportInputError(ValueError):
    """Bad paths or no run directories; the message names the fix."""


def find_run_dirs(paths: list[Path]) -> list[Path]:
    """Every folder under ``paths`` (or a path itself) that holds ``.hydra/config.yaml``."""
    missing = [str(p) for p in paths if not p.exists()]
    if missing:
        raise ReportInputError(
            f"{', '.join(missing)} does not exist; pass run or sweep directories made by `python -m asymq`."
        )
    found = sorted(
        {c.parent.parent for p in paths for c in p.glob("**/.hydra/config.yaml")}
        | {p for p in paths if (p / ".hydra" / "config.yaml").exists()}
    )
    if not found:
        raise ReportInputError(
            f"no run directories (a folder with .hydra/config.yaml and summary.json) under "
            f"{', '.join(map(str, paths))}; pass the run or sweep directory that "
            "`python -m asymq` wrote."
        )
    return found


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = tuple(v) if isinstance(v, list) else v
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float) and v.is_integer():
        return str(int(v))
    return "none" if v is None else str(v)


def whole(v: Any) -> str:
    """A seed or step as an integer: "1", not the "1.0" a column with a missing value holds, and
    "unknown" for the missing value itself."""
    if v is None or (isinstance(v, numbers.Real) and math.isnan(v)):
        return "unknown"
    return _fmt(float(v)) if isinstance(v, numbers.Real) else str(v)


class Damaged(ValueError):
    """A run file the report cannot trust; the message names the file and what is wrong."""


def _read_csv(path: Path, run: int) -> pd.DataFrame:
    """A run's CSV log, whole: every row with every column (a row cut short by a full disk or a
    kill parses with its last columns empty, so ``time``, the last column, must be there)."""
    if not path.exists() or path.stat().st_size == 0:
        return pd.DataFrame()
    try:
        df = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, ValueError) as err:
        raise Damaged(f"{path.name} does not parse ({(str(err).splitlines() or [type(err).__name__])[0]})") from None
    last = df.columns[-1] if len(df.columns) else None
    if "step" not in df.columns or df.step.isna().any() or (last is not None and df[last].isna().any()):
        bad = df[df[last].isna()].step.tolist() if last is not None and "step" in df else []
        raise Damaged(f"{path.name} has a row cut short" + (f" (step {whole(bad[0])})" if bad else ""))
    return df.assign(run=run)


def on_grid(steps: pd.Series, every: int, stride: int, last: int) -> bool:
    """Whether logged ``steps`` rise and each is a step a schedule of ``every`` is due at (the one
    that passes a multiple, moving ``stride`` at a time; asymq/schedule.py) or the final step."""
    s = steps.to_numpy()
    due = (s >= last) | (s // every > (s - stride) // every)
    return bool((s[1:] > s[:-1]).all() and due.all() and (s <= last).all())


def damage(cfg: dict, summary: dict, evals: pd.DataFrame, trains: pd.DataFrame) -> str | None:
    """Why a finished run's files cannot be trusted, or None: its CSVs' steps off the schedule its
    config sets, its last evaluation not at summary.json's step, or its final return not that row's."""
    total, stride = int(cfg.get("total_steps") or 0), int((cfg.get("env") or {}).get("num_envs") or 1)
    for name, df, key in (("eval.csv", evals, "eval_every"), ("train.csv", trains, "log_every")):
        every = cfg.get(key)
        if len(df) and isinstance(every, int) and every > 0 and total and not on_grid(df.step, every, stride, total):
            return f"{name}'s steps are not the {key}={every} schedule of a {total}-step run"
    if summary.get("status") != "finished":
        return None
    if not len(evals):
        return None  # listed as "no evaluation in eval.csv"
    last = evals.sort_values("step").iloc[-1]
    if summary.get("step") is not None and int(last.step) != int(summary["step"]):
        return f"eval.csv ends at step {whole(last.step)}, summary.json at {whole(summary['step'])}"
    final = summary.get("final_eval_return")
    if final is not None and not math.isclose(float(final), float(last.return_mean), rel_tol=1e-9, abs_tol=1e-9):
        return (
            f"eval.csv's last return ({last.return_mean:g}) is not summary.json's final_eval_return ({float(final):g})"
        )
    return None


def _varying(configs: list[dict[str, Any]], keys: list[str]) -> list[str]:
    """The keys whose value differs between ``configs`` (a key one config lacks differs from any value)."""
    return [k for k in keys if len({(k in c, repr(c.get(k))) for c in configs}) > 1]


def _params(c: dict[str, Any], keys: list[str], prefix: str = "") -> str:
    """``key=value,...`` for those of ``keys`` that config ``c`` holds, names without ``prefix``."""
    return ",".join(f"{k.removeprefix(prefix)}={_fmt(c[k])}" for k in keys if k in c)


def _labels(rows: list[dict[str, Any]], configs: list[dict[str, Any]]) -> None:
    """Set ``method`` (algo+loss(params)) and ``family`` (the same without T) on every row.

    A label names the loss parameters whose values tell apart the runs of its algo+loss (across
    envs, so that one name means one setting in every table), T always for the losses in
    ``T_LOSSES``, and in brackets any other non-env key that differs within one env. A parameter
    that some runs' configs lack (a key added with ``+loss.TT=3``) is named only on the runs that
    hold it: those without ran with whatever default the code has, which the saved config does not
    record, so ``ddpg+smse(T=3)`` sits beside ``ddpg+smse(T=3,TT=3)`` instead of a made-up
    ``TT=none``. A key set to null is a value, and prints as ``none``.
    """
    by_base: dict[str, list[int]] = {}
    for i, r in enumerate(rows):
        by_base.setdefault(f"{r['algo']}+{r['loss']}", []).append(i)
    for base, idx in by_base.items():
        cfgs = [configs[i] for i in idx]
        loss_keys = sorted(
            {k for c in cfgs for k in c if k.startswith("loss.") and k not in ("loss._target_", "loss.name")}
        )
        shown = [k for k in _varying(cfgs, loss_keys) if k != "loss.T"]
        with_t = rows[idx[0]]["loss"] in T_LOSSES or "loss.T" in _varying(cfgs, ["loss.T"])
        other = sorted({k for c in cfgs for k in c if not k.startswith(("loss.", "env."))})
        by_env: dict[str, list[int]] = {}
        for i in idx:
            by_env.setdefault(rows[i]["env"], []).append(i)
        for env_idx in by_env.values():
            extra = _varying([configs[i] for i in env_idx], other)
            for i in env_idx:
                c = configs[i]
                params, others = _params(c, shown, "loss."), _params(c, extra)
                t_part = _params(c, ["loss.T"], "loss.") if with_t else ""
                inner = ",".join(p for p in (t_part, params) if p)
                tail = f" [{others}]" if others else ""
                rows[i]["family"] = (f"{base}({params})" if params else base) + tail
                rows[i]["method"] = (f"{base}({inner})" if inner else base) + tail


def _summary(run_dir: Path) -> tuple[dict[str, Any], str | None]:
    """A run's summary.json (recorder.read_summary) and why it cannot be read (or None)."""
    try:
        return read_summary(run_dir) or {"status": "no summary.json"}, None
    except DamagedFile:
        return {"status": "damaged summary.json"}, "summary.json does not parse"


def _load_one(run_dir: Path, i: int) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any], dict[str, Any]]:
    try:
        cfg = OmegaConf.to_container(OmegaConf.load(run_dir / ".hydra" / "config.yaml"), resolve=False)
        if not isinstance(cfg, dict) or not all(
            isinstance(cfg.get(k), dict) and "name" in cfg[k] for k in ("algo", "loss", "env")
        ):
            raise ValueError("no algo, loss and env")
    except Exception as err:  # noqa: BLE001 - yaml's and OmegaConf's errors have many types
        raise Damaged(
            f".hydra/config.yaml does not parse as a run config ({(str(err).splitlines() or [type(err).__name__])[0]})"
        ) from None
    flat = {k: v for k, v in flatten(cfg).items() if k.split(".")[0] not in RUNTIME_KEYS}
    s, broken = _summary(run_dir)
    flops = s.get("flops_per_env_step") or {}
    T = cfg.get("loss", {}).get("T")
    row = {
        "run": i,
        "run_dir": str(run_dir),
        "status": s.get("status"),
        "error": s.get("error"),
        "step": s.get("step"),
        "total_steps": cfg.get("total_steps"),
        "seed": cfg.get("seed"),
        "algo": cfg["algo"]["name"],
        "loss": cfg["loss"]["name"],
        "env": cfg["env"]["name"],
        "env_id": cfg["env"].get("id", cfg["env"]["name"]),
        "env_family": cfg["env"].get("family", ""),
        "T": float(T) if isinstance(T, (int, float)) else math.nan,
        "clip": _fmt(cfg["loss"]["clip"]) if "clip" in cfg["loss"] else "",
        "wall_time_s": s.get("wall_time_s"),
        "precision": cfg.get("precision", "fp32"),  # configs older than the precision key trained in fp32
        "eval_episodes": cfg.get("eval_episodes"),
        "eval_epsilon": cfg["algo"].get("eval_epsilon"),
        "flops_estimate": flops.get("paper_estimate"),
        "flops_counted": flops.get("counted_total"),
        "group": json.dumps(flat, sort_keys=True, default=str),
        "damage": broken,
    }
    return row, flat, cfg, s


def _concat(frames: list[pd.DataFrame], columns: list[str]) -> pd.DataFrame:
    frames = [f for f in frames if len(f)]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=columns)


def load(paths: list[Path]) -> Runs:
    """Read every run directory under ``paths``."""
    dirs = find_run_dirs([Path(p) for p in paths])
    rows, configs, evals, trains, biases, unreadable = [], [], [], [], [], []
    for i, d in enumerate(dirs):
        try:
            row, flat, cfg, summary = _load_one(d, i)
        except Damaged as err:  # no config to label it by: listed on its own
            unreadable.append((str(d), str(err)))
            continue
        frames = []
        for name in ("eval.csv", "train.csv", "bias.csv"):
            try:
                frames.append(_read_csv(d / name, i))
            except Damaged as err:
                row["damage"] = row["damage"] or str(err)
                frames.append(pd.DataFrame())
        ev, tr, bi = frames
        if row["damage"] is None:
            row["damage"] = damage(cfg, summary, ev, tr)
        if row["damage"]:  # nothing of a damaged run enters a number or a curve
            ev, tr, bi = pd.DataFrame(), pd.DataFrame(), pd.DataFrame()
        evals.append(ev)
        trains.append(tr)
        biases.append(bi.rename(columns={"method": "bias_method"}))
        if row["step"] is None:  # summary.json missing (or without a step): as far as its logs go
            logged = [int(f.step.max()) for f in (evals[-1], trains[-1]) if len(f)]
            row["step"] = max(logged, default=None)
        rows.append(row)
        configs.append(flat)
    if not rows:
        raise ReportInputError(
            "no run directory under " + ", ".join(map(str, paths)) + " has a readable "
            ".hydra/config.yaml: " + "; ".join(f"{d} ({why})" for d, why in unreadable)
        )
    _labels(rows, configs)
    runs = pd.DataFrame(rows)
    ev = _concat(evals, ["run", "step", "return_mean", "time"])
    last = ev.sort_values("step").groupby("run").last() if len(ev) else pd.DataFrame(columns=["return_mean", "step"])
    runs["final_return"] = runs.run.map(last["return_mean"]).astype(float)
    runs["included"] = (runs.status == "finished") & runs.final_return.notna() & runs.damage.isna()
    runs["why_excluded"] = [
        ""
        if inc
        else f"damaged: {dmg}"
        if isinstance(dmg, str)
        else (f"status {st}" + (f": {err}" if err else "") if st != "finished" else "no evaluation in eval.csv")
        for inc, st, err, dmg in zip(runs.included, runs.status, runs.error, runs.damage)
    ]
    _drop_duplicates(runs)
    runs["discrete"] = runs.env_family.isin(DISCRETE_FAMILIES)
    return Runs(runs, ev, _concat(trains, ["run", "step"]), _concat(biases, ["run", "step"]), unreadable)


def _drop_duplicates(runs: pd.DataFrame) -> None:
    """Count each seed of a group once: of the included runs with the same group and seed, keep
    the one that trained furthest, then the first by path; mark the others excluded, as duplicates."""
    runs["duplicate_of"] = ""
    order = runs[runs.included].sort_values(["step", "run_dir"], ascending=[False, True], na_position="last")
    for _, same in order.groupby(["group", "seed"], sort=False, dropna=False):
        kept, dups = same.run_dir.iloc[0], same.index[1:]
        runs.loc[dups, "included"] = False
        runs.loc[dups, "duplicate_of"] = kept
        runs.loc[dups, "why_excluded"] = f"duplicate of {kept} (same config and seed)"


def with_labels(df: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """Long CSV rows of the included runs, joined with their run's labels (its config T as loss_T)."""
    keep = runs[runs.included][
        ["run", "env", "env_id", "method", "family", "algo", "loss", "T", "clip", "seed", "discrete", "group"]
    ].rename(columns={"T": "loss_T"})
    return df.merge(keep, on="run") if len(df) else df.assign(**{c: [] for c in keep.columns if c != "run"})
