"""``python -m asymq k=v ...``: Hydra composes conf/ into one run config and trains it."""
from __future__ import annotations

import logging
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

log = logging.getLogger("asymq")


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def main(cfg: DictConfig) -> float | None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from asymq.train import ConfigError, FinishedRun, train

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    try:
        [result] = train([cfg], [run_dir], [list(hc.overrides.task)], hc)
    except FinishedRun as done:
        if hc.mode == RunMode.RUN:
            print(f"error: {done}", file=sys.stderr)
            sys.exit(2)
        log.info("skipping %s: it already holds a finished run", run_dir)  # a relaunched sweep
        return done.final_return
    except ConfigError as err:
        if hc.mode == RunMode.MULTIRUN:
            raise
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    if result is None:
        log.error("run failed; see %s", run_dir / "summary.json")
        if hc.mode == RunMode.RUN:
            sys.exit(1)
        raise RuntimeError(f"run failed; see {run_dir / 'summary.json'}")
    log.info("finished: final evaluation return %.2f (%s)", result, run_dir)
    return result


if __name__ == "__main__":
    main()
