"""A population's state as nested dicts, lists and tensors whose first axis is the member: one
member's part of it, and a population's parts stacked back (checkpoints, model.pt)."""

from __future__ import annotations

from typing import Any

import torch


def member_slice(tree: Any, e: int) -> Any:
    """Member e's part of a nested state: tensors with a leading member axis become [1, ...]."""
    if isinstance(tree, torch.Tensor):
        return tree[e : e + 1].clone() if tree.dim() else tree.clone()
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
