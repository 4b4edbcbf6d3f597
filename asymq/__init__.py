"""asymq: off-policy deep RL with asymmetric critic losses (AsymQ).

``asymq.train_from(overrides)`` trains one run from Python; ``asymq.load_policy(run_dir)`` loads a
finished run's policy (asymq/play.py); ``asymq.record_episode`` writes one evaluation episode of
an agent to an mp4 (asymq/video.py). They import torch and the rest only when called.
"""

from __future__ import annotations

__version__ = "0.1.0"
__all__ = ["load_policy", "record_episode", "train_from"]


def __getattr__(name: str):
    if name == "load_policy":  # lazily: importing asymq stays free of torch and MuJoCo
        from asymq.play import load_policy

        return load_policy
    if name == "record_episode":
        from asymq.video import record_episode

        return record_episode
    raise AttributeError(f"module 'asymq' has no attribute {name!r}")


def train_from(overrides: list[str] = (), run_dir=None) -> float | None:
    """Train one run of ``python -m asymq *overrides`` from Python: the config is composed with
    Hydra's compose API from the ``asymq.conf`` package, and the run trains into ``run_dir``
    (default: Hydra's ``hydra.run.dir``, ``outputs/<date>/<time>_<algo>_<loss>_<env>_s<seed>``
    under the current directory), writing what the CLI writes (``.hydra/`` included). Returns the
    final evaluation return (None if the run failed). Bad input raises asymq.config.ConfigError
    (its subclass FinishedRun when ``run_dir`` already holds a finished run)."""
    from pathlib import Path

    from hydra import compose, initialize_config_module
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict, read_write

    from asymq.overrides import problem
    from asymq.config import ConfigError
    from asymq.rundir import Member
    from asymq.train import train

    if isinstance(overrides, str):
        raise ConfigError(
            f"train_from takes a list of overrides, not one string: write train_from({overrides.split()!r})."
        )
    overrides = list(overrides)
    sentence = problem(overrides)  # the CLI's checks: one sentence where Hydra would print its own
    if sentence:
        raise ConfigError(sentence)
    with initialize_config_module("asymq.conf", version_base="1.3", job_name="asymq"):
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    run_dir = Path(cfg.hydra.run.dir if run_dir is None else run_dir).absolute()
    with read_write(cfg.hydra):
        cfg.hydra.runtime.output_dir = str(run_dir)
    task = cfg.copy()
    with read_write(task), open_dict(task):
        del task["hydra"]
    # As @hydra.main does: the hydra node lives in HydraConfig, where ${hydra:...} resolves.
    hydra_config, previous = HydraConfig.instance(), HydraConfig.instance().cfg
    hydra_config.set_config(cfg)
    try:
        [result] = train([Member(task, run_dir, overrides, HydraConfig.get())])
    finally:
        hydra_config.cfg = previous
    return result
