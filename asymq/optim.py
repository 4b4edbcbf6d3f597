"""Adam with PyTorch's fused kernel and none of its per-call Python bookkeeping (the lean hot path).

``torch.optim.Adam(fused=True).step()`` spends much of its time in Python (grouping tensors by
device and dtype, hooks, checks) around its one fused kernel at these network sizes.
``LeanAdam`` is that optimizer: the first step, state and
``state_dict`` are torch's own; later steps call the same kernel on lists gathered once, so the
numbers are bit for bit torch's (tested).
"""
from __future__ import annotations

import torch
from torch import Tensor


class LeanAdam(torch.optim.Adam):
    def __init__(self, params, lr: float) -> None:
        super().__init__(params, lr=lr, fused=True)
        self._lists: tuple[list[Tensor], list[Tensor], list[Tensor], list[Tensor]] | None = None

    def _gather(self) -> None:
        params = [p for g in self.param_groups for p in g["params"]]
        if len(self.param_groups) == 1 and all(p in self.state for p in params):
            st = [self.state[p] for p in params]
            self._lists = (params, [s["exp_avg"] for s in st], [s["exp_avg_sq"] for s in st], [s["step"] for s in st])

    @torch.no_grad()
    def step(self, closure=None) -> None:  # noqa: D102 - torch's Adam step, leaner
        if self._lists is None or closure is not None:
            super().step(closure)
            self._gather()
            return
        params, exp_avgs, exp_avg_sqs, steps = self._lists
        grads = [p.grad for p in params]
        if any(g is None for g in grads):  # a parameter without a gradient this step: torch's path
            super().step()
            return
        group = self.param_groups[0]
        beta1, beta2 = group["betas"]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(params, grads, exp_avgs, exp_avg_sqs, [], steps, amsgrad=False, lr=group["lr"],
                           beta1=beta1, beta2=beta2, weight_decay=group["weight_decay"], eps=group["eps"],
                           maximize=False, grad_scale=None, found_inf=None)

    def zero_grad(self, set_to_none: bool = True) -> None:
        if not set_to_none:
            return super().zero_grad(set_to_none=False)
        for group in self.param_groups:
            for p in group["params"]:
                p.grad = None

    def load_state_dict(self, state_dict: dict) -> None:
        super().load_state_dict(state_dict)
        self._lists = None
        self._gather()
