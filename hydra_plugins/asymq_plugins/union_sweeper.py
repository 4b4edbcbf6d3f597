"""``hydra/sweeper=union``: the union of several Cartesian grids, for sweeps that are not one
product — the paper's Table 1 is nine (algo, loss) methods, Fig 3 is DDPG and TD3 plus DDPG+SMSE
over a temperature grid.

    hydra:
      sweeper:
        params: {env: "walker2d,ant", seed: "1,2,3,4,5"}    # shared by every grid
        grids:
          - {algo: "ddpg,td3", loss: mse}
          - {algo: ddpg, loss: smse, loss.T: "3,5,10,20,50"}

Precedence per key: ``params`` < a grid < the command line (``sweep=table1 seed=1`` runs one
seed). Jobs that two grids both produce run once. It is the sweeper of every ``--multirun``
(conf/config.yaml): before the first job starts it composes every job's config and checks it as a
lone run would be (``asymq.checks.validate``), so a bad value is one sentence naming its job, not an
error after the good jobs trained. Everything else is Hydra's basic sweeper.
"""
# No "from __future__ import annotations": Hydra executes plugin modules outside sys.modules,
# where dataclasses cannot resolve string annotations.

import logging
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.config_store import ConfigStore
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.utils import JobReturn
from omegaconf import OmegaConf

log = logging.getLogger(__name__)


@dataclass
class UnionSweeperConf:
    _target_: str = "hydra_plugins.asymq_plugins.union_sweeper.UnionSweeper"
    max_batch_size: Optional[int] = None
    params: Optional[Dict[str, str]] = None
    grids: List[Dict[str, Any]] = field(default_factory=list)


ConfigStore.instance().store(group="hydra/sweeper", name="union", node=UnionSweeperConf, provider="asymq")


def check_jobs(jobs: List[List[str]], arguments: List[str], load: Any) -> Optional[str]:
    """One sentence for the first job of the sweep whose config asymq refuses (or that does not
    compose), or for a sweep of no jobs; None when every job may start. ``load(overrides)``
    composes a job's config, as the launcher will."""
    if not jobs:
        return (
            f"this sweep has no jobs ({' '.join(arguments) or 'no overrides'}): a swept value is empty, as in "
            "seed=range(1,1); give every swept key at least one value."
        )
    from omegaconf import open_dict

    from asymq.checks import validate  # imports torch: only once a sweep is about to run
    from asymq.config import ConfigError

    for i, job in enumerate(jobs):
        try:
            cfg = load(list(job))
            with open_dict(cfg):
                cfg.pop("hydra", None)
            validate(cfg)
        except ConfigError as err:
            return f"job #{i} ({' '.join(job)}): {err} Nothing has started."
        except Exception as err:  # noqa: BLE001 - Hydra's and OmegaConf's composition errors have many types
            return f"job #{i} ({' '.join(job)}) does not compose: {(str(err).splitlines() or [type(err).__name__])[0]} Nothing has started."
    return None


def _as_overrides(entries: Optional[Dict[str, Any]]) -> List[str]:
    return [f"{k}={'null' if v is None else v}" for k, v in (entries or {}).items()]


def expand(
    shared: Optional[Dict[str, Any]],
    grids: List[Dict[str, Any]],
    arguments: List[str],
    parser: Optional[OverridesParser] = None,
) -> List[List[str]]:
    """Every job's overrides: each grid's product, the command line winning, duplicates dropped."""
    parser = parser or OverridesParser.create()
    given = parser.parse_overrides(list(arguments))
    keys = {o.key_or_group for o in given}
    jobs: List[List[str]] = []
    for grid in grids or [{}]:
        merged = parser.parse_overrides(_as_overrides({**(shared or {}), **grid}))
        merged = [o for o in merged if o.key_or_group not in keys] + given
        for job in BasicSweeper.split_arguments(merged, None)[0]:
            if job not in jobs:
                jobs.append(job)
            elif not grids:  # one grid naming a job twice (seed=1,1): the same run, trained once
                log.warning("%s is the same job twice; it runs once", " ".join(job))
    return jobs


class UnionSweeper(BasicSweeper):
    def __init__(
        self, max_batch_size: Optional[int], params: Optional[Dict[str, str]], grids: List[Dict[str, Any]]
    ) -> None:
        super().__init__(max_batch_size=max_batch_size, params=None)
        self.shared, self.grids = dict(params or {}), [dict(g) for g in grids]

    def sweep(self, arguments: List[str]) -> Any:
        assert self.config is not None and self.launcher is not None
        parser = OverridesParser.create(config_loader=self.hydra_context.config_loader)
        jobs = expand(self.shared, self.grids, arguments, parser)
        loader = self.hydra_context.config_loader
        sentence = check_jobs(jobs, arguments, lambda job: loader.load_sweep_config(self.config, job))
        if sentence:
            print(f"error: {sentence}", file=sys.stderr)
            sys.exit(2)
        size = self.max_batch_size or len(jobs) or 1
        self.overrides = [jobs[i : i + size] for i in range(0, len(jobs), size)]
        sweep_dir = Path(self.config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(self.config, sweep_dir / "multirun.yaml")
        log.info("union sweep: %d jobs from %d grid(s)", len(jobs), len(self.grids))
        returns: List[Sequence[JobReturn]] = []
        initial_job_idx = 0
        while not self.is_done():
            batch = self.get_job_batch()
            tic = time.perf_counter()
            self.validate_batch_is_legal(batch)
            log.debug("validated %d jobs in %.2f s", len(batch), time.perf_counter() - tic)
            results = self.launcher.launch(batch, initial_job_idx=initial_job_idx)
            for r in results:
                _ = r.return_value  # re-raises a failed job's error, after the whole batch ran
            initial_job_idx += len(batch)
            returns.append(results)
        return returns
