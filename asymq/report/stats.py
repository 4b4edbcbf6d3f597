"""The statistics behind the results page's verdicts: a difference of two arms' means with Welch's t
interval, the equivalence test (TOST) that decides "comparable", and the per-run metrics.

Why Welch (docs/design.md#verdict-statistics): at 5 seeds per arm the percentile bootstrap covers
the true difference only about 85-90% of the time for a nominal 95%, since a resample of 5 seeds
understates the spread; Welch's interval holds its level there for normal returns and for arms whose
seeds fail at similar rates (``benchmarks/interval_coverage.py``; ``tests/test_stats.py`` requires at
least 93%). Where one arm has failed seeds and the other none, no interval from 5 seeds covers well
(Welch 81-84%, the bootstrap 65-81%). It is closed-form, so the page needs no seed for it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

LEVEL = 0.95  # the level of every interval on the page
EQUIVALENCE_MARGIN = 0.10  # TOST: equivalent when the 90% interval lies within ±10% of the reference arm's mean
LAST_FRACTION = 0.10  # "the last 10% of training": the evaluations after 90% of the run's steps


@dataclass(frozen=True)
class Difference:
    """mean(b) − mean(a) with Welch's interval at ``level``."""

    diff: float
    lo: float
    hi: float
    level: float

    def excludes_zero(self) -> bool:
        return self.lo > 0 or self.hi < 0

    def holds(self, x: float) -> bool:
        return self.lo <= x <= self.hi

    def side(self) -> int:
        """+1 when the interval lies above 0, −1 below, 0 when it holds 0."""
        return 1 if self.lo > 0 else -1 if self.hi < 0 else 0


def welch(a: np.ndarray, b: np.ndarray, level: float = LEVEL) -> Difference:
    """mean(b) − mean(a) and Welch's t interval (unequal variances, Welch–Satterthwaite degrees of
    freedom). Both arms need 2 or more values; two arms without spread give a zero-width interval."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 2 or len(b) < 2:
        raise ValueError(f"Welch's interval needs 2 or more seeds per arm, not {len(a)} and {len(b)}")
    diff = float(b.mean() - a.mean())
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    se = math.sqrt(va + vb)
    if se == 0:
        return Difference(diff, diff, diff, level)
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    half = float(stats.t.ppf(0.5 + level / 2, df)) * se
    return Difference(diff, diff - half, diff + half, level)


def bootstrap(a: np.ndarray, b: np.ndarray, reps: int = 10_000, seed: int = 0, level: float = LEVEL) -> Difference:
    """mean(b) − mean(a) with the percentile-bootstrap interval, each arm redrawn on its own (seeded,
    so a page regenerates the same). Too narrow at 5 seeds: an extra column, never a verdict."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    rng = np.random.RandomState(seed)
    da = a[rng.randint(0, len(a), (reps, len(a)))].mean(1)
    db = b[rng.randint(0, len(b), (reps, len(b)))].mean(1)
    tail = 100 * (1 - level) / 2
    lo, hi = np.percentile(db - da, [tail, 100 - tail])
    return Difference(float(b.mean() - a.mean()), float(lo), float(hi), level)


@dataclass(frozen=True)
class Equivalence:
    """The two one-sided tests of b against the reference arm a, at margin ±``margin``."""

    margin: float
    at90: Difference  # the TOST interval: equivalence at α = 0.05 when it lies within ±margin
    at95: Difference  # the difference's interval: b differs from a when it excludes 0

    @property
    def equivalent(self) -> bool:
        return -self.margin < self.at90.lo and self.at90.hi < self.margin


def equivalence(a: np.ndarray, b: np.ndarray, margin: float) -> Equivalence:
    return Equivalence(margin, welch(a, b, 1 - 2 * (1 - LEVEL)), welch(a, b, LEVEL))


def equivalence_verdict(e: Equivalence, reference: str) -> str:
    """equivalent (the 90% interval within the margin) / above / below (the 95% interval excludes 0) /
    not shown equivalent. An arm can be both equivalent and, by a small amount, below: then both are said."""
    differs = {1: f"above {reference}", -1: f"below {reference}", 0: ""}[e.at95.side()]
    if e.equivalent:
        return f"equivalent to {reference} within the margin" + (
            f", though {differs} (the 95% interval excludes 0)" if differs else ""
        )
    if differs:
        return f"{differs}: the 95% interval excludes 0"
    return "not shown equivalent: the 90% interval reaches past the margin, and the 95% interval holds 0"


def run_metrics(evals: pd.DataFrame, total_steps: int) -> dict[str, float]:
    """A run's three metrics from its evaluations (``step``, ``return_mean``): the final return (the
    paper's), the mean over the last ``LAST_FRACTION`` of training, and the mean over all evaluations
    (the area under the learning curve per evaluation)."""
    ev = evals.sort_values("step")
    r = ev.return_mean.to_numpy(float)
    if not len(r):
        return {"final": math.nan, "last10": math.nan, "auc": math.nan}
    last = ev.step.to_numpy() > (1 - LAST_FRACTION) * total_steps
    return {
        "final": float(r[-1]),
        "last10": float(r[last].mean()) if last.any() else float(r[-1]),
        "auc": float(r.mean()),
    }


METRICS = {
    "final": "final return",
    "last10": f"mean over the last {LAST_FRACTION:.0%} of training",
    "auc": "mean over all evaluations",
}
