"""The verdict statistics (asymq/report/stats.py): Welch's interval holds its coverage at 5 seeds,
the equivalence test decides each of its four verdicts as hand computation says, and the three
per-run metrics read the right evaluations."""

import numpy as np
import pandas as pd
import pytest

from asymq.report import stats

PAIRS = 4000  # pairs of 5-seed arms per distribution


def _coverage(interval, a: np.ndarray, b: np.ndarray, truth: float) -> float:
    hits = [interval(x, y).holds(truth) for x, y in zip(a, b)]
    return float(np.mean(hits))


def _mix(rng, p_fail: float, good: float, failed: float, sd: float) -> tuple[np.ndarray, float]:
    """5-seed arms of which each seed fails (returns near ``failed``) with probability ``p_fail``."""
    fail = rng.random((PAIRS, 5)) < p_fail
    x = np.where(fail, rng.normal(failed, sd, (PAIRS, 5)), rng.normal(good, sd, (PAIRS, 5)))
    return x, (1 - p_fail) * good + p_fail * failed


def test_welch_coverage_at_5_seeds_normal_and_bimodal():
    rng = np.random.default_rng(0)
    # normal returns, unequal spreads (an MSE arm against a better, steadier SMSE arm)
    a, b = rng.normal(1900, 800, (PAIRS, 5)), rng.normal(3500, 300, (PAIRS, 5))
    assert _coverage(stats.welch, a, b, 1600) >= 0.93
    # bimodal: good and failed seeds in both arms, the better arm with a higher good mode
    (a, ma), (b, mb) = _mix(rng, 0.3, 3000, 800, 200), _mix(rng, 0.3, 3500, 800, 200)
    welch_cov = _coverage(stats.welch, a, b, mb - ma)
    assert welch_cov >= 0.93
    # the percentile bootstrap, at 5 seeds, falls short on the same draws: why verdicts do not use it
    boot = lambda x, y: stats.bootstrap(x, y, reps=400)
    assert _coverage(boot, a[:1000], b[:1000], mb - ma) < 0.91 < welch_cov


def test_welch_by_hand():
    d = stats.welch(np.array([1, 2, 3, 4, 5.0]), np.array([3, 4, 5, 6, 7.0]))
    # diff 2; each arm's variance of the mean 2.5/5; se 1; df 8; t(0.975, 8) = 2.3060
    assert d.diff == 2 and d.lo == pytest.approx(2 - 2.3060, abs=1e-3) and d.hi == pytest.approx(2 + 2.3060, abs=1e-3)
    flat = stats.welch(np.full(5, 3.0), np.full(5, 4.0))
    assert (flat.lo, flat.hi) == (1.0, 1.0)
    with pytest.raises(ValueError, match="2 or more seeds"):
        stats.welch(np.array([1.0]), np.array([1.0, 2.0]))


REF = np.array([3000, 3100, 3200, 3300, 3400.0])  # mean 3200, std 158: margin ±320


@pytest.mark.parametrize(
    "shift, spread, ref_spread, expected",
    [
        (0, 1, 1, "equivalent to TD3 within the margin"),  # 90% interval ±186: inside ±320
        (-200, 0.1, 0.1, "equivalent to TD3 within the margin, though below TD3"),  # 90%: [−219, −181]
        (-900, 1, 1, "below TD3: the 95% interval excludes 0"),
        (900, 1, 1, "above TD3: the 95% interval excludes 0"),
        (0, 8, 1, "not shown equivalent"),  # the same mean, 8× the spread
    ],
)
def test_tost_verdicts(shift, spread, ref_spread, expected):
    a = REF.mean() + ref_spread * (REF - REF.mean())
    b = REF.mean() + spread * (REF - REF.mean()) + shift
    e = stats.equivalence(a, b, stats.EQUIVALENCE_MARGIN * a.mean())
    v = stats.equivalence_verdict(e, "TD3")
    assert v.startswith(expected), v


def test_tost_by_hand():
    # b = REF − 200: diff −200, se = sqrt(2 · 25000/5) = 100, df 8; t(0.95, 8) = 1.8595, t(0.975, 8) = 2.3060
    e = stats.equivalence(REF, REF - 200, 320)
    assert e.at90.lo == pytest.approx(-200 - 185.95, abs=0.1) and e.at90.hi == pytest.approx(-200 + 185.95, abs=0.1)
    assert e.at95.hi == pytest.approx(-200 + 230.60, abs=0.1)  # holds 0 at 95%
    assert not e.equivalent  # −385.95 is past −320
    assert stats.equivalence_verdict(e, "TD3").startswith("not shown equivalent")
    e = stats.equivalence(REF, REF - 120, 320)  # 90%: [−305.95, 65.95] inside ±320
    assert e.equivalent and stats.equivalence_verdict(e, "TD3") == "equivalent to TD3 within the margin"


def test_run_metrics_final_last_tenth_and_all_evaluations():
    ev = pd.DataFrame({"step": np.arange(1, 21) * 50, "return_mean": np.arange(1, 21, dtype=float)})
    m = stats.run_metrics(ev.sample(frac=1, random_state=0), total_steps=1000)  # any row order
    # final: step 1000's 20; last 10%: steps after 900 (950, 1000): 19.5; all: mean of 1..20
    assert m == {"final": 20.0, "last10": 19.5, "auc": 10.5}
