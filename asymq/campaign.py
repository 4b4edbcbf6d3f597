"""The results campaign: long preset sweeps that outlive any one machine session.

    python -m asymq.campaign stage1 [stage1b ...] [overrides ...]      (scripts/campaign.sh)
    python -m asymq.campaign stage1 --status                          (where each run stands, how fast it goes)

Each stage is a preset of ``conf/campaign/`` (``python -m asymq campaign=<stage>``). Its run directories live at
one fixed path outside the work tree, ``$ASYMQ_CAMPAIGN_DIR/<stage>`` (default
``~/.cache/asymq/campaign``), and checkpoint every 50k steps. Relaunching the same command
resumes every unfinished run from its checkpoint and skips the finished ones; the runner first
says which runs will resume, which start over (no checkpoint: a fresh machine, or a run killed
before its first checkpoint) and which are done.

A finished run's small files — the resolved config (``.hydra/``), train.csv, eval.csv, bias.csv
and summary.json — are copied into ``results/<stage>/<run>/``, to be committed; checkpoints and
models stay in the campaign dir. On a fresh machine the committed copies are put back into the
campaign dir first, so a finished run is never trained twice. Where the unfinished runs stand when
the runner stops (or after ``--collect-only``) goes to ``results/<stage>/standing.md``, for the page.

Overrides of the stage's own keys select runs from its plan (``seed=4,5``, ``algo=td3``) and never
change one; a value no planned run has is refused (docs/campaign.md#pieces-that-fit-the-machine).
"""

from __future__ import annotations

import argparse
import csv
import os
import shlex
import shutil
import signal
import statistics
import subprocess
import sys
from collections import deque
from datetime import datetime, timezone
from pathlib import Path

from asymq import checkpoint
from asymq.config import ConfigError
from asymq.recorder import DamagedFile, read_summary
from asymq.rundir import finished_run

CONF = Path(__file__).parent / "conf" / "campaign"
STANDING = "standing.md"  # results/<stage>/standing.md: where the unfinished runs stood at the last stop
SMALL_FILES = ("train.csv", "eval.csv", "bias.csv", "summary.json", ".hydra/config.yaml", ".hydra/overrides.yaml")


def campaign_dir() -> Path:
    return Path(os.environ.get("ASYMQ_CAMPAIGN_DIR", Path.home() / ".cache" / "asymq" / "campaign"))


def stages() -> list[str]:
    return sorted(p.stem for p in CONF.glob("*.yaml") if not p.stem.startswith("_"))


def planned(stage: str) -> list[list[str]]:
    """A stage's jobs as its sweep expands them, each a list of ``key=value`` overrides (the run
    dirs' names)."""
    from omegaconf import OmegaConf

    from hydra_plugins.asymq_plugins.union_sweeper import expand

    sweeper = OmegaConf.load(CONF / f"{stage}.yaml").hydra.sweeper
    return expand(dict(sweeper.params), list(sweeper.get("grids") or []), [])


def stage_jobs(names: list[str] | None = None) -> dict[str, list[dict[str, str]]]:
    """Each campaign stage's jobs (all stages but ``tiny`` unless ``names``), as {key: value}
    overrides in ``planned``'s order; every job names its precision (the sweep's, else the preset's,
    else its base's)."""
    return {stage: as_dicts(stage, planned(stage)) for stage in names or [s for s in stages() if s != "tiny"]}


def as_dicts(stage: str, jobs: list[list[str]]) -> list[dict[str, str]]:
    """``planned`` jobs as {key: value}, each naming its precision (see ``stage_jobs``)."""
    from asymq.config import option_value

    precision = str(option_value("campaign", stage, "precision") or "fp32")
    return [{"precision": precision, **dict(o.split("=", 1) for o in job)} for job in jobs]


