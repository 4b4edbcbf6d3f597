"""Atomic save / resume of everything the training loop needs, one file per member.

Every tensor of an agent's state (parameters, targets, Adam moments, loss state such as SMSE*'s
T, generator states) has the member axis first, so a member's share is ``t[e:e+1]``; 0-dim
tensors (Adam's step) are shared by the whole population. Each member's run directory gets its
own ``checkpoint.pt``; a population is resumed by stacking its members' files again.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

FILE = "checkpoint.pt"


def member_slice(tree: Any, e: int) -> Any:
    """Member e's part of a nested state: tensors with a leading member axis become [1, ...]."""
    if isinstance(tree, torch.Tensor):
        return tree[e:e + 1].clone() if tree.dim() else tree.clone()
    if isinstance(tree, dict):
        return {k: member_slice(v, e) for k, v in tree.items()}
    if isinstance(tree, (list, tuple)):
        return type(tree)(member_slice(v, e) for v in tree)
    return tree


def stack_members(trees: list[Any]) -> Any:
    """Inverse of member_slice over a population's slices."""
    first = trees[0]
    if isinstance(first, torch.Tensor):
        return torch.cat(trees) if first.dim() else first
    if isinstance(first, dict):
        return {k: stack_members([t[k] for t in trees]) for k in first}
    if isinstance(first, (list, tuple)):
        return type(first)(stack_members(list(v)) for v in zip(*trees))
    return first


def save(path: Path, state: dict) -> None:
    """Write ``state`` to ``path`` atomically: a crash leaves the old file or the new one."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save(state, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load(path: Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=True)
