"""SAC with N critics as one class (CleanRL's sac_continuous_action.py), and its ensembles.

SAC-S has one critic, SAC-D two with a min target (clipped double Q); AVG has N = 10 critics and
the mean of all N target critics as target; REDQ (Chen et al. 2021) the min over a random subset
of M of the N target critics, drawn per update and member, shared by the batch. All tune the
entropy temperature α toward ``target_entropy``. Targets are Polyak-averaged after every critic
update; every ``policy_frequency`` env steps the actor and α take ``policy_frequency`` steps
(CleanRL's delayed-update compensation; REDQ: once per env step, after its G critic updates).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from asymq import seeding
from asymq.agents.base import TARGETS, Agent, frozen_copy, reduce_critics
from asymq.buffer import Batch
from asymq.nets import GaussianActor, QEnsemble


class SACAgent(Agent):
    targets_follow = "critic"
    extra_metrics = ("alpha", "entropy")

    def __init__(
        self, *, actor_q: str, autotune: bool, alpha: float, target_entropy: float | str, num_min: int, **common: object
    ) -> None:
        super().__init__(**common)
        self.actor_steps_per_update = self.policy_frequency
        self.actor_q, self.autotune, self.num_min = actor_q, autotune, num_min
        self.target_entropy = -float(self.act_dim) if target_entropy == "auto" else float(target_entropy)
        E, g = self.members, self.init_gens
        self.actor = GaussianActor(E, self.obs_dim, self.act_dim, self.hidden, self.act_scale, self.act_bias, g)
        self.critic = QEnsemble(E, self.num_critics, self.obs_dim, self.act_dim, self.hidden, g)
        self.log_alpha = nn.Parameter(
            torch.full((E,), math.log(alpha) if not autotune else 0.0), requires_grad=autotune
        )
        self.to(self.device)
        self.critic_target = frozen_copy(self.critic)
        self.targets = [(self.critic, self.critic_target)]
        self.optims = {"actor": self.adam(self.actor.parameters()), "critic": self.adam(self.critic.parameters())}
        if autotune:
            self.optims["alpha"] = self.adam([self.log_alpha])

    @classmethod
    def valid_targets(cls) -> tuple[str, ...]:
        return (*TARGETS, "min_subset")

    @classmethod
    def check(
        cls,
        *,
        actor_q: str,
        alpha: float,
        target_entropy: float | str,
        num_min: int,
        num_critics: int,
        target: str,
        **rest: object,
    ) -> None:
        super().check(num_critics=num_critics, target=target, **rest)
        if actor_q not in ("min", "mean"):
            raise ValueError(f"algo.actor_q must be min or mean (got {actor_q}).")
        if not alpha > 0:
            raise ValueError(f"algo.alpha must be > 0 (got {alpha}).")
        if target_entropy != "auto" and not isinstance(target_entropy, (int, float)):
            raise ValueError(f"algo.target_entropy must be auto (-act_dim) or a number (got {target_entropy}).")
        if target == "min_subset" and not (isinstance(num_min, int) and 1 <= num_min <= num_critics):
            raise ValueError(
                f"algo.num_min must be a whole number from 1 to algo.num_critics ({num_critics}) "
                f"for target=min_subset (got {num_min})."
            )

    def target_critics(self) -> int:
        return self.num_min if self.target_mode == "min_subset" else self.num_critics

    @property
    def alpha(self) -> Tensor:
        return self.log_alpha.detach().exp()

    def _sample(self, obs: Tensor, gens: list[torch.Generator]) -> tuple[Tensor, Tensor]:
        noise = seeding.randn(gens, (*obs.shape[1:-1], self.act_dim), self.device)
        return self.actor.sample(obs, noise)

    @torch.no_grad()
    def act(self, obs: Tensor, explore: bool, step: int = 0) -> Tensor:
        return self._sample(obs, self.explore_gens)[0] if explore else self.actor.deterministic(obs)

    stochastic_policy = True

    def greedy(self, obs: Tensor) -> Tensor:
        return self.actor.deterministic(obs)

    def value_policy(self, obs: Tensor, gens: list[torch.Generator]) -> tuple[Tensor, Tensor]:
        action, log_prob = self._sample(obs, gens)
        return action, -self.alpha[:, None] * log_prob

    def draw_subsets(self) -> Tensor:
        """REDQ's target critics: M distinct indices out of N per member [E, M], each member from its
        own stream."""
        return torch.stack(
            [
                torch.randperm(self.num_critics, generator=g, device=self.device)[: self.num_min]
                for g in self.update_gens
            ]
        )

    def td_target(self, batch: Batch) -> Tensor:
        subset = self.draw_subsets() if self.target_mode == "min_subset" else None
        next_action, next_log_prob = self._sample(batch.next_obs, self.update_gens)
        next_q = self.critic_target(batch.next_obs, next_action, subset)
        next_q = reduce_critics(next_q, "min" if subset is not None else self.target_mode)
        soft_q = next_q - self.alpha[:, None, None] * next_log_prob[:, None]
        return batch.reward[:, None] + batch.discount[:, None] * soft_q

    def policy_loss(self, obs: Tensor) -> tuple[Tensor, dict[str, Tensor]]:
        action, log_prob = self._sample(obs, self.update_gens)
        q = reduce_critics(self.critic(obs, action), self.actor_q)[:, 0]
        loss = (self.alpha[:, None] * log_prob - q).mean(-1)
        return loss, {"entropy": -log_prob.detach().mean(-1), "alpha": self.alpha}

    def actor_step(self, obs: Tensor) -> dict[str, Tensor]:
        metrics = super().actor_step(obs)
        if self.autotune:
            with torch.no_grad():
                _, log_prob = self._sample(obs, self.update_gens)
            alpha_loss = (-self.log_alpha.exp()[:, None] * (log_prob + self.target_entropy)).mean(-1)
            self.optims["alpha"].zero_grad(set_to_none=True)
            alpha_loss.sum().backward()
            self.optims["alpha"].step()
        return metrics
