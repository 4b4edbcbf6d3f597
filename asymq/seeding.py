"""Per-member random streams (docs/design.md#members-are-independent).

Every member draws from its own generators, one per purpose, all derived from its own seed, so
its results never depend on its population-mates, and a new consumer of randomness (say, the
bias measurement) gets a new stream instead of shifting an existing one.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

# A stream's number is part of the seed derivation: append new streams, never renumber.
STREAMS = {
    "init": 0,
    "explore": 1,
    "replay": 2,
    "update": 3,
    "env": 4,
    "eval": 5,
    "resume": 6,
    "eval_act": 7,
    "bias": 8,
}


def derive(seed: int, stream: str, *extra: int) -> int:
    """A 63-bit seed for ``stream`` of the member with ``seed`` (and optional extra keys)."""
    words = np.random.SeedSequence([seed, STREAMS[stream], *extra]).generate_state(2, np.uint32)
    return (int(words[0]) << 31) ^ int(words[1])


def env_seed(seed: int, stream: str, *extra: int) -> int:
    """A 32-bit seed for an environment's reset (MinAtar's numpy RandomState takes no more)."""
    return derive(seed, stream, *extra) % 2**32


def generators(seeds: list[int], stream: str, device: torch.device | str = "cpu") -> list[torch.Generator]:
    """One torch.Generator per member for ``stream``."""
    gens = []
    for s in seeds:
        g = torch.Generator(device=device)
        g.manual_seed(derive(s, stream))
        gens.append(g)
    return gens


def randn(gens: list[torch.Generator], shape: tuple[int, ...], device: torch.device) -> Tensor:
    """Standard normal noise [E, *shape], member e drawn from gens[e]."""
    return torch.stack([torch.randn(shape, generator=g, device=device) for g in gens])


def rand(gens: list[torch.Generator], shape: tuple[int, ...], device: torch.device) -> Tensor:
    """Uniform [0, 1) noise [E, *shape], member e drawn from gens[e]."""
    return torch.stack([torch.rand(shape, generator=g, device=device) for g in gens])


def get_states(gens: list[torch.Generator]) -> Tensor:
    """Generator states stacked [E, n] (uint8), for checkpoints."""
    return torch.stack([g.get_state() for g in gens])


def set_states(gens: list[torch.Generator], states: Tensor) -> None:
    for g, s in zip(gens, states):
        g.set_state(s.clone())
