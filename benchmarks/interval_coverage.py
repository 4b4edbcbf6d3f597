"""How often a 95% interval of a difference of means covers the truth, at 5 seeds per arm.

    python benchmarks/interval_coverage.py [--pairs 20000] [--seeds 5]

Draws ``--pairs`` pairs of arms from known distributions (normal returns; arms that mix good and
failed seeds) and counts how often Welch's t interval and the percentile bootstrap (1,000
replicates, on the first 4,000 pairs) hold the true difference. The results page's verdicts use
Welch (asymq/report/stats.py; docs/design.md#verdict-statistics quotes this table).
"""

from __future__ import annotations

import argparse

import numpy as np

from asymq.report.stats import welch


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--pairs", type=int, default=20_000)
    p.add_argument("--seeds", type=int, default=5)
    args = p.parse_args()
    rng, n, k = np.random.default_rng(0), args.pairs, args.seeds

    def normal(m, s):
        return rng.normal(m, s, (n, k)), m

    def mix(p_fail, good, failed, sd):
        fail = rng.random((n, k)) < p_fail
        return np.where(fail, rng.normal(failed, sd, (n, k)), rng.normal(good, sd, (n, k))), (
            1 - p_fail
        ) * good + p_fail * failed

    cases = [
        ("normal, unequal spreads", normal(1900, 800), normal(3500, 300)),
        ("normal, no difference", normal(0, 1), normal(0, 1)),
        ("30% failed seeds in both arms", mix(0.3, 3000, 800, 200), mix(0.3, 3500, 800, 200)),
        ("10% failed seeds in both arms", mix(0.1, 3300, 800, 300), mix(0.1, 3300, 800, 300)),
        ("50% failed seeds in both arms", mix(0.5, 3300, 800, 300), mix(0.5, 3300, 800, 300)),
        ("40% against 10% failed seeds", mix(0.4, 3300, 800, 200), mix(0.1, 3500, 800, 200)),
        ("30% failed seeds against none", mix(0.3, 3300, 800, 300), normal(3300, 300)),
        ("10% failed seeds against none", mix(0.1, 3300, 800, 100), normal(3400, 300)),
    ]
    boot_n = min(n, 4000)
    print(f"| arms ({k} seeds each) | Welch 95% ({n} pairs) | percentile bootstrap 95% ({boot_n} pairs) |")
    print("|---|---|---|")
    for name, (a, ma), (b, mb) in cases:
        truth = mb - ma
        w = np.mean([welch(x, y).holds(truth) for x, y in zip(a, b)])
        ia, ib = rng.integers(0, k, (boot_n, 1000, k)), rng.integers(0, k, (boot_n, 1000, k))
        da = np.take_along_axis(np.repeat(a[:boot_n, None], 1000, 1), ia, 2).mean(2)
        db = np.take_along_axis(np.repeat(b[:boot_n, None], 1000, 1), ib, 2).mean(2)
        lo, hi = np.percentile(db - da, [2.5, 97.5], axis=1)
        print(f"| {name} | {w:.1%} | {np.mean((lo <= truth) & (truth <= hi)):.1%} |")


if __name__ == "__main__":
    main()