def select(stage: str, overrides: list[str]) -> tuple[list[list[str]], list[str]]:
    """The stage's planned jobs that the command line picks, and the rest of the command line.

    A value given for one of the stage's own keys (``seed=4,5``, ``algo=td3``, ``loss.T=3``) selects
    the planned runs that have it; it never changes a run, as a plain Hydra override would (in
    stage 3, ``algo=td3`` would also turn SAC-S's grid, with its T = 5, into a TD3 run that is not in
    the plan). Other overrides (``hydra.launcher.max_members=1``) pass on unchanged. Raises
    ValueError, naming the values the stage has, when no planned run matches."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import OverrideType

    raw = planned(stage)
    jobs = as_dicts(stage, raw)
    keys = {k for job in jobs for k in job}
    wanted, rest = {}, []
    for text, o in zip(overrides, OverridesParser.create().parse_overrides(list(overrides))):
        if o.key_or_group in keys and o.type is OverrideType.CHANGE:
            wanted[o.key_or_group] = (
                set(o.sweep_string_iterator()) if o.is_sweep_override() else {o.get_value_element_as_str()}
            )
        else:
            rest.append(text)
    chosen = [r for r, job in zip(raw, jobs) if all(job.get(k) in values for k, values in wanted.items())]
    if not chosen:
        has = "; ".join(f"{k} in {{{', '.join(sorted({job[k] for job in jobs if k in job}))}}}" for k in wanted)
        given_ = " ".join(f"{k}={','.join(sorted(v))}" for k, v in wanted.items())
        raise ValueError(
            f"campaign {stage} has no run with {given_} (its runs have {has}); give values "
            f"from its plan to select runs, or write a new preset in conf/campaign/ for "
            "another experiment."
        )
    return chosen, rest


def as_grids(jobs: list[list[str]]) -> str:
    """A ``hydra.sweeper.grids`` override that makes the union sweep run exactly ``jobs`` (values
    quoted, so each comes back as written)."""

    def quote(value: str) -> str:
        return "'" + value.replace("\\", "\\\\").replace("'", "\\'") + "'"

    grids = ("{" + ",".join(f"{k}:{quote(v)}" for k, v in (o.split("=", 1) for o in job)) + "}" for job in jobs)
    return "hydra.sweeper.grids=[" + ",".join(grids) + "]"


def run_dirs(stage_dir: Path) -> list[Path]:
    """The run directories of a stage (each holds .hydra/config.yaml), sorted."""
    return sorted(p.parent.parent for p in stage_dir.glob("*/.hydra/config.yaml")) if stage_dir.is_dir() else []


def finished(run_dir: Path) -> bool:
    try:
        return finished_run(run_dir) is not None
    except ConfigError:  # a damaged summary.json: not finished; its training refuses it in one sentence
        return False


def summary_of(run_dir: Path) -> dict:
    """A run dir's summary.json, {} where it has none or it is damaged (for reading where runs stand)."""
    try:
        return read_summary(run_dir) or {}
    except DamagedFile:
        return {}


def copy_small_files(src: Path, dst: Path) -> None:
    for name in SMALL_FILES:
        if (src / name).exists():
            (dst / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src / name, dst / name)


def restore(stage_dir: Path, results: Path) -> list[str]:
    """Put committed finished runs back into a campaign dir that lacks them (a fresh machine)."""
    restored = []
    for saved in run_dirs(results):
        target = stage_dir / saved.name
        if finished(saved) and not target.exists():
            copy_small_files(saved, target)
            restored.append(saved.name)
    return restored


def collect(stage_dir: Path, results: Path) -> list[str]:
    """Copy every finished run's small files into ``results`` (new or changed ones only)."""
    copied = []
    for run_dir in run_dirs(stage_dir):
        dst = results / run_dir.name
        if finished(run_dir) and summary_of(dst) != summary_of(run_dir):
            copy_small_files(run_dir, dst)
            copied.append(run_dir.name)
    return copied


def describe(stage: str, stage_dir: Path) -> str:
    """Where a stage stands before its launch: done, resuming (from which steps), starting over."""
    dirs = run_dirs(stage_dir)
    if not dirs:
        return (
            f"campaign {stage}: no run dirs at {stage_dir} (a fresh machine or a first launch): "
            "every run starts at step 0"
        )
    done = [d for d in dirs if finished(d)]
    resume = {d: summary_of(d).get("checkpoint_step") for d in dirs if d not in done and checkpoint.exists(d)}
    over = [d for d in dirs if d not in done and d not in resume]
    parts = [f"{len(done)} finished (skipped)"]
    if resume:
        parts.append(
            f"{len(resume)} resume from their checkpoints (steps "
            f"{', '.join(str(s) for s in sorted(set(resume.values()), key=str))})"
        )
    if over:
        parts.append(f"{len(over)} start over at step 0 (no checkpoint)")
    return f"campaign {stage} at {stage_dir}: " + "; ".join(parts) + "; runs without a dir start at step 0"


