"""How fast one arm of the results campaign trains per member at several pack sizes, with packs
side by side as the campaign's launcher runs them (one pack per core), and the hours a 1M-step
run takes at that pace: what a campaign piece that must finish within one working session holds.

    python benchmarks/campaign_pace.py [--members 1,2,3] [--steps 3000] [--warmup 1000] [--side-by-side 2] [--threads 1] ARM...

ARM is one run's overrides as a campaign stage sets them (asymq/conf/campaign/<stage>.yaml), e.g.
``algo=dqn env=minatar_breakout loss=smse loss.T=20`` (stage 4) or
``algo=td3 env=hopper loss=mse precision=bf16`` (stage 3). Each row trains, in each of
``--side-by-side`` fresh processes at once, a pack of E members (seeds 1..E) through the real
trainer: ``warmup`` random steps, then ``steps`` trained steps, with one evaluation of one episode
at the end (benchmarks/packing.py's worker). Per-member steps/s is the mean of train.csv's
intervals after the first trained fifth, over the processes; the hours are 1M steps at that pace,
so they leave out the faster random warm-up and the arm's evaluations (on MuJoCo, 10 episodes every
5,000 steps), which the campaign's own runs show in their wall time (docs/results.md, every run).
Rows run one after another in ``--rounds`` interleaved rounds; read the median.
"""

from __future__ import annotations

import argparse
import statistics
import sys

from packing import collect, spawn

MILLION = 1_000_000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("arm", nargs="+", help="the run's overrides (k=v), as its campaign stage sets them")
    parser.add_argument("--members", default="1,2,3", help="pack sizes E to measure")
    parser.add_argument("--steps", type=int, default=3000, help="trained env steps per measurement")
    parser.add_argument("--warmup", type=int, default=1000, help="random steps before training")
    parser.add_argument("--side-by-side", type=int, default=2, help="packs trained at once (the campaign: 2)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads per process (the campaign: 1)")
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args()
    if args.threads < 1:
        sys.exit(f"error: --threads {args.threads}: give 1 or more torch threads per process.")
    bad = [a for a in args.arm if "=" not in a]
    if bad:
        sys.exit(
            f"error: {' '.join(bad)} is not an override; give the arm as k=v pairs, e.g. algo=dqn env=minatar_breakout."
        )
    precision = next((a.split("=", 1)[1] for a in args.arm if a.startswith("precision=")), "fp32")
    arm = " ".join(a for a in args.arm if not a.startswith("precision="))
    sizes = [int(n) for n in args.members.split(",")]
    per_member: dict[int, list[float]] = {n: [] for n in sizes}
    for rnd in range(args.rounds):
        for n in sizes:
            done = collect(
                [
                    spawn("asymq", n, args.threads, args.steps, args.warmup, {}, precision, arm)
                    for _ in range(args.side_by_side)
                ]
            )
            per_member[n].append(statistics.mean(d["sps"] for d in done) / n)
            print(f"  round {rnd + 1}: E={n}: {per_member[n][-1]:.0f} steps/s per member", file=sys.stderr, flush=True)
    print(
        f"{arm} precision={precision}: {args.side_by_side} pack(s) side by side, "
        f"{args.threads} thread(s) each, {args.warmup} random steps then "
        f"{args.steps} trained, median of {args.rounds} round(s)"
    )
    print("| members per pack | steps/s per member | member-steps/s, all packs | hours for 1M steps |")
    print("|---|---|---|---|")
    for n in sizes:
        sps = statistics.median(per_member[n])
        print(f"| {n} | {sps:.0f} | {sps * n * args.side_by_side:.0f} | {MILLION / sps / 3600:.1f} |")


if __name__ == "__main__":
    main()
