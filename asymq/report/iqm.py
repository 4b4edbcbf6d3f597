"""Interquartile mean with a 95% stratified-bootstrap confidence interval (Agarwal et al., 2021).

The same computation as rliable's ``get_interval_estimates(scores, lambda x:
np.array([metrics.aggregate_iqm(x)]))`` with the percentile method: each replicate redraws, for
every task (column) on its own, as many runs as there are with replacement; the interval is the
2.5 and 97.5 percentiles of the replicates' IQMs. Given ``np.random.RandomState(seed)``, the draws
are rliable's under ``np.random.seed(seed)`` (tested against its numbers). Kept here instead of
importing rliable, whose ``arch`` dependency does not import under pandas 3.
"""

from __future__ import annotations

import numpy as np

# Fewer seeds than this in an arm give no bootstrap interval: from 2 seeds a resample can only be one
# of 3 multisets, so the "interval" is little more than the extremes of the seeds. The tables bold
# no cell of fewer seeds either.
MIN_SEEDS_FOR_INTERVAL = 3


def trimmed_mean(x: np.ndarray, cut: float = 0.25) -> np.ndarray:
    """Mean over the last axis without its lowest and highest ``int(cut · n)`` values
    (scipy.stats.trim_mean, which rliable's aggregate_iqm calls)."""
    n = x.shape[-1]
    k = int(cut * n)
    return np.sort(x, axis=-1)[..., k : n - k].mean(axis=-1)


def iqm(scores: np.ndarray) -> float:
    """25%-trimmed mean over all runs and tasks."""
    return float(trimmed_mean(np.asarray(scores, dtype=float).ravel()))


def iqm_ci(scores: np.ndarray, reps: int = 2000, size: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """(IQM, lower, upper) of ``scores`` shaped [runs, tasks] (a 1-d array is one task)."""
    x = np.asarray(scores, dtype=float)
    x = x[:, None] if x.ndim == 1 else x
    n, m = x.shape
    rng = np.random.RandomState(seed)
    idx = rng.choice(n, (reps, n, m), replace=True)
    boot = trimmed_mean(x[idx, np.arange(m)].reshape(reps, -1))
    alpha = (1.0 - size) / 2
    lo, hi = np.percentile(boot, [100 * alpha, 100 * (1 - alpha)])
    return iqm(x), float(lo), float(hi)
