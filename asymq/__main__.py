"""``python -m asymq k=v ...``: Hydra composes conf/ into one run config and trains it."""

from __future__ import annotations

import logging
import os
import shutil
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

from asymq.config import options
from asymq.overrides import groups, problem

log = logging.getLogger("asymq")


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def main(cfg: DictConfig) -> float | None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from asymq.checkpoint import NoSpace
    from asymq.config import ConfigError
    from asymq.rundir import FinishedRun, Member, RunFailed
    from asymq.train import train

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    try:
        [result] = train([Member(cfg, run_dir, list(hc.overrides.task), hc)])
    except NoSpace as full:  # its summary.json says failed, with the same sentence
        print(
            f"error: {full.sentence}; free space and rerun the same command: it resumes from the last checkpoint.",
            file=sys.stderr,
        )
        sys.exit(1)
    except FinishedRun as done:
        if hc.mode == RunMode.RUN:
            print(f"error: {done}", file=sys.stderr)
            sys.exit(2)
        log.info("%s", done.skipping)  # a relaunched sweep
        return done.final_return
    except ConfigError as err:
        if hc.mode == RunMode.MULTIRUN:
            raise
        leave_nothing(run_dir)
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    if result is None:
        failed = RunFailed(run_dir)
        if hc.mode == RunMode.MULTIRUN:
            raise failed
        log.error("%s", failed)
        sys.exit(1)
    log.info("finished: final evaluation return %.2f (%s)", result, run_dir)
    return result


def leave_nothing(run_dir: Path) -> None:
    """After a refused command: remove the run dir Hydra made for it (and its empty parents, up to
    the current directory) when it holds nothing but Hydra's log and asymq's .hydra/ — no CSV, no
    summary, no checkpoint, so nothing trained there is lost."""
    if not run_dir.is_dir() or any(p.name not in ("__main__.log", ".hydra") for p in run_dir.iterdir()):
        return
    shutil.rmtree(run_dir, ignore_errors=True)
    cwd = Path.cwd().resolve()
    for parent in run_dir.resolve().parents:
        if parent == cwd or cwd not in parent.parents:
            break
        try:
            parent.rmdir()  # only while empty
        except OSError:
            break


def print_choices() -> None:
    """``--help``'s first part (Hydra's template in config.yaml prints the config after it)."""
    print("python -m asymq [GROUP=CHOICE ...] [KEY=VALUE ...]    (--multirun: a sweep; README.md, docs/reference.md)\n")
    print("== Choices (GROUP=CHOICE) ==")
    for group in groups():
        if group != "paper":  # chosen by algo, loss and env, not on the command line
            print(f"{group}: {', '.join(options(group))}")
    print("(paper: the paper's settings for the chosen algo, loss and env, conf/paper/, picked by itself)\n")


if __name__ == "__main__":
    # Each run owns its W&B service. One inherited through WANDB_SERVICE (from a parent process that
    # used wandb) outlives a killed run and keeps its run id "in use", so the resume could not rejoin it.
    os.environ.pop("WANDB_SERVICE", None)
    if "--help" in sys.argv[1:] or "-h" in sys.argv[1:]:
        print_choices()
    sentence = problem(sys.argv[1:])
    if sentence:
        print(f"error: {sentence}", file=sys.stderr)
        sys.exit(2)
    try:
        main()
    except KeyboardInterrupt:  # Ctrl-C before the training loop (it checkpoints and exits by itself)
        print("interrupted before training started; nothing to resume yet", file=sys.stderr)
        sys.exit(130)
