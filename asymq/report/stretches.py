"""Where a run's wall time went: lost stretches, stalls, and the rest (training).

train.csv's ``time`` is the wall-clock seconds a run has trained, summed over its segments (one
per start or resume, summary.json ``segments``; asymq/recorder.py). Two things show up in it as
time without steps:

* a **lost stretch**: the machine went away without SIGTERM, so the run resumed from its last
  periodic checkpoint (``from_step``) and trained those steps again. The CSVs are cut back to the
  checkpoint, but ``wall_time_s`` goes on from the last summary.json written before the kill, so
  the time trained past the checkpoint appears as a jump in ``time`` at the first row after
  ``from_step``. Segments written since the Recorder records ``previous_step`` (the furthest step
  the previous summary reached) say exactly which steps were lost; older ones are estimated.
* a **stall**: a jump inside a segment (the process paused or starved of CPU); no step is lost.

Each row's *excess* is its time less the time of its steps at the median per-step time of the
rows around it (``WINDOW`` rows either side). The interval a row covers starts at the latest
``time`` any of the run's CSVs recorded at or before the previous row's step, so that the
evaluation and bias measurement that follow a row (their rows carry their own ``time``) do not
count as a jump. A SIGTERM resume loses nothing (the checkpoint is where the run was), and its
excess is the startup alone.

Threshold (``MIN_JUMP_S`` = 120 s): an excess above it is a lost stretch at a resume, or a stall
elsewhere. Over the campaign's results/ (2026-12: about 100 resumes from a SIGTERM checkpoint, 4 to
270 steps/s, packs of 1 to 6) a resume's startup (loading the checkpoint and the replay buffer,
building the envs) cost −12 to +6 s of excess, and a row on a busy machine at most about a
minute; its lost stretches cost 327-776 s, its pauses 140-2540 s. Two minutes sits far above a
startup and 2.7x under the smallest loss. A loss shorter than that (at 100 steps/s, under 12k
steps) cannot be told from a slow start by the time alone; ``previous_step`` tells it from now
on. The time lost is a lower bound: what was trained after the last summary write before the
kill (summary.json is written at each evaluation, every ``eval_every`` steps) is in no file.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

MIN_JUMP_S = 120.0  # seconds of excess that a startup or a busy machine does not reach (module docstring)
WINDOW = 25  # rows either side whose median per-step time is a row's expected pace


@dataclass(frozen=True)
class Stretch:
    """Steps trained, lost with a machine, and trained again: the run resumed at ``from_step``
    and lost the steps up to ``to_step``, in ``lost_s`` seconds. ``exact``: ``to_step`` is the
    segment's recorded ``previous_step``; else it is ``from_step + steps_estimate``, the lost
    seconds at the median steps/s around the resume (None where no rows give a pace)."""

    from_step: int
    to_step: int | None
    lost_s: float
    steps_estimate: int
    exact: bool


@dataclass(frozen=True)
class Stall:
    """``seconds`` beyond the run's pace between the rows at ``from_step`` and ``to_step``, inside
    a segment: the process paused or starved; no step was lost."""

    from_step: int
    to_step: int
    seconds: float


def excess(train: pd.DataFrame, logs: Sequence[pd.DataFrame] = ()) -> pd.DataFrame:
    """One row per train.csv row: ``prev_step``, ``step``, ``seconds`` (its interval), ``pace``
    (median seconds per step of the rows around it) and ``excess`` (seconds beyond that pace)."""
    if not {"step", "time"} <= set(train.columns):  # no rows, or a log without times
        return pd.DataFrame(columns=["prev_step", "step", "seconds", "pace", "excess"])
    rows = train[["step", "time"]].dropna().sort_values("step").drop_duplicates("step")
    logs = [lg for lg in logs if {"step", "time"} <= set(lg.columns)]
    steps, times = rows.step.to_numpy(np.int64), rows.time.to_numpy(float)
    prev = np.r_[0, steps[:-1]]
    # where the clock stood after the previous row: the latest time logged at or before its step
    logged = pd.concat([rows, *(lg[["step", "time"]].dropna() for lg in logs)]).groupby("step").time.max()
    clock = logged.cummax()
    at = np.searchsorted(clock.index.to_numpy(), prev, side="right") - 1
    start = np.minimum(np.where(at >= 0, clock.to_numpy()[np.maximum(at, 0)], 0.0), times)
    seconds = times - start
    per_step = pd.Series(seconds / np.maximum(steps - prev, 1))
    pace = per_step.rolling(2 * WINDOW + 1, center=True, min_periods=1).median().to_numpy()
    return pd.DataFrame(
        {"prev_step": prev, "step": steps, "seconds": seconds, "pace": pace, "excess": seconds - (steps - prev) * pace}
    )


def _resumes(rows: pd.DataFrame, summary: dict) -> dict[int, dict]:
    """The segment each resume's first row belongs to, by row index (the last, where several resumed within one row)."""
    found = {}
    for seg in (summary.get("segments") or [])[1:]:
        i = np.searchsorted(rows.step.to_numpy(), int(seg["from_step"]), side="right")
        if i < len(rows):
            found[int(i)] = seg
    return found


