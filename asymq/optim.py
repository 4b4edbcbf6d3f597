"""Adam and centred RMSprop without torch's per-call Python bookkeeping (the lean hot path).

``torch.optim.Adam(fused=True).step()`` and ``torch.optim.RMSprop(foreach=True).step()`` spend
much of their time in Python (grouping tensors by device and dtype, hooks, checks) around a few
kernels at these network sizes. ``LeanAdam`` and ``LeanRMSprop`` are those optimizers: the first
step, state and ``state_dict`` are torch's own; later steps call the same kernels, in the same
order, on lists gathered once, so the numbers are bit for bit torch's (tested).
"""

from __future__ import annotations

import torch
from torch import Tensor


class _Lean:
    """What both lean optimizers share; each defines ``_lean_step``. ``STATE``: the per-parameter
    state lists that step reads; ``_lists`` holds (params, *state lists) once torch's own first step
    has made the state."""

    STATE: tuple[str, ...] = ()
    _lists: tuple[list[Tensor], ...] | None = None

    def _gather(self) -> None:
        params = [p for g in self.param_groups for p in g["params"]]
        if len(self.param_groups) == 1 and all(p in self.state for p in params):
            st = [self.state[p] for p in params]
            self._lists = (params, *([s[key] for s in st] for key in self.STATE))

    @torch.no_grad()
    def step(self, closure=None) -> None:
        """torch's own step the first time (it makes the state), with a closure, or when a parameter
        has no gradient this step; otherwise ``_lean_step`` on the lists gathered once."""
        if self._lists is not None and closure is None:
            params, *state = self._lists
            grads = [p.grad for p in params]
            if all(g is not None for g in grads):
                return self._lean_step(params, grads, *state, group=self.param_groups[0])
        super().step(closure)
        if self._lists is None:
            self._gather()

    def zero_grad(self, set_to_none: bool = True) -> None:
        if not set_to_none:
            return super().zero_grad(set_to_none=False)
        for group in self.param_groups:
            for p in group["params"]:
                p.grad = None

    def add_param_group(self, param_group: dict) -> None:
        """A group added later: the lists gathered before it would leave its parameters out, so they
        are dropped, and torch's own step runs from then on (the lean path takes one group)."""
        super().add_param_group(param_group)
        self._lists = None

    def load_state_dict(self, state_dict: dict) -> None:
        super().load_state_dict(state_dict)
        self._lists = None
        self._gather()


class LeanAdam(_Lean, torch.optim.Adam):
    STATE = ("exp_avg", "exp_avg_sq", "step")

    def __init__(self, params, lr: float) -> None:
        super().__init__(params, lr=lr, fused=True)

    def _lean_step(self, params, grads, exp_avgs, exp_avg_sqs, steps, group) -> None:
        beta1, beta2 = group["betas"]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(
            params,
            grads,
            exp_avgs,
            exp_avg_sqs,
            [],
            steps,
            amsgrad=False,
            lr=group["lr"],
            beta1=beta1,
            beta2=beta2,
            weight_decay=group["weight_decay"],
            eps=group["eps"],
            maximize=False,
            grad_scale=None,
            found_inf=None,
        )


class LeanRMSprop(_Lean, torch.optim.RMSprop):
    """Centred RMSprop (the MinAtar DQN's), no momentum or weight decay: torch's foreach step."""

    STATE = ("square_avg", "grad_avg", "step")

    def __init__(self, params, lr: float, alpha: float, eps: float) -> None:
        super().__init__(params, lr=lr, alpha=alpha, eps=eps, centered=True, foreach=True)
        self._one = torch.tensor(1.0, device="cpu")  # what torch adds to CPU step counts (its fast path)

    def _lean_step(self, params, grads, square_avgs, grad_avgs, steps, group) -> None:
        alpha, eps, lr = group["alpha"], group["eps"], group["lr"]
        if steps[0].is_cpu:
            torch._foreach_add_(steps, self._one, alpha=1.0)
        else:
            torch._foreach_add_(steps, 1)
        torch._foreach_mul_(square_avgs, alpha)
        torch._foreach_addcmul_(square_avgs, grads, grads, value=1 - alpha)
        torch._foreach_lerp_(grad_avgs, grads, 1 - alpha)
        avg = torch._foreach_addcmul(square_avgs, grad_avgs, grad_avgs, value=-1)
        torch._foreach_sqrt_(avg)
        torch._foreach_add_(avg, eps)
        torch._foreach_addcdiv_(params, grads, avg, value=-lr)
