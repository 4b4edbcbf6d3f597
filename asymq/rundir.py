"""Run directories: what one already holds (a finished run, a failed one, a checkpoint to
resume, a run of other settings), the lock a training process holds on it, and the files that
record how it was started (.hydra/, the resume command). No torch: the campaign runner and the
launchers import it at the top.

A finished run is never trained again: a lone run refuses (FinishedRun, exit 2); a sweep, a pack
or a campaign skips it with ``FinishedRun.skipping``. A run that failed says so with RunFailed.
"""

from __future__ import annotations

import fcntl
import logging
import os
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from omegaconf import DictConfig, OmegaConf

from asymq import checkpoint
from asymq.config import ConfigError, keys_where
from asymq.recorder import DamagedFile, read_summary

log = logging.getLogger("asymq")


@dataclass
class Member:
    """One job of a population: its config and the run dir it trains into, and, from the CLI and
    the launchers only, its command-line overrides (the W&B group, the resume command) and the
    hydra node saved as its .hydra/hydra.yaml."""

    cfg: DictConfig
    run_dir: Path
    overrides: list[str] | None = None
    hydra: DictConfig | None = None

    def __post_init__(self) -> None:
        self.run_dir = Path(self.run_dir)


def population(cfgs: list[DictConfig], run_dirs: list) -> list[Member]:
    """Members from Python: config i trains into ``run_dirs[i]``, with no command line."""
    return [Member(cfg, d) for cfg, d in zip(cfgs, run_dirs, strict=True)]


class FinishedRun(ConfigError):
    """The run directory already holds a finished run."""

    def __init__(self, run_dir: Path, final_return: float | None) -> None:
        super().__init__(
            f"{run_dir} already holds a finished run; choose another hydra.run.dir "
            f"(or delete that directory to redo it)."
        )
        self.run_dir, self.final_return = run_dir, final_return
        self.skipping = f"skipping {run_dir}: it already holds a finished run"

    def __reduce__(self):  # pickled (the packed launcher's processes) with its own arguments
        return type(self), (self.run_dir, self.final_return)


class RunFailed(RuntimeError):
    """A run that failed while training (its summary.json says how)."""

    def __init__(self, run_dir: Path) -> None:
        super().__init__(f"run failed; see {Path(run_dir) / 'summary.json'}")
        self.run_dir = run_dir

    def __reduce__(self):
        return type(self), (self.run_dir,)


def finished_run(run_dir: Path) -> FinishedRun | None:
    """The FinishedRun that ``run_dir`` holds, or None."""
    try:
        summary = read_summary(Path(run_dir))
    except DamagedFile as err:
        raise ConfigError(str(err)) from None
    if summary and summary.get("status") == "finished":
        return FinishedRun(Path(run_dir), summary.get("final_eval_return"))
    return None


def shape_key(cfg: DictConfig) -> dict:
    """What members of one population must share: everything but the seed and the loss (any loss
    and any loss parameters mix in one population)."""
    c = OmegaConf.to_container(cfg, resolve=True)
    c.pop("seed")
    c.pop("loss")
    return c


def config_diff(a: dict, b: dict, prefix: str = "") -> list[str]:
    keys = []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k), b.get(k)
        if isinstance(va, dict) and isinstance(vb, dict):
            keys += config_diff(va, vb, f"{prefix}{k}.")
        elif va != vb:
            keys.append(prefix + k)
    return keys


CSV_FILES = ("train.csv", "eval.csv", "bias.csv")


def holds_nothing(run_dir: Path) -> bool:
    """No checkpoint and no logged row (a CSV holds at most its header): a start that failed
    before it trained anything."""
    return not checkpoint.exists(run_dir) and not any(
        len((run_dir / n).read_text().splitlines()) > 1 for n in CSV_FILES if (run_dir / n).exists()
    )


