"""``launcher=packed`` / ``launcher=packed_slurm``: a sweep's jobs that share one shape (everything
but seed and loss, ``asymq.rundir.shape_key``) train as populations, one process and one
batched update per pack (docs/design.md#packing).

    python -m asymq -m loss.T=3,5,10,20,50 seed=1,2,3,4,5 launcher=packed

``packed``: packs of at most ``max_members`` run on this machine, ``processes`` of them side by
side (default: usable cores // ``threads``); a group is split into more, smaller packs while that
leaves cores idle, and with ``resplit`` a core that falls idle with no pack left to start takes half
of the running pack with the most steps left (it checkpoints and resumes as two packs).
``packed_slurm``: each pack is one submitit job (requeued jobs resume, as with
``launcher=slurm``). Every job keeps its own run directory (the one the basic launcher would use),
CSV files, summary.json and W&B run; a job whose directory already holds a finished run is skipped
before packing, and jobs that resume from different checkpoint steps go in different packs; a job
that shares its shape with no other job runs alone, with a one-line note.
JobReturns come back in sweep order, so Hydra's multirun summary is the basic launcher's.
"""
# No "from __future__ import annotations": Hydra executes plugin modules outside sys.modules,
# where dataclasses cannot resolve string annotations.

import copy
import logging
import math
import os
import pickle
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.core.utils import JobReturn, JobStatus, configure_log, filter_overrides, setup_globals
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf, open_dict, read_write

from asymq import checkpoint
from asymq.config import ConfigError
from asymq.recorder import DamagedFile, read_summary
from asymq.rundir import Member, RunFailed, config_diff, finished_run, shape_key

log = logging.getLogger(__name__)
MAX_MEMBERS = 10  # the default of hydra.launcher.max_members (conf/launcher/_packing.yaml states it too)
RESPLIT_MIN_LEFT = 0.05  # a pack is re-split only while at least this share of its total_steps is left


@dataclass
class PackedLauncherConf:
    _target_: str = "hydra_plugins.asymq_plugins.packed_launcher.PackedLauncher"
    max_members: int = MAX_MEMBERS  # most members in one population (one process)
    processes: Optional[int] = None  # packs side by side; null: usable cores // threads
    resplit: bool = True  # an idle core takes half of a running pack (it checkpoints and resumes)


ConfigStore.instance().store(group="hydra/launcher", name="packed", node=PackedLauncherConf, provider="asymq")

try:  # the SLURM variant needs hydra-submitit-launcher (a project dependency)
    from hydra_plugins.hydra_submitit_launcher.config import SlurmQueueConf
    from hydra_plugins.hydra_submitit_launcher.submitit_launcher import BaseSubmititLauncher

    @dataclass
    class PackedSlurmConf(SlurmQueueConf):
        _target_: str = "hydra_plugins.asymq_plugins.packed_launcher.PackedSlurmLauncher"
        max_members: int = MAX_MEMBERS

    ConfigStore.instance().store(group="hydra/launcher", name="packed_slurm", node=PackedSlurmConf, provider="asymq")
except ImportError:  # pragma: no cover
    BaseSubmititLauncher = None  # type: ignore


# --- planning (in the launching process) ----------------------------------------------------
@dataclass
class Job:
    """One sweep job, composed: its index, overrides, full config (hydra node included, with
    ``hydra.runtime.output_dir`` set to the run directory) and the shape it packs by."""

    idx: int
    overrides: List[str]
    config: DictConfig
    run_dir: str
    key: Optional[str]  # None: the config does not resolve; it runs alone and reports why
    resume: Optional[int] = None  # the checkpoint step it resumes from (None: it starts at step 0)


def compose_job(hydra_context: HydraContext, master: DictConfig, overrides: Sequence[str], idx: int) -> Job:
    config = hydra_context.config_loader.load_sweep_config(master, list(overrides))
    with open_dict(config):
        config.hydra.job.id = idx
        config.hydra.job.num = idx
    saved = HydraConfig.instance().cfg
    HydraConfig.instance().set_config(config)
    try:  # the directory run_job would use (hydra.sweep.dir / hydra.sweep.subdir), fixed now
        run_dir = os.path.abspath(
            os.path.join(
                str(OmegaConf.select(config, "hydra.sweep.dir")), str(OmegaConf.select(config, "hydra.sweep.subdir"))
            )
        )
        with read_write(config.hydra.runtime), open_dict(config.hydra.runtime):
            config.hydra.runtime.output_dir = run_dir
    finally:
        HydraConfig.instance().cfg = saved
    try:
        key = repr(shape_key(task_config(config)))
    except Exception:  # noqa: BLE001 - a bad config fails in its own job, with its own message
        key = None
    return Job(idx, list(overrides), config, run_dir, key, _resume_step(Path(run_dir)))


