"""Env steps/s of DDPG+SMSE on Hopper-v4: a plain CleanRL-style reference vs asymq with 1 member
and packs of 2, 5 and 10 members (aggregate member-steps/s), with each process's peak memory.

    python benchmarks/packing.py [--steps 1000] [--warmup 1000] [--rounds 2] [--packs 1,2,5,10]

Every measurement runs in its own fresh process (thread settings and OMP's wait policy must be
fixed before torch is imported; peak RSS is per process), and the configurations are
interleaved in ``--rounds`` rounds, so drift on a shared machine hits them alike: read the
ratios, which come from the median of the rounds. asymq runs the real trainer (``train``) with
``algo=ddpg loss=smse env=hopper``, ``warmup`` random steps, then ``steps`` trained steps; its
steps/s is the mean of the train.csv intervals after the first trained fifth. The reference
(benchmarks/reference_ddpg.py) is timed the same way. Rows:

  reference, 1 thread          torch.set_num_threads(1)
  reference, torch default     CleanRL as written: torch's default threads (= cores), OMP active wait
                               (timed over a quarter of the steps: it is that slow)
  asymq E=n, fp32|bf16         one process, one population of n members, threads=1 (the default), precision
  asymq E=n, 2 threads         (--threads-rows) threads=2 with OMP_WAIT_POLICY=ACTIVE or PASSIVE
  asymq 2 x E=n side by side   two processes at once, 1 thread each (launcher=packed on 2 cores)

"asymq E=1, fp32" is also a user's single run with asymq's defaults; its "vs ref default" column
compares it with the reference at torch's defaults.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).parent


DEFAULT_ARM = "algo=ddpg loss=smse env=hopper"  # each member then gets its own T from [3, 5, 10, 20, 50]


def worker(
    kind: str, members: int, threads: int, steps: int, warmup: int, precision: str = "fp32", arm: str = DEFAULT_ARM
) -> dict:
    """One measurement in this process (torch not imported yet). ``arm``: the runs' overrides
    (benchmarks/campaign_pace.py passes a campaign stage's); the members are seeds 1..members."""
    import resource

    import torch

    if threads:
        torch.set_num_threads(threads)
    if kind == "reference":
        sys.path.insert(0, str(HERE))
        from reference_ddpg import cleanrl_style_sps

        sps = cleanrl_style_sps(steps if threads else max(steps // 4, 100), warmup)  # default threads: slow
    else:
        import pandas as pd

        from asymq.config import compose
        from asymq.rundir import population
        from asymq.train import train

        log_every = max(steps // 10, 50)
        with tempfile.TemporaryDirectory() as tmp:
            mixed_t = arm == DEFAULT_ARM
            cfgs = [
                compose(
                    [
                        *arm.split(),
                        f"seed={s + 1}",
                        *([f"loss.T={[3, 5, 10, 20, 50][s % 5]}"] if mixed_t else []),
                        f"total_steps={warmup + steps}",
                        f"algo.learning_starts={warmup}",
                        f"eval_every={warmup + steps}",
                        "eval_episodes=1",
                        f"log_every={log_every}",
                        "device=cpu",
                        f"threads={threads or 1}",
                        "checkpoint_every=100000000",
                        f"precision={precision}",
                    ]
                )
                for s in range(members)
            ]
            train(population(cfgs, [Path(tmp) / f"m{e}" for e in range(members)]))
            df = pd.read_csv(Path(tmp) / "m0" / "train.csv")
        trained = df[df.step > warmup + steps // 5 + log_every - 1]
        sps = float(trained.sps.mean()) * members  # aggregate member-steps/s
    return {
        "sps": sps,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "threads": torch.get_num_threads(),
    }


def spawn(
    kind: str,
    members: int,
    threads: int,
    steps: int,
    warmup: int,
    env: dict,
    precision: str = "fp32",
    arm: str = DEFAULT_ARM,
) -> subprocess.Popen:
    cmd = [
        sys.executable,
        __file__,
        "--worker",
        kind,
        str(members),
        str(threads),
        str(steps),
        str(warmup),
        precision,
        arm,
    ]
    return subprocess.Popen(cmd, env={**os.environ, **env}, stdout=subprocess.PIPE, text=True)


def collect(procs: list[subprocess.Popen]) -> list[dict]:
    out = []
    for p in procs:
        stdout, _ = p.communicate()
        if p.returncode != 0:
            raise RuntimeError(f"worker failed ({p.args})")
        out.append(json.loads(stdout.strip().splitlines()[-1]))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=1000, help="trained env steps per measurement")
    parser.add_argument("--warmup", type=int, default=1000, help="random steps before training")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--packs", default="1,2,5,10")
    parser.add_argument("--threads-rows", action="store_true", help="add the 2-thread / OMP wait-policy rows")
    parser.add_argument("--worker", nargs=7, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        kind, members, threads, steps, warmup, precision, arm = args.worker
        print(json.dumps(worker(kind, int(members), int(threads), int(steps), int(warmup), precision, arm)))
        return
    packs = [int(n) for n in args.packs.split(",")]
    # (label, kind, members, threads, env, processes side by side, precision)
    big = packs[-1]
    rows = [
        ("reference, 1 thread", "reference", 1, 1, {}, 1, "fp32"),
        ("reference, torch default threads", "reference", 1, 0, {}, 1, "fp32"),
        *[(f"asymq E={n}, {p}, 1 thread", "asymq", n, 1, {}, 1, p) for n in packs for p in ("fp32", "bf16")],
        *(
            [
                (
                    f"asymq E={n}, 2 threads (OMP {policy.lower()})",
                    "asymq",
                    n,
                    2,
                    {"OMP_WAIT_POLICY": policy},
                    1,
                    "fp32",
                )
                for n in sorted({1, big})
                for policy in ("ACTIVE", "PASSIVE")
            ]
            if args.threads_rows
            else []
        ),
        *(
            [
                (f"asymq 2 x E={big // 2}, fp32, side by side", "asymq", big // 2, 1, {}, 2, "fp32"),
                (f"asymq 2 x E={big}, bf16, side by side", "asymq", big, 1, {}, 2, "bf16"),
            ]
            if big >= 2
            else []
        ),
        ("reference 2 side by side, 1 thread each", "reference", 1, 1, {}, 2, "fp32"),
    ]
    results: dict[str, list[tuple[float, float]]] = {r[0]: [] for r in rows}
    for rnd in range(args.rounds):
        for label, kind, members, threads, env, procs, precision in rows:
            done = collect(
                [spawn(kind, members, threads, args.steps, args.warmup, env, precision) for _ in range(procs)]
            )
            results[label].append((sum(d["sps"] for d in done), max(d["peak_rss_mb"] for d in done)))
            print(f"  round {rnd + 1}: {label}: {results[label][-1][0]:.0f} steps/s", file=sys.stderr, flush=True)
    ref = statistics.median(s for s, _ in results["reference, 1 thread"])
    ref_default = statistics.median(s for s, _ in results["reference, torch default threads"])
    ref_pair = statistics.median(s for s, _ in results["reference 2 side by side, 1 thread each"])
    print(
        f"DDPG+SMSE, Hopper-v4, {args.warmup} random steps then {args.steps} trained, CPU ({os.cpu_count()} cores), "
        f"median of {args.rounds} interleaved rounds"
    )
    print(
        f"| {'configuration':52s} | {'env steps/s':>11s} | {'vs ref 1 thr':>12s} | {'vs ref default':>14s} | "
        f"{'peak RSS MB':>11s} |"
    )
    print(f"|{'-' * 54}|{'-' * 13}|{'-' * 14}|{'-' * 16}|{'-' * 13}|")
    for label, *_ in rows:
        sps = statistics.median(s for s, _ in results[label])
        rss = max(m for _, m in results[label])
        print(f"| {label:52s} | {sps:11.0f} | {sps / ref:11.2f}x | {sps / ref_default:13.2f}x | {rss:11.0f} |")
    print(
        f"(2 side-by-side rows: aggregate of both processes; peak RSS per process. The reference's own "
        f"machine aggregate, 2 processes: {ref_pair:.0f} steps/s.)"
    )


if __name__ == "__main__":
    main()
