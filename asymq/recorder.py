"""Everything a run writes, behind one small API: CSV files, summary.json, W&B (docs/design.md#csv-rows-once).

One Recorder per member. Rows are flushed as written; on resume the CSV files are cut back to
the checkpoint's step first, so a resumed run never duplicates or drops rows.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import platform
import struct
import time
from pathlib import Path
from typing import Any

from asymq.machine import machine

TIMING_COLUMNS = ("sps", "time")  # the only columns allowed to differ between identical runs
TRAIN_COLUMNS = (
    "step",
    "episodes",
    "episode_return",
    "episode_length",
    "critic_loss",
    "actor_loss",
    "q_mean",
    "ebr",
    "T",
    "w_min",
    "w_max",
)
EVAL_COLUMNS = ("step", "return_mean", "return_std", "return_min", "return_max", "length_mean", "time")


def write_json(path: Path, data: dict) -> None:
    """Atomically replace ``path`` with ``data`` as JSON."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=str) + "\n")
    os.replace(tmp, path)


def read_summary(run_dir: Path) -> dict | None:
    """A run dir's summary.json, or None where it has none; DamagedFile, naming it, where it is no
    JSON object (cut short by a full disk, edited by hand)."""
    path = Path(run_dir) / "summary.json"
    if not path.exists():
        return None
    try:
        summary = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise DamagedFile(
            f"{path} is damaged (not JSON: {getattr(err, 'msg', err)}); restore it from a copy, or "
            "move it aside to resume from the checkpoint without its record of earlier segments."
        ) from None
    if not isinstance(summary, dict):
        raise DamagedFile(f"{path} is damaged (not a JSON object); restore it from a copy, or move it aside.")
    return summary


def versions() -> dict[str, str]:
    import gymnasium
    import mujoco
    import numpy
    import torch

    from asymq import __version__

    return {
        "asymq": __version__,
        "python": platform.python_version(),
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "mujoco": mujoco.__version__,
        "numpy": numpy.__version__,
    }


def source_commit() -> str | None:
    """The git commit asymq runs from (``+dirty`` with uncommitted changes); None outside a checkout."""
    import subprocess

    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "")


def wandb_run_id(run_dir: Path) -> str:
    """The W&B run id of a run directory: every segment (and asymq.play) resumes the same run."""
    return hashlib.sha1(str(Path(run_dir).resolve()).encode()).hexdigest()[:16]


def wandb_records(run_dir: Path) -> list:
    """The records W&B wrote for a run directory, oldest segment first: every ``run-*.wandb`` file
    under ``<run_dir>/wandb/`` (offline and online runs both keep one), read as LevelDB-log blocks
    around W&B's protobuf Records. A file cut short (a killed process) yields what it holds."""
    from google.protobuf.message import DecodeError
    from wandb.proto import wandb_internal_pb2 as pb

    records = []
    for path in sorted((run_dir / "wandb").glob("*run-*/run-*.wandb")):
        raw, pos, buf = path.read_bytes(), 7, b""  # 7-byte W&B header
        while pos + 7 <= len(raw):
            if 32768 - pos % 32768 < 7:  # block trailer padding
                pos += 32768 - pos % 32768
                continue
            _, length, kind = struct.unpack("<IHB", raw[pos : pos + 7])
            if length == 0 and kind == 0 or pos + 7 + length > len(raw):
                break
            buf += raw[pos + 7 : pos + 7 + length]
            pos += 7 + length
            if kind in (1, 4):  # FULL or LAST fragment
                record = pb.Record()
                try:
                    record.ParseFromString(buf)
                except DecodeError:
                    break
                records.append(record)
                buf = b""
    return records


def wandb_history(run_dir: Path) -> list[dict[str, Any]]:
    """Every row logged to the run directory's W&B run, over all its segments: {key: value}."""
    rows = []
    for record in wandb_records(run_dir):
        if record.WhichOneof("record_type") == "history":
            rows.append({(i.key or "/".join(i.nested_key)): json.loads(i.value_json) for i in record.history.item})
    return rows