def task_config(config: DictConfig) -> DictConfig:
    task = copy.deepcopy(config)
    with read_write(task), open_dict(task):
        del task["hydra"]
    return task


def why_alone(job: Job, others: List[Job]) -> str:
    """The one-line note for a job that shares its shape with no other job of the sweep."""
    if job.key is None:
        return "its config does not resolve"
    if not others:
        return "it is the only job"
    mine = shape_key(task_config(job.config))
    diffs = [config_diff(mine, shape_key(task_config(o.config))) for o in others if o.key is not None]
    if not diffs:
        return "the other jobs' configs do not resolve"
    keys = sorted({k.split(".")[0] for k in min(diffs, key=len)})
    return f"it differs from every other job in more than seed and loss ({', '.join(keys)})"


def split(items: List[Any], parts: int) -> List[List[Any]]:
    """``items`` in ``parts`` consecutive chunks whose sizes differ by at most one."""
    q, r = divmod(len(items), parts)
    out, start = [], 0
    for i in range(parts):
        end = start + q + (i < r)
        out.append(items[start:end])
        start = end
    return out


def plan(jobs: List[Job], max_members: int, processes: int = 1) -> Tuple[List[List[Job]], List[str]]:
    """Packs (lists of jobs, sweep order inside) and the notes to log. Jobs pack by shape and by the
    checkpoint step they resume from (a population trains from one step). Shapes keep the order of
    their first job, and a shape's groups (one per resume step) stay side by side in the order of
    theirs, so a stopped pair resumes together; each group is cut into ceil(n / max_members) packs,
    and while fewer packs than ``processes`` exist, the group with the largest pack is cut once more."""
    if max_members < 1:
        raise ValueError(f"hydra.launcher.max_members must be >= 1 (got {max_members}).")
    shapes: Dict[Any, Dict[Optional[int], List[Job]]] = {}  # shape -> resume step -> its jobs
    for job in jobs:
        shape = job.key if job.key is not None else ("alone", job.idx)
        shapes.setdefault(shape, {}).setdefault(job.resume, []).append(job)
    members = [group for steps in shapes.values() for group in steps.values()]
    parts = [math.ceil(len(g) / max_members) for g in members]
    while members and sum(parts) < processes:
        sizes = [math.ceil(len(g) / p) for g, p in zip(members, parts)]
        best = max(range(len(members)), key=lambda i: sizes[i])
        if sizes[best] <= 1:
            break
        parts[best] += 1
    packs = [pack for g, p in zip(members, parts) for pack in split(g, p)]
    notes = []
    for steps in shapes.values():
        if sum(map(len, steps.values())) == 1:
            job = next(iter(steps.values()))[0]
            notes.append(f"#{job.idx} runs unpacked: {why_alone(job, [j for j in jobs if j is not job])}")
        if len(steps) > 1:
            notes.append(
                "jobs of one shape resume from different steps, so they train in separate packs: "
                + "; ".join(f"{describe(js)} from {'step 0' if s is None else f'step {s}'}" for s, js in steps.items())
            )
    return packs, notes


def skip_finished(jobs: List[Job]) -> Tuple[List[Job], Dict[int, JobReturn]]:
    """The jobs still to train, and COMPLETED returns for those whose run dir holds a finished run
    (a relaunched sweep): they are left out before packing, so the rest fill the cores."""
    todo, done = [], {}
    for job in jobs:
        finished = _finished(Path(job.run_dir))
        if finished:
            log.info("#%d: %s", job.idx, finished.skipping)
            done[job.idx] = _job_return(job, JobStatus.COMPLETED, finished.final_return)
        else:
            todo.append(job)
    return todo, done


def describe(pack: List[Job]) -> str:
    return ", ".join(f"#{j.idx}" for j in pack)


# --- running a pack (in whatever process trains it) ------------------------------------------
def _picklable(err: BaseException) -> BaseException:
    try:
        pickle.loads(pickle.dumps(err))
        return err
    except Exception:  # noqa: BLE001
        return RuntimeError(f"{type(err).__name__}: {err}")


def _job_return(job: Job, status: JobStatus, value: Any) -> JobReturn:
    ret = JobReturn()
    ret.cfg, ret.hydra_cfg = task_config(job.config), OmegaConf.create({"hydra": job.config.hydra})
    ret.overrides, ret.working_dir, ret.task_name = list(job.overrides), os.getcwd(), str(job.config.hydra.job.name)
    ret.status, ret.return_value = status, value
    return ret