def _where(run_dir: Path) -> tuple[str, int, int, int | None, float | None]:
    """A run's status, steps done, total steps, the checkpoint a relaunch resumes from, last evaluation."""
    s = summary_of(run_dir)
    return (
        s.get("status", "no summary"),
        s.get("step") or 0,
        s.get("total_steps") or 0,
        s.get("checkpoint_step") if checkpoint.exists(run_dir) else None,
        s.get("final_eval_return"),
    )


PACE_ROWS = 20  # train.csv rows (1,000 steps each by default) that --status's recent speed is read from


def pace(run_dir: Path, steps_left: int) -> tuple[float, float] | None:
    """A run's recent env steps/s (the median of train.csv's ``sps`` over its last ``PACE_ROWS``
    trained rows) and the hours its ``steps_left`` take at that speed; None before it has trained.
    Rows of the random warm-up (no update yet, so ``critic_loss`` is nan) run some 20× faster than
    training and would promise a run in warm-up an end within minutes, so they do not count."""
    path = run_dir / "train.csv"
    if not path.exists():
        return None
    with path.open() as f:
        rows = deque((r for r in csv.DictReader(f) if r.get("critic_loss") != "nan"), maxlen=PACE_ROWS)
    sps = [float(r["sps"]) for r in rows if r.get("sps") not in (None, "", "nan")]
    speed = statistics.median(sps) if sps else 0.0
    return (speed, steps_left / speed / 3600) if speed > 0 else None


def _age(run_dir: Path) -> str:
    """How long ago summary.json was written, for a run whose summary says "running": a run killed
    without a signal it can catch (SIGKILL, the machine's end) keeps that status, so its age tells a
    live run (written at every evaluation: a minute or two) from a dead one."""
    minutes = (datetime.now().timestamp() - (run_dir / "summary.json").stat().st_mtime) / 60
    return f"{minutes:.0f} min" if minutes < 120 else f"{minutes / 60:.1f} h"


def standing(stage: str, stage_dir: Path) -> str:
    """Where each run of a stage stands: status, steps, the checkpoint a relaunch resumes from, the
    last evaluation return (from summary.json, written at every evaluation and checkpoint) and, for
    an unfinished run, its recent speed and the hours left at that speed (a pack's speed changes
    when the launcher re-splits it, so this is a guide, not a promise)."""
    dirs = run_dirs(stage_dir)
    lines = [
        f"campaign {stage} at {stage_dir}: "
        + (f"{sum(finished(d) for d in dirs)}/{len(dirs)} runs finished" if dirs else "no run dirs (not started here)")
        + (f"; the stage plans {len(planned(stage))} runs" if (CONF / f"{stage}.yaml").exists() else "")
    ]
    for d in dirs:
        status, step, total, ckpt, last = _where(d)
        if status == "running":
            status = f"running (summary written {_age(d)} ago)"
        lines.append(
            f"  {d.name}: {status}, {step:,}/{total:,} steps"
            + (f", checkpoint {ckpt:,}" if ckpt else "")
            + ("" if last is None else f", last evaluation {last:.1f}")
            + (
                ""
                if status == "finished" or not (p := pace(d, total - step))
                else f"; {p[0]:.0f} steps/s over its last {PACE_ROWS} trained rows, about "
                f"{p[1]:.1f} h left at that speed"
            )
        )
    return "\n".join(lines)


def write_standing(stage_dir: Path, results: Path) -> Path | None:
    """``results/<stage>/standing.md``: where the unfinished runs stood when the campaign stopped (the
    results page shows it under the stage), so the next machine's user knows what a relaunch resumes.
    Removed once every run dir is finished; nothing is written for a stage without run dirs here."""
    path = results / STANDING
    dirs = run_dirs(stage_dir)
    open_ = [d for d in dirs if not finished(d)]
    if not open_:
        if dirs:
            path.unlink(missing_ok=True)
        return None
    rows = []
    for d in open_:
        status, step, total, ckpt, last = _where(d)
        p = pace(d, total - step)
        rows.append(
            f"| {d.name} | {status} | {step:,} / {total:,} | "
            + (f"{ckpt:,}" if ckpt else "none: starts over")
            + " | "
            + ("–" if last is None else f"{last:.1f}")
            + " | "
            + ("–" if not p else f"{p[0]:.0f} ({p[1]:.1f} h left)")
            + " |"
        )
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    results.mkdir(parents=True, exist_ok=True)
    path.write_text(
        f"Where the unfinished runs stood at {when}, when the campaign runner stopped or collected "
        f"({len(dirs) - len(open_)} of the {len(dirs)} runs started so far finished). A relaunch on the same machine "
        "resumes each from its checkpoint; on a fresh one they start over.\n\n"
        f"| run | status | steps | checkpoint | last evaluation | steps/s, last {PACE_ROWS} trained rows |\n"
        "|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n"
    )
    return path


