"""Critic losses on TD errors: the paper's one swap (docs/design.md#losses).

Every loss sees TD errors ``td = y - Q(s, a)`` of shape ``[E, K, B]`` (members, critics, batch;
negative td = over-estimation) and writes itself as per-sample weights ``u``:
``loss = Σ_b u_b · td_b²``, summed over the K critics (they share the sampled batch; each weights its own TD errors)
and returned per member ``[E]``. MSE is ``u = 1/B``.

Loss parameters (``T``, ``clip``, ...) arrive as per-member tensors ``[E]``, so one population
can hold several temperatures. Each loss also reports, per member: ``ebr`` (Eq 7, mean over
critics), ``T``, and ``w_min``/``w_max``, the extreme weights times B (1 = uniform).

A new loss is a subclass with a ``weights`` method (and ``check`` for its parameters) plus a
YAML file in ``conf/loss/``; see docs/design.md#a-new-loss and the README's example.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn


def ebr(w: Tensor) -> Tensor:
    """Effective batch ratio (Eq 7): 1 / (B Σ w²) for weights w that sum to one over the last axis."""
    return 1.0 / (w.shape[-1] * w.square().sum(-1))


def softmax_weights(td: Tensor, T: Tensor, clip: Tensor) -> Tensor:
    """softmax(clip(-td/T, -ln c, ln c)) over the batch (Eq 5 with Algorithm 1's clip)."""
    bound = clip.log()[:, None, None]
    return torch.softmax(torch.clamp(-td / T[:, None, None], -bound, bound), dim=-1)


class CriticLoss(nn.Module):
    """Base class: subclasses give per-sample weights ``u`` [E, K, B]."""

    def weights(self, td: Tensor) -> Tensor:
        raise NotImplementedError

    def temperature(self, td: Tensor) -> Tensor:
        """The temperature to log, per member (inf where the loss has none)."""
        return td.new_full(td.shape[:1], math.inf)

    @classmethod
    def check(cls, **params: float | None) -> None:
        """Raise ValueError with one sentence naming the fix when parameters are invalid."""

    def member_state(self, e: int) -> dict[str, Tensor]:
        """Member e's share of the loss state (SMSE*'s T, ...) for its checkpoint, as [1, ...]."""
        return {k: v[e : e + 1].clone() for k, v in self.state_dict().items()}

    def load_member_state(self, e: int, state: dict[str, Tensor]) -> None:
        own = self.state_dict(keep_vars=True)
        with torch.no_grad():
            for k, v in state.items():
                own[k][e : e + 1] = v.to(own[k].device)

    def forward(self, td: Tensor) -> tuple[Tensor, dict[str, Tensor]]:
        u = self.weights(td)
        loss = (u * td.square()).sum(-1).sum(-1)
        with torch.no_grad():
            w = u / u.sum(-1, keepdim=True)
            scaled = w * w.shape[-1]
            stats = {
                "ebr": ebr(w).mean(-1),
                "T": self.temperature(td),
                "w_min": scaled.amin((1, 2)),
                "w_max": scaled.amax((1, 2)),
            }
        return loss, stats


class MSE(CriticLoss):
    """Mean squared TD error: u = 1/B."""

    def weights(self, td: Tensor) -> Tensor:
        return torch.full_like(td, 1.0 / td.shape[-1])


class SMSE(CriticLoss):
    """Softmax MSE (Eq 5, Fig 7): u = s.g.[softmax(clip(-td/T, ±ln c))]. T → ∞ is exactly MSE;
    T < 0 mirrors the asymmetry (under-estimated samples weigh more). ``clip=None`` turns it off."""

    def __init__(self, T: Tensor, clip: Tensor) -> None:
        super().__init__()
        self.register_buffer("T", T.clone())
        self.register_buffer("clip", clip.clone(), persistent=False)

    @classmethod
    def check(cls, T: float, clip: float | None, **rest: float | None) -> None:
        if T == 0:
            raise ValueError(
                "loss.T must be nonzero: positive T penalises over-estimation, negative T "
                "under-estimation, and loss=mse is T = ∞."
            )
        if clip is not None and not clip > 1:
            raise ValueError(f"loss.clip must be > 1 (it is the c in ±ln c; got {clip}), or null for no clip.")

    def weights(self, td: Tensor) -> Tensor:
        with torch.no_grad():
            return softmax_weights(td, self.T, self.clip)

    def temperature(self, td: Tensor) -> Tensor:
        return self.T.clone()


class L1(SMSE):
    """L̂1 (Eq 8): SMSE's weighted sum with the gradient flowing through the softmax
    (zero where the clip is active)."""

    def weights(self, td: Tensor) -> Tensor:
        return softmax_weights(td, self.T, self.clip)


class L2(CriticLoss):
    """L̂2 (Eq 8/16): u = T^(-sign td) / B. The paper writes a sum; the mean keeps MSE's scale,
    so learning rates (and RMSprop's eps) mean the same as with MSE. T > 1 penalises
    over-estimation; 0 < T < 1 mirrors it."""

    def __init__(self, T: Tensor) -> None:
        super().__init__()
        self.register_buffer("T", T.clone())

    @classmethod
    def check(cls, T: float, **rest: float | None) -> None:
        if not T > 0:
            raise ValueError(f"loss.T must be > 0 for l2 (got {T}); the paper uses 1.5.")

    def weights(self, td: Tensor) -> Tensor:
        return self.T[:, None, None].pow(-torch.sign(td)) / td.shape[-1]

    def temperature(self, td: Tensor) -> Tensor:
        return self.T.clone()


class SMSEStar(SMSE):
    """SMSE* (Algorithm 1): SMSE whose T adapts every ``every`` critic updates from that update's
    EBR (mean over critics): EBR < ebr_low → T·m, EBR > ebr_high → T/m (the paper's prose; its
    Algorithm 1 prints the multiplier the other way round). T is per member and checkpointed."""

    def __init__(
        self, T: Tensor, clip: Tensor, ebr_low: Tensor, ebr_high: Tensor, multiplier: Tensor, every: Tensor
    ) -> None:
        super().__init__(T, clip)
        for name, value in dict(ebr_low=ebr_low, ebr_high=ebr_high, multiplier=multiplier).items():
            self.register_buffer(name, value.clone(), persistent=False)
        self.register_buffer("every", every.round().long(), persistent=False)
        self.register_buffer("updates", torch.zeros_like(T, dtype=torch.long))

    @classmethod
    def check(
        cls,
        T: float,
        clip: float | None,
        ebr_low: float,
        ebr_high: float,
        multiplier: float,
        every: float,
        **rest: float | None,
    ) -> None:
        super().check(T=T, clip=clip)
        if not ebr_low < ebr_high:
            raise ValueError(f"loss.ebr_low must be below loss.ebr_high (got {ebr_low} >= {ebr_high}).")
        if not multiplier > 1:
            raise ValueError(f"loss.multiplier must be > 1 (got {multiplier}); T is multiplied or divided by it.")
        if not (every >= 1 and float(every).is_integer()):
            raise ValueError(f"loss.every must be a whole number of critic updates >= 1 (got {every}).")

    def forward(self, td: Tensor) -> tuple[Tensor, dict[str, Tensor]]:
        loss, stats = super().forward(td)
        with torch.no_grad():
            self.updates += 1
            due = self.updates % self.every == 0
            e = stats["ebr"]
            m = self.multiplier
            factor = torch.where(e < self.ebr_low, m, torch.where(e > self.ebr_high, 1 / m, torch.ones_like(m)))
            self.T.copy_(torch.where(due, self.T * factor, self.T))
        return loss, stats


class MixedLoss(CriticLoss):
    """A population whose members use different losses (one Table-1 row in one pack).

    Each loss class in the pack is built over all E members (members of other classes get the
    first of its own members' parameters, so every branch stays finite), every branch sees the
    whole ``td`` and each member takes its own branch's loss and stats (``torch.where``: the
    other branches pass it exactly zero gradient). The ops of a branch act on each member's row
    alone, so a member's numbers are those of its lone run.

    Checkpoints stay per member in the lone run's layout: ``member_state(e)`` is member e's slice
    of its own loss's state, and ``load_member_state`` takes it back.
    """

    def __init__(self, losses: list[CriticLoss], owner: Tensor) -> None:
        super().__init__()
        self.losses = nn.ModuleList(losses)
        self.register_buffer("owner", owner.clone(), persistent=False)  # [E]: which loss member e uses

    def forward(self, td: Tensor) -> tuple[Tensor, dict[str, Tensor]]:
        loss, stats = None, {}
        for i, branch in enumerate(self.losses):
            mine = self.owner == i
            b_loss, b_stats = branch(td)
            loss = b_loss if loss is None else torch.where(mine, b_loss, loss)
            for k, v in b_stats.items():
                stats[k] = v if k not in stats else torch.where(mine, v, stats[k])
        return loss, stats

    def member_state(self, e: int) -> dict[str, Tensor]:
        return self.losses[int(self.owner[e])].member_state(e)

    def load_member_state(self, e: int, state: dict[str, Tensor]) -> None:
        self.losses[int(self.owner[e])].load_member_state(e, state)