def _finished(run_dir: Path) -> Any:
    """The run dir's FinishedRun, or None; None too where its files are damaged, so that the job
    trains and ``train`` refuses it in one sentence (logged as that pack's error)."""
    try:
        return finished_run(run_dir)
    except ConfigError:
        return None


def _resume_step(run_dir: Path) -> Optional[int]:
    """The step a run dir's checkpoint is at (None: it has none), from its summary (-1: unknown)."""
    if not checkpoint.exists(run_dir):
        return None
    try:
        summary = read_summary(run_dir) or {}
    except DamagedFile:
        return -1
    return summary.get("checkpoint_step", -1)


def _log_to_every_member(jobs: List[Job]) -> List[logging.Handler]:
    """Hydra's job logging for the first member; the same lines also go to the other members'
    ``<job name>.log``, so every run directory holds the log file a lone run would."""
    configure_log(jobs[0].config.hydra.job_logging, jobs[0].config.hydra.verbose)
    root = logging.getLogger()
    first = [h for h in root.handlers if isinstance(h, logging.FileHandler)]
    formatter = (
        first[0].formatter if first else logging.Formatter("[%(asctime)s][%(name)s][%(levelname)s] - %(message)s")
    )
    added = []
    for job in jobs[1:]:
        handler = logging.FileHandler(Path(job.run_dir) / f"{job.config.hydra.job.name}.log")
        handler.setFormatter(formatter)
        root.addHandler(handler)
        added.append(handler)
    return added


def run_pack(pack: List[Job]) -> List[JobReturn]:
    """Train the jobs of one pack as populations and return their JobReturns in pack order.
    Jobs whose run directory holds a finished run are skipped (a relaunched sweep); the rest
    train as one population per checkpoint step (normally all resume from the same step)."""
    from asymq.train import train  # torch and the environments: only in the process that trains

    setup_globals()
    returns: Dict[int, JobReturn] = {}
    todo: Dict[Optional[int], List[Job]] = {}
    for job in pack:
        Path(job.run_dir).mkdir(parents=True, exist_ok=True)
        done = _finished(Path(job.run_dir))
        if done:
            log.info("#%d: %s", job.idx, done.skipping)
            returns[job.idx] = _job_return(job, JobStatus.COMPLETED, done.final_return)
        else:
            todo.setdefault(_resume_step(Path(job.run_dir)), []).append(job)
    for jobs in todo.values():
        added = _log_to_every_member(jobs)
        saved = HydraConfig.instance().cfg
        HydraConfig.instance().set_config(jobs[0].config)
        try:
            if len(jobs) > 1:
                log.info("training %d runs as one population: %s", len(jobs), describe(jobs))
            results = train(
                [
                    Member(task_config(j.config), Path(j.run_dir), list(j.config.hydra.overrides.task), j.config.hydra)
                    for j in jobs
                ]
            )
        except ConfigError as err:  # bad input: every member of the pack fails with the message
            log.error("%s", err)
            results = [_picklable(err)] * len(jobs)
        except Exception as err:
            log.exception("pack %s failed", describe(jobs))
            results = [_picklable(err)] * len(jobs)
        finally:
            HydraConfig.instance().cfg = saved
            for handler in added:
                logging.getLogger().removeHandler(handler)
                handler.close()
        for job, result in zip(jobs, results):
            if isinstance(result, BaseException):
                returns[job.idx] = _job_return(job, JobStatus.FAILED, result)
            elif result is None:
                failed = RunFailed(Path(job.run_dir))
                log.error("#%d: %s", job.idx, failed)
                returns[job.idx] = _job_return(job, JobStatus.FAILED, _picklable(failed))
            else:
                log.info("#%d finished: final evaluation return %.2f (%s)", job.idx, result, job.run_dir)
                returns[job.idx] = _job_return(job, JobStatus.COMPLETED, result)
    return [returns[j.idx] for j in pack]


def _worker(conn: Any, pack: List[Job]) -> None:
    """A spawned process training one pack; sends its JobReturns back through ``conn``."""
    try:
        conn.send(run_pack(pack))
    finally:
        conn.close()


def usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


