"""Fig 2's toy experiment: the SMSE loss landscape and gradient steps on negative TD errors.

    python -m asymq.report.toy [--out DIR] [--temperatures 0.5 1 2 5 inf] [--steps 10] [--lr 0.1]

Per sample, SMSE's landscape is Eq 6, l_T(δ) = −δ·T·e^(−δ/T) + T²·(1 − e^(−δ/T)), whose
gradient δ·e^(−δ/T) (Eq 15) is Eq 5's up to the batch's shared normalising constant (Eq 14);
T = ∞ is MSE's δ²/2. A batch of TD errors δ = y − Q, all negative (over-estimation), takes
gradient steps on its Q values: Q ← Q − lr·∂l/∂Q = Q + lr·l'(δ), so δ ← δ − lr·δ·e^(−δ/T).
With T > 0 a negative δ's step is e^(|δ|/T) times MSE's, so over-estimates shrink faster the
smaller T, and small T pushes them past 0 (the paper: "samples shift from negative TD-error to
positive TD-error as we lower the temperature").
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd


def landscape(delta: np.ndarray, T: float) -> np.ndarray:
    """Eq 6 per sample (δ²/2 at T = ∞)."""
    if math.isinf(T):
        return delta**2 / 2
    e = np.exp(-delta / T)
    return -delta * T * e + T**2 * (1 - e)


def gradient(delta: np.ndarray, T: float) -> np.ndarray:
    """dl/dδ = δ·e^(−δ/T) (Eq 15)."""
    return delta if math.isinf(T) else delta * np.exp(-delta / T)


def simulate(delta0: np.ndarray, T: float, steps: int, lr: float) -> np.ndarray:
    """TD errors after 0..steps gradient steps on Q under Eq 6: shape [steps + 1, batch]."""
    path = [np.asarray(delta0, dtype=float)]
    for _ in range(steps):
        path.append(path[-1] - lr * gradient(path[-1], T))
    return np.stack(path)


def initial_td(batch: int, seed: int = 0) -> np.ndarray:
    """A batch of TD errors that are all negative: −|N(1, 0.3²)|."""
    return -np.abs(np.random.default_rng(seed).normal(1.0, 0.3, batch))


def _label(T: float) -> str:
    return "T=∞ (MSE)" if math.isinf(T) else f"T={T:g}"


def run(
    out: Path, temperatures: list[float], steps: int = 10, lr: float = 0.1, batch: int = 256, seed: int = 0
) -> pd.DataFrame:
    """Write Figs 2a–d and the final TD errors; returns per T the final mean, std, share ≥ 0."""
    out.mkdir(parents=True, exist_ok=True)
    delta0 = initial_td(batch, seed)
    paths = {T: simulate(delta0, T, steps, lr) for T in temperatures}

    fig, ax = plt.subplots(figsize=(5, 4))
    d = np.linspace(-3, 3, 301)
    for T in temperatures:
        ax.plot(d, landscape(d, T), label=_label(T))
    ax.set(title="Fig 2a: SMSE landscape (Eq 6)", xlabel="TD error δ", ylabel="loss", ylim=(0, 10))
    ax.legend(fontsize=8)
    _save(fig, out / "fig2a_landscape.png")

    fig, axes = plt.subplots(1, len(temperatures), figsize=(3 * len(temperatures), 3.2), sharey=True)
    for ax, T in zip(np.atleast_1d(axes), temperatures):
        ax.plot(np.arange(steps + 1), paths[T][:, :40], color="tab:blue", lw=0.6, alpha=0.6)
        ax.axhline(0, color="k", lw=0.6)
        ax.set(title=_label(T), xlabel="gradient step")
    np.atleast_1d(axes)[0].set_ylabel("TD error δ (40 of the batch)")
    fig.suptitle("Figs 2b–c: TD-error trajectories")
    _save(fig, out / "fig2bc_trajectories.png")

    fig, ax = plt.subplots(figsize=(6, 4))
    rows = []
    lo, hi = np.percentile(np.concatenate([p[-1] for p in paths.values()]), [1, 99])
    bins, x = np.linspace(lo, hi, 60), np.linspace(lo, hi, 400)
    for T in temperatures:
        final = paths[T][-1]
        mu, sd = final.mean(), max(final.std(), 1e-6)  # the maximum-likelihood Gaussian
        _, _, patches = ax.hist(final, bins=bins, density=True, alpha=0.3, label=_label(T))
        ax.plot(
            x, np.exp(-(((x - mu) / sd) ** 2) / 2) / (sd * math.sqrt(2 * math.pi)), color=patches[0].get_facecolor()[:3]
        )
        rows.append({"T": T, "mean": final.mean(), "std": final.std(), "share_nonnegative": (final >= 0).mean()})
    ax.set(
        title=f"Fig 2d: TD errors after {steps} steps (fitted Gaussians)",
        xlabel="TD error δ (1st–99th percentile)",
        ylabel="density",
        xlim=(lo, hi),
    )
    ax.legend(fontsize=8)
    _save(fig, out / "fig2d_final_histograms.png")

    pd.DataFrame({_label(T): p[-1] for T, p in paths.items()}).to_csv(out / "fig2_final_td.csv", index=False)
    return pd.DataFrame(rows)


def _save(fig: plt.Figure, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m asymq.report.toy", description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("report/fig2"))
    parser.add_argument("--temperatures", type=float, nargs="+", default=[0.5, 1.0, 2.0, 5.0, math.inf])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--lr", type=float, default=0.1)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if any(T == 0 for T in args.temperatures):
        print("error: T = 0 is undefined (Eq 6 divides by T); pick T ≠ 0 or inf for MSE.")
        return 2
    summary = run(args.out, args.temperatures, args.steps, args.lr, args.batch, args.seed)
    print(f"Fig 2 toy: {args.batch} TD errors from −|N(1, 0.3²)|, {args.steps} steps of lr {args.lr} on Eq 6")
    for r in summary.itertuples():
        print(f"  {_label(r.T):10s} final TD error {r.mean:+.3f} ± {r.std:.3f}, {100 * r.share_nonnegative:3.0f}% ≥ 0")
    print(
        f"wrote {args.out}/fig2a_landscape.png, fig2bc_trajectories.png, fig2d_final_histograms.png, fig2_final_td.csv"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