class DamagedFile(ValueError):
    """A run file that cannot be resumed safely; the message names it and the fix."""


class WandbUnreachable(ValueError):
    """wandb.mode=online without a key, or without a W&B server that answers; the message says how to go offline."""


WANDB_INIT_TIMEOUT_S = 20.0  # how long an online run waits for the W&B server before it gives up (wandb's own: 90)
GO_OFFLINE = (
    "train with wandb.mode=offline (no account or network needed) and upload later with "
    "`wandb sync <run_dir>/wandb/offline-run-*`."
)


def wandb_key_problem(mode: str) -> str | None:
    """One sentence when wandb.mode=online has no API key to log in with (WANDB_API_KEY, or the
    ~/.netrc entry `wandb login` writes for the W&B host), checked before anything is built."""
    if mode != "online" or os.environ.get("WANDB_API_KEY"):
        return None
    import netrc
    from urllib.parse import urlparse

    host = urlparse(os.environ.get("WANDB_BASE_URL", "https://api.wandb.ai")).hostname or "api.wandb.ai"
    try:
        entry = netrc.netrc(os.environ.get("NETRC")).authenticators(host)
    except (FileNotFoundError, netrc.NetrcParseError, OSError):
        entry = None
    if entry and entry[2]:
        return None
    return f"wandb.mode=online needs a W&B API key (WANDB_API_KEY, or `wandb login`) and none is set; {GO_OFFLINE}"


class CsvLog:
    """Append-only CSV with a fixed header. On resume it holds exactly the rows up to the resume
    step: restored from the checkpoint's copy when there is one (repairing a damaged file), else
    cut back to that step."""

    def __init__(self, path: Path, columns: tuple[str, ...], resume_step: int, saved: str | None = None) -> None:
        self.path, self.columns = path, columns
        if saved is not None:
            self._restore(saved, resume_step)
        elif path.exists():
            self._cut(resume_step)
        new = not path.exists()
        self.file = open(path, "a", newline="")
        self.writer = csv.DictWriter(self.file, fieldnames=columns, extrasaction="ignore", restval="")
        if new:
            self.writer.writeheader()
            self.file.flush()

    def _restore(self, saved: str, step: int) -> None:
        """Make the file the checkpoint's copy (its rows up to ``step``); a file that does not
        begin with that copy was damaged (cut, truncated, edited) and is repaired, with a warning."""
        current = self.path.read_text() if self.path.exists() else ""
        if not current.startswith(saved):
            rows = max(saved.count("\n") - 1, 0)
            logging.getLogger("asymq").warning(
                "%s was damaged or cut short; restored its %d rows up to step %d from the checkpoint",
                self.path,
                rows,
                step,
            )
        if current != saved:
            tmp = self.path.with_name(self.path.name + ".tmp")
            tmp.write_text(saved)
            os.replace(tmp, self.path)

    def _cut(self, step: int) -> None:
        with open(self.path, newline="") as f:
            rows = list(csv.reader(f))
        if not rows or tuple(rows[0]) != self.columns:
            raise DamagedFile(
                f"{self.path} has other columns than this run writes; move it away or pick another run dir."
            )
        broken = [i for i, r in enumerate(rows[1:], 2) if r and (len(r) != len(self.columns) or not r[0].isdigit())]
        if step and broken:
            raise DamagedFile(
                f"{self.path} is damaged (line {broken[0]} is cut short) and the checkpoint holds no "
                "copy of it; delete the broken lines (the run then resumes without them) or "
                "start the run over in a new dir."
            )
        kept = [rows[0]] + [
            r for r in rows[1:] if r and len(r) == len(self.columns) and r[0].isdigit() and int(r[0]) <= step
        ]
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "w", newline="") as f:
            csv.writer(f).writerows(kept)
        os.replace(tmp, self.path)

    def rows(self) -> list[dict[str, Any]]:
        """The rows written so far, numbers as numbers (empty cells as NaN)."""

        def value(v: str) -> Any:
            try:
                return int(v) if v.lstrip("-").isdigit() else float(v) if v else math.nan
            except ValueError:
                return v

        self.file.flush()
        with open(self.path, newline="") as f:
            return [{k: value(v) for k, v in r.items()} for r in csv.DictReader(f)]

    def column(self, name: str) -> list[float]:
        return [float(r[name]) for r in self.rows()]

    def write(self, row: dict[str, Any]) -> None:
        self.writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
        self.file.flush()

    def copy(self) -> str:
        """The file's rows so far, for the checkpoint."""
        self.file.flush()
        return self.path.read_text()

    def close(self) -> None:
        self.file.close()