def check_run_dir(cfg: DictConfig, run_dir: Path) -> bool:
    """True when ``run_dir`` holds a checkpoint to resume. Refuses a finished run and a directory
    whose run has other settings, so nothing already written is overwritten; a directory with the
    same settings and no checkpoint (killed before its first one) starts over."""
    done = finished_run(run_dir)
    if done:
        raise done
    saved = run_dir / ".hydra" / "config.yaml"
    if saved.exists():
        try:
            old = OmegaConf.to_container(OmegaConf.load(saved), resolve=True)
            if not isinstance(old, dict):
                raise ValueError("not a mapping of settings")
        except Exception as err:  # noqa: BLE001 - yaml's and OmegaConf's errors have many types
            raise ConfigError(
                f"{saved} is damaged ({(str(err).splitlines() or [type(err).__name__])[0]}); it records the "
                "settings a resume must match: restore it from a copy, or choose another "
                "hydra.run.dir."
            ) from None
        new = OmegaConf.to_container(cfg, resolve=True)
        for key in keys_where("resume"):
            old.pop(key, None), new.pop(key, None)
        diff = config_diff(old, new)
        if diff and holds_nothing(run_dir):
            log.warning(
                "%s held a start with other settings (%s) that logged nothing; starting over there with "
                "the new settings",
                run_dir,
                ", ".join(diff),
            )
            for name in (
                ".hydra/config.yaml",
                ".hydra/overrides.yaml",
                ".hydra/hydra.yaml",
                *CSV_FILES,
                "summary.json",
            ):
                (run_dir / name).unlink(missing_ok=True)
            return False
        if diff:
            raise ConfigError(
                f"{run_dir} holds a run with other settings ({', '.join(diff)}); resume it "
                f"with the same overrides or choose another hydra.run.dir."
            )
    return saved.exists() and checkpoint.exists(run_dir)


def lock_run_dir(run_dir: Path) -> TextIO:
    """Hold an exclusive lock on ``run_dir`` while training (released when the process dies)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / ".lock"
    while True:
        handle = open(path, "a")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            raise ConfigError(
                f"another process is training in {run_dir}; wait for it or choose another hydra.run.dir."
            ) from None
        try:  # the holder we waited on may have removed the file: lock the one now at the path
            if os.stat(path).st_ino == os.fstat(handle.fileno()).st_ino:
                return handle
        except FileNotFoundError:
            pass
        handle.close()


def unlock_run_dir(handle: TextIO) -> None:
    """Release a run dir's lock and remove its file (nothing is left behind)."""
    Path(handle.name).unlink(missing_ok=True)
    handle.close()


def training_now(run_dir: Path) -> bool:
    """Whether a process holds the run dir's training lock (lock_run_dir)."""
    path = Path(run_dir) / ".lock"
    if not path.exists():
        return False
    with open(path, "a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(handle, fcntl.LOCK_UN)
    return False


def save_hydra_files(member: Member) -> None:
    """The member's composed config (resolved), as Hydra would write it; left alone when present."""
    hydra_dir = member.run_dir / ".hydra"
    hydra_dir.mkdir(parents=True, exist_ok=True)
    if not (hydra_dir / "config.yaml").exists():
        OmegaConf.save(member.cfg, hydra_dir / "config.yaml", resolve=True)
        if member.overrides is not None:
            OmegaConf.save(OmegaConf.create(list(member.overrides)), hydra_dir / "overrides.yaml")
        if member.hydra is not None:
            OmegaConf.save(OmegaConf.create({"hydra": member.hydra}), hydra_dir / "hydra.yaml")


def resume_command(members: list[Member]) -> str:
    """The exact command that resumes ``members``: the command line that started them (or, from
    Python, their overrides), pinned to their directory — ``hydra.run.dir`` for a lone run,
    ``hydra.sweep.dir`` for a sweep's jobs (relaunching the sweep resumes the unfinished ones). A
    campaign's runs name the campaign runner's command instead ($ASYMQ_RESUME_COMMAND, set by
    asymq.campaign)."""
    campaign = os.environ.get("ASYMQ_RESUME_COMMAND")
    if campaign:
        return campaign
    first = members[0]
    sweep = first.hydra is not None and str(OmegaConf.select(first.hydra, "mode")) in ("MULTIRUN", "RunMode.MULTIRUN")
    from_cli = Path(sys.argv[0]).parts[-2:] == ("asymq", "__main__.py")
    args = sys.argv[1:] if from_cli else (["--multirun"] if sweep else []) + list(first.overrides or [])
    args = [a for a in args if not a.lstrip("+~").startswith(("hydra.run.dir=", "hydra.sweep.dir="))]
    pin = (
        f"hydra.sweep.dir={os.path.abspath(str(first.hydra.sweep.dir))}"
        if sweep
        else f"hydra.run.dir={first.run_dir.resolve()}"
    )
    return shlex.join(["python", "-m", "asymq", *args, pin])
