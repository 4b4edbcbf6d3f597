"""``python -m asymq.report <sweep or run dirs...> [--out DIR] [--page PAGE]``: run directories →
the paper's tables (Markdown + LaTeX) and figures (PNG), with ``report.md`` listing everything
written, every figure skipped and why, and every run left out of the numbers and why; ``--page``
also writes the results page of a campaign's results/ folder (asymq/report/results.py)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from asymq.report import figures, tables
from asymq.report.runs import ReportInputError, Runs, load


def write_tables(runs: Runs, out: Path, reps: int, seed: int) -> tuple[list[tables.Table], list[str]]:
    stats = tables.final_stats(runs)
    made = {
        "Table 1": tables.table1(stats),
        "Table 2": tables.table2(stats),
        "Tables 3–4": tables.table34(stats),
        "Table 5": tables.table5(runs),
        "IQM": tables.iqm_table(tables.iqm_stats(runs, reps, seed), reps),
        "runs not included": tables.excluded_table(runs),
    }
    why = {
        "Table 1": "no finished continuous-control run",
        "Table 2": "no method ran more than one T in an env",
        "Tables 3–4": "no finished MinAtar/Atari run",
        "Table 5": "no finished run has evaluations",
        "IQM": "no finished run",
        "runs not included": "every run finished, was evaluated and is no duplicate",
    }
    for t in made.values():
        if t is not None:
            (out / f"{t.name}.md").write_text(t.markdown())
            (out / f"{t.name}.tex").write_text(t.latex())
    return [t for t in made.values() if t is not None], [
        f"{k}: skipped, {why[k]}" for k, t in made.items() if t is None
    ]


def write_figures(runs: Runs, out: Path, update_time: Path | None) -> tuple[list[Path], list[str]]:
    written, skipped = [], []
    for fig in (
        figures.fig_learning_curves,
        figures.fig_curves_per_algo,
        figures.fig_ebr,
        figures.fig_smse_star_T,
        figures.fig_bias,
        figures.fig_return_vs_T,
        figures.fig_clip,
    ):
        w, s = fig(runs, out)
        written += w
        skipped += s
    if update_time is not None:
        written.append(figures.fig_update_time(pd.read_csv(update_time), out / "fig10_update_time.png"))
    else:
        skipped.append(
            "update time (Fig 10): no --update-time CSV (make one with `python benchmarks/fig10_update_time.py`)"
        )
    return written, skipped


def write_report(
    paths: list[Path], out: Path, reps: int = 2000, seed: int = 0, update_time: Path | None = None
) -> Path:
    """Read the run directories under ``paths`` and write everything into ``out``; returns report.md."""
    runs = load(paths)
    warning = " ".join(w for w in (runs.damage_warning(), runs.duplicate_warning()) if w)
    if warning:
        print(warning, file=sys.stderr)
    if update_time is not None and not update_time.exists():
        raise ReportInputError(f"{update_time} does not exist; make it with `python benchmarks/fig10_update_time.py`.")
    out.mkdir(parents=True, exist_ok=True)
    made, skipped = write_tables(runs, out, reps, seed)
    figs, fig_skipped = write_figures(runs, out / "figures", update_time)
    n, ok = len(runs.runs), len(runs.ok)
    lines = [
        "# asymq report",
        "",
        f"{n} run directories under {', '.join(map(str, paths))}: {ok} finished and "
        f"evaluated (in the numbers), {n - ok} not included (listed below).",
        "",
        *([f"> {warning}", ""] if warning else []),
        "Final return = the run's last evaluation; ± = sample std over seeds (ddof=1). "
        "IQM is per env over seeds (scores are not normalised, so no across-env aggregate).",
        "",
    ]
    for t in made:
        lines += [t.markdown(), f"Files: `{t.name}.md`, `{t.name}.tex`", ""]
    lines += ["## Figures", ""] + [f"![{p.stem}]({p.relative_to(out)})" for p in figs] + [""]
    lines += ["## Not made", ""] + [f"- {s}" for s in skipped + fig_skipped] + [""]
    (out / "report.md").write_text("\n".join(lines))
    return out / "report.md"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m asymq.report", description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="+", type=Path, help="sweep or run directories (searched recursively)")
    parser.add_argument("--out", type=Path, default=Path("report"), help="output folder (default: ./report)")
    parser.add_argument("--reps", type=int, default=2000, help="bootstrap replicates for the IQM's CI")
    parser.add_argument("--seed", type=int, default=0, help="seed of the bootstrap")
    parser.add_argument(
        "--page",
        type=Path,
        default=None,
        help="also write the results page here (asymq/report/results.py), e.g. docs/results.md",
    )
    parser.add_argument(
        "--update-time", type=Path, default=None, help="CSV from benchmarks/fig10_update_time.py, drawn as Fig 10"
    )
    args = parser.parse_args(argv)
    if args.out.exists() and not args.out.is_dir():
        print(f"error: --out {args.out} is a file; give a folder (it is made if missing).", file=sys.stderr)
        return 2
    if args.reps < 1:
        print(f"error: --reps must be a whole number >= 1 (got {args.reps}); the default is 2000.", file=sys.stderr)
        return 2
    if args.page is not None and args.page.is_dir():
        print(f"error: --page {args.page} is a folder; give the page's file, e.g. docs/results.md.", file=sys.stderr)
        return 2
    if args.page is not None and len(args.paths) != 1:
        print(
            "error: --page takes one results folder (results/, with a folder per stage); pass just that.",
            file=sys.stderr,
        )
        return 2
    try:
        # a campaign that has finished nothing yet still gets its page (the plan, no numbers)
        empty = (
            args.page is not None and args.paths[0].is_dir() and not any(args.paths[0].glob("**/.hydra/config.yaml"))
        )
        report = None if empty else write_report(args.paths, args.out, args.reps, args.seed, args.update_time)
        if args.page is not None:
            from asymq.report.results import write_page

            print(f"wrote {write_page(args.paths[0], args.page, args.out)}")
    except ReportInputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"wrote {report} and the tables and figures beside it" if report else "no finished run yet: no report")
    return 0