class Recorder:
    """The files of one run directory (one member)."""

    def __init__(
        self,
        run_dir: Path,
        info: dict[str, Any],
        extra_columns: tuple[str, ...],
        resume_step: int,
        wandb_cfg: dict[str, Any],
        wandb_group: str,
        config: dict[str, Any],
        more_logs: dict[str, tuple[str, ...]] | None = None,
        saved_files: dict[str, str] | None = None,
    ) -> None:
        """``more_logs``: further CSV logs by W&B prefix and their columns (``{"bias": bias.COLUMNS}``),
        written to ``<prefix>.csv``; ``saved_files``: the checkpoint's copies of the CSVs."""
        self.run_dir, self.info = Path(run_dir), info
        saved = saved_files or {}
        columns = {"train": TRAIN_COLUMNS + extra_columns + TIMING_COLUMNS, "eval": EVAL_COLUMNS, **(more_logs or {})}
        self.logs = {
            prefix: CsvLog(self.run_dir / f"{prefix}.csv", cols, resume_step, saved.get(f"{prefix}.csv"))
            for prefix, cols in columns.items()
        }  # by W&B prefix
        self.train, self.eval = self.logs["train"], self.logs["eval"]
        previous = read_summary(self.run_dir) or {}
        returns = self.eval.column("return_mean")
        self.summary: dict[str, Any] = {
            "status": "running",
            "step": resume_step,
            **info,
            "final_eval_return": returns[-1] if returns else None,
            "best_eval_return": max(returns, default=None),
            "wall_time_s": previous.get("wall_time_s", 0.0) if resume_step else 0.0,
            "resumed_from_step": resume_step or None,
            "error": None,
            "versions": versions(),
            # one entry per start or resume: which code trained from which step, where; a resume also
            # records the furthest step the previous segment's summary reached (previous_step > from_step:
            # those steps were lost with the machine and are trained again; asymq/report/stretches.py)
            "segments": (previous.get("segments", []) if resume_step else [])
            + [
                {
                    "from_step": resume_step,
                    "commit": source_commit(),
                    "machine": machine(),
                    "members": info.get("members"),
                    "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    **({"previous_step": previous.get("step")} if resume_step else {}),
                }
            ],
        }
        if resume_step:
            self.summary["checkpoint_step"] = resume_step  # the checkpoint it resumed from is on disk
        if resume_step and "flops_per_env_step" in previous:
            self.summary["flops_per_env_step"] = previous["flops_per_env_step"]
        self._t0 = time.time()
        self._wall0 = self.summary["wall_time_s"]
        self.wandb = self._start_wandb(wandb_cfg, wandb_group, config, resume_step)
        self._write_summary()

    def _start_wandb(self, cfg: dict[str, Any], group: str, config: dict[str, Any], resume_step: int) -> Any:
        if cfg["mode"] == "disabled":
            return None
        import wandb

        for var in (
            "WANDB_MODE",
            "WANDB_API_KEY",
        ):  # set but empty (an unset shell variable): wandb would refuse its settings
            if os.environ.get(var) == "":
                del os.environ[var]
        logged = (
            {
                (p, row["step"])
                for row in wandb_history(self.run_dir)
                if "step" in row
                for p in self.logs
                if any(k.startswith(p + "/") for k in row)
            }
            if resume_step
            else set()
        )
        info = self.info
        try:
            run = wandb.init(
                project=cfg["project"],
                entity=cfg.get("entity"),
                mode=cfg["mode"],
                dir=str(self.run_dir),
                id=wandb_run_id(self.run_dir),
                resume="allow",
                name=self.run_dir.name,
                group=group,
                job_type=f"{info['algo']}+{info['loss']}",
                tags=[info["env"], info["algo"], info["loss"]],
                config=config,
                reinit="create_new",
                settings=wandb.Settings(console="off", quiet=True, init_timeout=WANDB_INIT_TIMEOUT_S),
            )
        except Exception as err:
            if cfg["mode"] != "online":
                raise
            raise WandbUnreachable(
                f"wandb.mode=online could not start a W&B run within {WANDB_INIT_TIMEOUT_S:.0f} s "
                f"({type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}); {GO_OFFLINE}"
            ) from None
        run.define_metric("step")
        for prefix in (*self.logs, "video"):  # W&B keys: <prefix>/<column>, against "step"
            run.define_metric(f"{prefix}/*", step_metric="step")
        # Rows the CSVs hold that the W&B run lacks (a killed process loses what W&B had not yet
        # written): replay them, so the W&B run ends up with every row of the CSVs.
        for prefix, log in self.logs.items() if resume_step else ():
            for row in log.rows():
                if (prefix, row["step"]) not in logged:
                    self._to_wandb(run, prefix, row)
        return run

    @staticmethod
    def _to_wandb(run: Any, prefix: str, row: dict[str, Any]) -> None:
        run.log({"step": row["step"], **{f"{prefix}/{k}": v for k, v in row.items() if k not in ("step", "method")}})

    def file_copies(self) -> dict[str, str]:
        """The CSV files' contents, carried by the checkpoint to repair them on resume."""
        return {log.path.name: log.copy() for log in self.logs.values()}

    def elapsed(self) -> float:
        """Wall-clock seconds this run has trained, summed over resumes."""
        return self._wall0 + time.time() - self._t0

    def _write_summary(self) -> None:
        self.summary["wall_time_s"] = self.elapsed()
        write_json(self.run_dir / "summary.json", self.summary)

    def log(self, prefix: str, row: dict[str, Any]) -> None:
        """A row of the CSV log ``prefix`` (train, eval or one of ``more_logs``), and of the W&B run."""
        self.logs[prefix].write(row)
        if self.wandb is not None:
            self._to_wandb(self.wandb, prefix, row)

    def log_train(self, row: dict[str, Any]) -> None:
        self.log("train", row)
        self.summary["step"] = row["step"]

    def log_eval(self, row: dict[str, Any]) -> None:
        self.log("eval", row)
        ret = row["return_mean"]
        best = self.summary["best_eval_return"]
        self.summary.update(
            step=row["step"], final_eval_return=ret, best_eval_return=ret if best is None or ret > best else best
        )
        self._write_summary()

    def log_video(self, path: Path, step: int) -> None:
        """An evaluation episode's mp4 into the W&B run (``video/eval``), when there is one."""
        if self.wandb is not None:
            import wandb

            self.wandb.log({"step": step, "video/eval": wandb.Video(str(path), format="mp4")})

    def checkpointed(self, step: int) -> None:
        # a checkpoint between logged rows (SIGTERM's) is the furthest the run has got
        self.summary.update(checkpoint_step=step, step=max(step, self.summary["step"] or 0))
        self._write_summary()

    def finish(self, status: str, error: str | None = None) -> None:
        self.summary.update(status=status, error=error)
        self._write_summary()
        for log in self.logs.values():
            log.close()
        if self.wandb is not None:
            final = self.summary["final_eval_return"]
            if final is not None and math.isfinite(final):
                self.wandb.summary["final_eval_return"] = final
            self.wandb.finish(exit_code=0 if status == "finished" else 1)