def _lost(rows: pd.DataFrame, summary: dict) -> dict[int, Stretch]:
    """The lost stretches of ``excess``'s rows, by the index of the row after the resume."""
    found = {}
    for i, seg in _resumes(rows, summary).items():
        start, previous, row = int(seg["from_step"]), seg.get("previous_step"), rows.iloc[i]
        exact = previous is not None and int(previous) > start
        if not exact and (previous is not None or row.excess <= MIN_JUMP_S):
            continue
        lost = max(float(row.excess), 0.0)
        estimate = int(round(lost / row.pace)) if row.pace > 0 else 0
        to_step = int(previous) if exact else (start + estimate if row.pace > 0 else None)
        found[i] = Stretch(start, to_step, lost, estimate, exact)
    return found


def lost_stretches(train: pd.DataFrame, summary: dict, logs: Sequence[pd.DataFrame] = ()) -> list[Stretch]:
    """Every lost stretch of a run: a resume whose first row's excess is over ``MIN_JUMP_S``
    (sign a), or whose segment recorded a ``previous_step`` beyond its ``from_step`` (sign b,
    exact). A recorded ``previous_step`` equal to ``from_step`` says nothing was lost (a jump there
    is a stall). ``logs``: the run's other CSVs (eval, bias), whose ``time`` marks work after a row."""
    return list(_lost(excess(train, logs), summary).values())


def stalls(train: pd.DataFrame, summary: dict, logs: Sequence[pd.DataFrame] = ()) -> list[Stall]:
    """Every stall: rows with excess over ``MIN_JUMP_S`` that are not a lost stretch, consecutive
    ones merged into one."""
    rows = excess(train, logs)
    return _stalls(rows, _lost(rows, summary))


def _stalls(rows: pd.DataFrame, lost: dict[int, Stretch]) -> list[Stall]:
    found: list[Stall] = []
    for i, row in rows.iterrows():
        if row.excess <= MIN_JUMP_S or i in lost:
            continue
        if found and found[-1].to_step == row.prev_step:  # the previous row stalled too
            last = found.pop()
            found.append(Stall(last.from_step, int(row.step), last.seconds + float(row.excess)))
        else:
            found.append(Stall(int(row.prev_step), int(row.step), float(row.excess)))
    return found


def wall_split(train: pd.DataFrame, summary: dict, logs: Sequence[pd.DataFrame] = ()) -> dict[str, float]:
    """The run's wall time (summary.json's ``wall_time_s``, else train.csv's final ``time``) in three
    parts: ``retrained_s`` (the lost stretches' seconds), ``stalled_s`` (the stalls') and
    ``trained_s`` (the rest: training, evaluations, bias measurements, startups)."""
    last = float(train.time.max()) if "time" in train and train.time.notna().any() else 0.0
    total = float(summary.get("wall_time_s") or last)
    rows = excess(train, logs)
    lost = _lost(rows, summary)
    retrained = sum(s.lost_s for s in lost.values())
    stalled = sum(s.seconds for s in _stalls(rows, lost))
    return {"trained_s": total - retrained - stalled, "retrained_s": retrained, "stalled_s": stalled}