# --- the launchers -------------------------------------------------------------------------
class PackedLauncher(Launcher):
    def __init__(self, max_members: int = MAX_MEMBERS, processes: Optional[int] = None, resplit: bool = True) -> None:
        self.max_members, self.processes, self.resplit = int(max_members), processes, bool(resplit)
        self.config: Optional[DictConfig] = None
        self.hydra_context: Optional[HydraContext] = None
        self.task_function: Optional[TaskFunction] = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        self.config, self.hydra_context, self.task_function = config, hydra_context, task_function

    def compose(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> List[Job]:
        assert self.hydra_context is not None and self.config is not None
        jobs = []
        for i, overrides in enumerate(job_overrides):
            idx = initial_job_idx + i
            log.info(f"\t#{idx} : {' '.join(filter_overrides(overrides))}")
            jobs.append(compose_job(self.hydra_context, self.config, overrides, idx))
        return jobs

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        if self.max_members < 1:  # before anything is composed or started
            print(
                f"error: hydra.launcher.max_members must be a whole number >= 1 (got {self.max_members}); it is "
                "the most runs one process trains as a population.",
                file=sys.stderr,
            )
            sys.exit(2)
        setup_globals()
        assert self.config is not None
        os.environ["ASYMQ_IN_SWEEP"] = "1"  # asymq.components.IN_SWEEP: progress lines name their run dir
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        Path(str(self.config.hydra.sweep.dir)).mkdir(parents=True, exist_ok=True)
        threads = int(OmegaConf.select(self.config, "threads", default=1) or 1)
        processes = int(self.processes or max(1, usable_cores() // threads))
        log.info(
            f"Packing {len(job_overrides)} jobs (at most {self.max_members} per process, "
            f"{processes} process(es) side by side)"
        )
        jobs = self.compose(job_overrides, initial_job_idx)
        todo, returns = skip_finished(jobs)
        packs, notes = plan(todo, self.max_members, processes)
        for note in notes:
            log.info(note)
        for i, pack in enumerate(packs):
            log.info(f"pack {i}: {describe(pack)} ({len(pack)} member{'s' * (len(pack) > 1)})")
        if len(packs) == 1 or processes == 1:
            for pack in packs:  # here, one pack after another
                returns.update(zip([j.idx for j in pack], run_pack(pack)))
        else:
            returns.update(self._side_by_side(packs, processes))
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        return [returns[j.idx] for j in jobs]

    def _side_by_side(self, packs: List[List[Job]], processes: int) -> Dict[int, JobReturn]:
        """Each pack in a spawned process, ``processes`` at a time; the JobReturns by job index.
        SIGTERM/SIGUSR2/SIGINT reach every running pack (each checkpoints its members and stops),
        then this process exits. With ``resplit``, a core that falls idle while no pack waits takes
        half of the running pack with the most work left: that pack checkpoints (SIGTERM) and its
        members resume as two packs (``split_due``)."""
        import multiprocessing as mp
        from multiprocessing.connection import wait

        ctx = mp.get_context("spawn")
        pending = list(enumerate(packs))
        numbered = len(packs)
        running: Dict[Any, Tuple[int, Any, List[Job], float]] = {}  # conn → (pack number, process, pack, start)
        results: Dict[int, JobReturn] = {}
        received: List[int] = []
        stopping: List[Any] = []  # the conn of the pack asked to checkpoint and be re-split

        def forward(signum: int, frame: Any) -> None:
            received.append(signum)
            for _, proc, _, _ in running.values():
                if proc.is_alive():
                    os.kill(proc.pid, signum)

        sigs = (signal.SIGTERM, signal.SIGUSR2, signal.SIGINT)
        previous = {s: signal.signal(s, forward) for s in sigs}
        try:
            while pending or running:
                while pending and len(running) < processes and not received:
                    n, pack = pending.pop(0)
                    parent, child = ctx.Pipe(duplex=False)
                    proc = ctx.Process(target=_worker, args=(child, pack), name=f"asymq-pack-{n}")
                    proc.start()
                    child.close()
                    running[parent] = (n, proc, pack, time.time())
                if not running:
                    break
                idle = self.resplit and not pending and not received and len(running) < processes
                if idle and not stopping:
                    conn = split_due({c: (pack, t0) for c, (_, _, pack, t0) in running.items()})
                    if conn is not None:
                        n, proc, pack, _ = running[conn]
                        log.info(f"a core is idle: pack {n} ({describe(pack)}) checkpoints and goes on as two packs")
                        os.kill(proc.pid, signal.SIGTERM)
                        stopping.append(conn)
                for conn in wait(list(running), timeout=RESPLIT_POLL_S if idle else None):
                    n, proc, pack, _ = running.pop(conn)
                    try:
                        results.update(zip([j.idx for j in pack], conn.recv()))
                    except EOFError:  # the process died (a signal, out of memory): its jobs failed
                        proc.join()
                        if conn in stopping and not received and proc.exitcode == 128 + signal.SIGTERM:
                            stopping.remove(conn)
                            for part in split(pack, 2):
                                log.info(
                                    f"pack {numbered}: {describe(part)} ({len(part)} member{'s' * (len(part) > 1)}), "
                                    f"resuming pack {n}"
                                )
                                pending.append((numbered, part))
                                numbered += 1
                            continue
                        err = RuntimeError(
                            f"the process training pack {n} ({describe(pack)}) exited with "
                            f"code {proc.exitcode}; rerun the sweep to resume it"
                        )
                        results.update((j.idx, _job_return(j, JobStatus.FAILED, err)) for j in pack)
                    if conn in stopping:
                        stopping.remove(conn)
                    proc.join()
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)
        if received:
            raise SystemExit(128 + received[0])
        return results


RESPLIT_POLL_S = 5.0  # how often an idle core looks for a pack to take half of


def split_due(running: Dict[Any, Tuple[List[Job], float]]) -> Any:
    """Which running pack (its key in ``running``: pack, start time) to re-split for an idle core:
    the one with the most steps left, if it has two or more members, has logged since its process
    started (its summary.json is newer than the start and past its resume step) and has at least
    RESPLIT_MIN_LEFT of its total_steps left. None: none is worth a checkpoint and restart."""
    from asymq.recorder import DamagedFile, read_summary

    best, most = None, -1
    for key, (pack, started) in running.items():
        if len(pack) < 2:
            continue
        path = Path(pack[0].run_dir) / "summary.json"
        try:
            summary = read_summary(path.parent) if path.exists() and path.stat().st_mtime >= started else None
        except DamagedFile:
            summary = None
        if not summary or summary.get("status") != "running":
            continue
        step, total = int(summary.get("step") or 0), int(pack[0].config.total_steps)
        if step <= int(summary.get("resumed_from_step") or 0) or total - step < RESPLIT_MIN_LEFT * total:
            continue
        if total - step > most:
            best, most = key, total - step
    return best


if BaseSubmititLauncher is not None:

    class PackedSlurmLauncher(BaseSubmititLauncher):
        """Each pack is one SLURM job (a job array per sweep); a requeued job reruns its pack,
        which resumes every member from its checkpoint."""

        _EXECUTOR = "slurm"

        def __init__(self, max_members: int = MAX_MEMBERS, **params: Any) -> None:
            super().__init__(**params)
            self.max_members = int(max_members)

        def __call__(self, pack: List[Job]) -> List[JobReturn]:  # type: ignore[override]
            import submitit

            for job in pack:
                with read_write(job.config.hydra.job), open_dict(job.config.hydra.job):
                    job.config.hydra.job.id = submitit.JobEnvironment().job_id
            return run_pack(pack)

        def checkpoint(self, *args: Any, **kwargs: Any) -> Any:
            import submitit

            return submitit.helpers.DelayedSubmission(self, *args, **kwargs)

        def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
            import submitit
            from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf

            assert self.config is not None and self.hydra_context is not None
            setup_globals()
            jobs = [
                compose_job(self.hydra_context, self.config, o, initial_job_idx + i)
                for i, o in enumerate(job_overrides)
            ]
            todo, returns = skip_finished(jobs)
            packs, notes = plan(todo, self.max_members)
            for note in notes:
                log.info(note)
            executor = submitit.AutoExecutor(
                cluster=self._EXECUTOR,
                folder=self.params["submitit_folder"],
                slurm_max_num_timeout=self.params.get("max_num_timeout", 0),
            )
            base = set(OmegaConf.structured(BaseQueueConf).keys())
            executor.update_parameters(
                **{
                    k if k in base else f"{self._EXECUTOR}_{k}": v
                    for k, v in self.params.items()
                    if k not in ("submitit_folder", "max_num_timeout")
                }
            )
            sweep_dir = Path(str(self.config.hydra.sweep.dir))
            sweep_dir.mkdir(parents=True, exist_ok=True)
            log.info(
                f"Submitit '{self._EXECUTOR}' sweep output dir : {sweep_dir}; {len(jobs)} jobs in "
                f"{len(packs)} SLURM job(s) of at most {self.max_members} members"
            )
            for i, pack in enumerate(packs):
                log.info(
                    f"\tSLURM job {i}: "
                    + "; ".join(f"#{j.idx} {' '.join(filter_overrides(j.overrides))}" for j in pack)
                )
            submitted = executor.map_array(self, packs) if packs else []
            for pack, sub in zip(packs, submitted):
                try:
                    for job, ret in zip(pack, sub.results()[0]):
                        returns[job.idx] = ret
                except Exception as err:  # noqa: BLE001 - a cancelled or crashed SLURM job
                    for job in pack:
                        returns[job.idx] = _job_return(job, JobStatus.FAILED, err)
            return [returns[j.idx] for j in jobs]
