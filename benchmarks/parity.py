"""Learning parity: does precision=bf16 learn as well as fp32? DDPG+SMSE (T=3) on Hopper-v4, five
seeds per precision, each precision one packed population, both side by side.

    python benchmarks/parity.py                  # train (or resume) into --dir, then analyse
    python benchmarks/parity.py --analyse-only   # only the analysis of what --dir holds

The runs live outside the work tree (``--dir``, default ``~/.cache/asymq/parity``) and checkpoint
every 50k steps: rerunning the command resumes unfinished runs and skips finished ones (the
packed launcher's own behaviour). The analysis prints, per precision, the final evaluation
return and the mean of the evaluations in the last 20k steps, as mean ± std over seeds, the
difference bf16 − fp32 with Welch's 95% interval and the 90% interval of the equivalence test, the
Q and EBR each arm ends with, and the verdict of the results page's parity rule
(asymq/report/stats.py): bf16 learns as fp32 when the 90% interval lies within ±10% of fp32's
mean. It writes
the learning curves through ``python -m asymq.report`` and copies every run's small files
(config, train/eval CSVs, summary) into ``--out``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd

LAST = 20_000  # "mean of the last 20k steps": the evaluations after total_steps - LAST


def sweep_command(args: argparse.Namespace) -> list[str]:
    seeds = ",".join(str(s) for s in range(1, args.seeds + 1))
    return [
        sys.executable,
        "-m",
        "asymq",
        "-m",
        "algo=ddpg",
        "loss=smse",
        "loss.T=3",
        f"env={args.env}",
        f"seed={seeds}",
        "precision=fp32,bf16",
        f"total_steps={args.steps}",
        "checkpoint_every=50000",
        "launcher=packed",
        f"hydra.sweep.dir={args.dir}",
        *args.overrides,
    ]


def analyse(sweep: Path, out: Path) -> str:
    from asymq.report.stats import EQUIVALENCE_MARGIN, equivalence  # the results page's rule
    from asymq.report.runs import load

    runs = load([sweep])
    rows = []
    for _, r in runs.runs.iterrows():
        ev = runs.evals[runs.evals.run == r.run]
        tr = runs.trains[runs.trains.run == r.run]
        precision = "bf16" if "precision=bf16" in r.run_dir else "fp32"
        total = int(r.total_steps)
        rows.append(
            {
                "precision": precision,
                "seed": r.seed,
                "status": r.status,
                "step": r.step,
                "final": r.final_return,
                "last20k": ev[ev.step > total - LAST].return_mean.mean(),
                "q_mean": tr[tr.step > total - LAST].q_mean.mean(),
                "ebr": tr[tr.step > total - LAST].ebr.mean(),
                "critic_loss": tr[tr.step > total - LAST].critic_loss.mean(),
            }
        )
    df = pd.DataFrame(rows).sort_values(["precision", "seed"])
    lines = [f"Learning parity, {sweep}: DDPG+SMSE T=3, {df.seed.nunique()} seeds per precision"]
    lines.append(df.to_string(index=False, float_format=lambda v: f"{v:.1f}" if abs(v) >= 10 else f"{v:.3f}"))
    done = df[df.status == "finished"]
    arms = {p: done[done.precision == p] for p in ("fp32", "bf16")}
    if any(len(a) < 2 for a in arms.values()):
        lines.append("not enough finished runs per precision for the comparison yet")
        return "\n".join(lines)
    lines.append("")
    lines.append(
        f"| metric | fp32 | bf16 | bf16 − fp32, Welch 95% | 90% interval | within ±{EQUIVALENCE_MARGIN:.0%} of fp32 |"
    )
    lines.append("|---|---|---|---|---|---|")
    verdicts = []
    for col, name in (("final", "final return"), ("last20k", f"mean return, last {LAST // 1000}k steps")):
        a, b = arms["fp32"][col].to_numpy(float), arms["bf16"][col].to_numpy(float)
        e = equivalence(a, b, EQUIVALENCE_MARGIN * abs(a.mean()))
        verdicts.append(e.equivalent)
        lines.append(
            f"| {name} | {a.mean():.0f} ± {a.std(ddof=1):.0f} | {b.mean():.0f} ± {b.std(ddof=1):.0f} | "
            f"{e.at95.diff:+.0f} [{e.at95.lo:+.0f}, {e.at95.hi:+.0f}] | [{e.at90.lo:+.0f}, {e.at90.hi:+.0f}] | "
            f"{'yes' if e.equivalent else 'no'} |"
        )
    for col in ("q_mean", "ebr", "critic_loss"):
        a, b = arms["fp32"][col], arms["bf16"][col]
        lines.append(
            f"| {col} (last {LAST // 1000}k steps) | {a.mean():.3g} ± {a.std(ddof=1):.2g} | "
            f"{b.mean():.3g} ± {b.std(ddof=1):.2g} | | | |"
        )
    failed = df[df.status != "finished"]
    lines.append("")
    lines.append(
        f"runs not finished: {len(failed)}"
        + (
            f" ({', '.join(failed.precision + ' seed ' + failed.seed.astype(str) + ': ' + failed.status)})"
            if len(failed)
            else ""
        )
    )
    lines.append(
        "verdict: "
        + (
            "bf16 learns as fp32 by the parity rule (equivalent within the margin)"
            if all(verdicts)
            else "bf16 does NOT pass the parity rule; see the rows above"
        )
    )
    text = "\n".join(lines)
    out.mkdir(parents=True, exist_ok=True)
    for d in sorted(p.parent.parent for p in sweep.glob("*/.hydra/config.yaml")):
        dest = out / "runs" / d.name
        (dest / ".hydra").mkdir(parents=True, exist_ok=True)
        shutil.copy2(d / ".hydra" / "config.yaml", dest / ".hydra" / "config.yaml")
        for name in ("train.csv", "eval.csv", "summary.json"):
            if (d / name).exists():
                shutil.copy2(d / name, dest / name)
    subprocess.run([sys.executable, "-m", "asymq.report", str(out / "runs"), "--out", str(out / "report")], check=True)
    (out / "parity.md").write_text(text + "\n")
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--dir", type=Path, default=Path.home() / ".cache" / "asymq" / "parity")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "parity")
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--env", default="hopper")
    parser.add_argument("--analyse-only", action="store_true")
    parser.add_argument("overrides", nargs="*", help="extra overrides for the sweep")
    args = parser.parse_args()
    if not args.analyse_only:
        cmd = sweep_command(args)
        print("+", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True)
    print(analyse(args.dir, args.out))


if __name__ == "__main__":
    main()
