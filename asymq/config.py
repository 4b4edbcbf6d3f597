"""Compose run configs outside the CLI (tests, benchmarks, populations): the same conf/ tree."""
from __future__ import annotations

from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from omegaconf import DictConfig

CONF_DIR = Path(__file__).parent / "conf"


def compose(overrides: list[str] = ()) -> DictConfig:
    """The run config ``python -m asymq *overrides`` would train (without the hydra node)."""
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        return hydra_compose("config", list(overrides))
