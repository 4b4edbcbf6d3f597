"""Atomic save / resume of everything the training loop needs, one file per member.

Every tensor of an agent's state (parameters, targets, Adam moments, loss state such as SMSE*'s
T, generator states) has the member axis first, so a member's share is ``t[e:e+1]``
(asymq/tree.py); 0-dim tensors (Adam's step) are shared by the whole population. Each member's
run directory gets its own ``checkpoint.pt``; a population is resumed by stacking its members'
files again. torch is imported only to read or write a file.
"""

from __future__ import annotations

import errno
import os
import shutil
import warnings
from pathlib import Path
from typing import Any


FILE = "checkpoint.pt"
PREVIOUS = "checkpoint.prev.pt"  # the one before, kept until the next save: the fallback if FILE is damaged
VERSION = 2  # the layout written (2: the loss state per member, apart from the networks)
VERSIONS = (1, VERSION)  # the layouts read


class NoSpace(OSError):
    """The disk filled while a torch file was written; nothing was replaced and no part is left."""

    def __init__(self, path: Path) -> None:
        super().__init__(errno.ENOSPC, f"no space left on device at {path}", str(path))
        self.sentence = f"no space left on device at {path}"


def _write(path: Path, obj: Any) -> Path:
    """``obj`` into a temporary file beside ``path``, flushed to disk; NoSpace (the temporary file
    removed) where the disk fills. torch's zip writer reports a full disk as a RuntimeError
    ("unexpected pos"), which is told apart by the free space left at that moment."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            import torch  # on use: the run-dir code (asymq/rundir.py) reads paths here without torch

            torch.save(obj, f)
            f.flush()
            os.fsync(f.fileno())
    except (OSError, RuntimeError) as err:
        full = (isinstance(err, OSError) and err.errno == errno.ENOSPC) or shutil.disk_usage(
            tmp.parent
        ).free < FULL_BELOW_BYTES
        tmp.unlink(missing_ok=True)
        if full:
            raise NoSpace(path) from None
        raise
    return tmp


FULL_BELOW_BYTES = 1 << 20  # free space under which a failed write is taken for a full disk


def save(path: Path, state: dict) -> None:
    """Write ``state`` to ``path`` atomically, keeping the file it replaces as ``PREVIOUS`` beside
    it: a crash at any point leaves a complete checkpoint under one of the two names."""
    tmp = _write(path, state)
    if path.exists():
        os.replace(path, path.with_name(PREVIOUS))
    os.replace(tmp, path)


def save_model(path: Path, state: dict) -> None:
    """A finished run's model.pt, written atomically: a full disk leaves no truncated file."""
    os.replace(_write(path, state), path)


def load(path: Path) -> dict:
    import torch

    return torch.load(path, map_location="cpu", weights_only=True)


def try_load(path: Path) -> tuple[Any, str]:
    """What a torch file written by asymq holds and "" — or None and why it cannot be read."""
    with warnings.catch_warnings(record=True) as said:  # a damaged file can make torch warn as well as fail
        warnings.simplefilter("always")
        try:
            state = load(path)
        except Exception as err:  # noqa: BLE001 - torch raises many types for damaged files
            return None, "an empty file" if path.stat().st_size == 0 else f"damaged or cut short: {type(err).__name__}"
    for w in said:  # the file loaded: what torch said about it still reaches the user
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return state, ""


def exists(run_dir: Path) -> bool:
    return (run_dir / FILE).exists() or (run_dir / PREVIOUS).exists()


def remove(run_dir: Path) -> None:
    for name in (FILE, PREVIOUS):
        (run_dir / name).unlink(missing_ok=True)


class Unreadable(ValueError):
    """No checkpoint of a run directory loads; the message names the file and the fix."""


def _read(path: Path) -> tuple[dict | None, str]:
    """A checkpoint and "" — or None and why it cannot be used."""
    if not path.exists():
        return None, "missing"
    state, why = try_load(path)
    if why:
        return None, why
    if not isinstance(state, dict) or "step" not in state:
        return None, "not an asymq checkpoint"
    if state.get("version", 1) not in VERSIONS:
        return None, (
            f"written by another asymq version (layout {state.get('version')}; this one reads "
            f"{', '.join(map(str, VERSIONS))})"
        )
    return state, ""


def load_population(run_dirs: list[Path]) -> tuple[list[dict], list[str]]:
    """The members' checkpoints at one common step, and a warning line per fallback.

    Each member's ``FILE`` is used when it loads; a damaged one falls back to ``PREVIOUS``. All
    members checkpoint together, so when some fell back, the others use their ``PREVIOUS`` too.
    Raises Unreadable, naming the file, when a member has no usable checkpoint."""
    current = [_read(d / FILE) for d in run_dirs]
    states, warnings = [], []
    for d, (state, why) in zip(run_dirs, current):
        if state is None:
            state, why_prev = _read(d / PREVIOUS)
            if state is None:
                raise Unreadable(
                    f"{d / FILE} cannot be read ({why}) and {PREVIOUS} beside it neither ({why_prev}); "
                    f"delete {d} to start that run over, or put back a copy of the file."
                )
            warnings.append(f"{d / FILE} cannot be read ({why}); resuming from {PREVIOUS} (step {state['step']})")
        states.append(state)
    oldest = min(int(s["step"]) for s in states)
    for i, d in enumerate(run_dirs):
        if int(states[i]["step"]) > oldest:  # its mates fell back: join them at their step
            prev, _ = _read(d / PREVIOUS)
            if prev is not None and int(prev["step"]) == oldest:
                states[i] = prev
                warnings.append(f"{d}: resuming from {PREVIOUS} (step {oldest}) with the rest of its population")
    return states, warnings