def given(overrides: list[str], key: str) -> str | None:
    """The value the command line gives ``key`` (the last one wins, as in Hydra); None if none."""
    values = [value for k, _, value in (o.lstrip("+").partition("=") for o in overrides) if k == key]
    return values[-1] if values else None


RESUME_ENV = "ASYMQ_RESUME_COMMAND"  # read by rundir.resume_command: what a stopped run says resumes it


def resume_line(args: list[str], results: Path) -> str:
    """The command that resumes this campaign, runnable from any directory: the runner's own (a
    sweep's own resume command would train without copying finished runs into results/), from the
    directory it ran in and with its PYTHONPATH, so that it trains the same checkout."""
    path = os.environ.get("PYTHONPATH")
    return (
        f"cd {shlex.quote(os.getcwd())} && "
        + (f"PYTHONPATH={shlex.quote(path)} " if path else "")
        + shlex.join(["python", "-m", "asymq.campaign", *args, "--results", str(results.resolve())])
    )


STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGUSR2)  # trainer.StopSignals' (not imported: it loads the envs)


def sweep(stage: str, overrides: list[str], env: dict) -> int:
    """Train the stage (``python -m asymq campaign=<stage>``) and return its exit status. A stop signal
    sent to the runner, alone or with its whole process group (Ctrl-C, ``kill -- -PGID``), is handed to
    the sweep, whose packs checkpoint and stop, and the runner lives on to collect and write
    standing.md. The sweep may so get the signal twice; that is harmless, since it only sets a flag."""
    proc = subprocess.Popen([sys.executable, "-m", "asymq", f"campaign={stage}", *overrides], env=env)

    def forward(signum: int, frame: object) -> None:
        if proc.poll() is None:
            proc.send_signal(signum)

    previous = {s: signal.signal(s, forward) for s in STOP_SIGNALS}
    try:
        return proc.wait()
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m asymq.campaign", description=__doc__.split("\n\n")[0])
    parser.add_argument("args", nargs="+", help="stages (" + ", ".join(stages()) + "), then Hydra overrides (k=v)")
    parser.add_argument(
        "--results", type=Path, default=Path("results"), help="where finished runs' small files go (default: ./results)"
    )
    parser.add_argument("--collect-only", action="store_true", help="copy finished runs into --results, train nothing")
    parser.add_argument("--status", action="store_true", help="say where each run stands, train nothing")
    ns = parser.parse_args(argv)
    names = [a for a in ns.args if "=" not in a]
    overrides = [a for a in ns.args if "=" in a]
    unknown = [s for s in names if s not in stages()]
    if unknown or not names:
        print(
            f"error: unknown campaign stage {', '.join(unknown) or '(none given)'}; choose from "
            f"{', '.join(stages())} (conf/campaign/<stage>.yaml).",
            file=sys.stderr,
        )
        return 2
    if ns.status:
        print("\n".join(standing(stage, campaign_dir() / stage) for stage in names))
        return 0
    picks = {}
    for stage in [] if ns.collect_only else names:
        try:
            picks[stage] = select(stage, overrides)
        except ValueError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    env = {**os.environ, "ASYMQ_CAMPAIGN_DIR": str(campaign_dir()), RESUME_ENV: resume_line(ns.args, ns.results)}
    status = 0
    for stage in names:
        stage_dir, results = campaign_dir() / stage, ns.results / stage
        restored = restore(stage_dir, results)
        if restored:
            print(f"campaign {stage}: restored {len(restored)} finished runs from {results}", flush=True)
        if not ns.collect_only:
            print(describe(stage, stage_dir), flush=True)
            jobs, rest = picks[stage]  # rest == overrides: nothing selected, the whole plan runs
            status = sweep(stage, overrides if rest == overrides else [as_grids(jobs), *rest], env)
        copied = collect(stage_dir, results)
        write_standing(stage_dir, results)
        done = sum(finished(d) for d in run_dirs(stage_dir))
        print(
            f"campaign {stage}: {done}/{len(run_dirs(stage_dir))} run dirs finished; copied {len(copied)} "
            f"into {results}" + (f" (sweep exit status {status})" if status else ""),
            flush=True,
        )
        if status:
            break
    return status


if __name__ == "__main__":
    sys.exit(main())
