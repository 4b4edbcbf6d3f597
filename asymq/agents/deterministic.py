"""DDPG and TD3 as one class (CleanRL's ddpg_continuous_action.py / td3_continuous_action.py).

The configs make the algorithm: DDPG has one critic and no target smoothing; TD3 has two
critics, a min target, target-policy smoothing and a delayed actor. The actor follows critic 1
(TD3's choice); actor and targets update every ``policy_frequency`` env steps.
"""

from __future__ import annotations

import torch
from torch import Tensor

from asymq import seeding
from asymq.agents.base import Agent, frozen_copy, reduce_critics
from asymq.buffer import Batch
from asymq.nets import DeterministicActor, QEnsemble


class DeterministicAgent(Agent):
    def __init__(self, *, exploration_noise: float, policy_noise: float, noise_clip: float, **common: object) -> None:
        super().__init__(**common)
        self.exploration_noise, self.policy_noise, self.noise_clip = exploration_noise, policy_noise, noise_clip
        E, g = self.members, self.init_gens
        self.actor = DeterministicActor(E, self.obs_dim, self.act_dim, self.hidden, self.act_scale, self.act_bias, g)
        self.critic = QEnsemble(E, self.num_critics, self.obs_dim, self.act_dim, self.hidden, g)
        self.to(self.device)
        self.actor_target, self.critic_target = frozen_copy(self.actor), frozen_copy(self.critic)
        self.targets = [(self.actor, self.actor_target), (self.critic, self.critic_target)]
        self.optims = {"actor": self.adam(self.actor.parameters()), "critic": self.adam(self.critic.parameters())}

    @torch.no_grad()
    def act(self, obs: Tensor, explore: bool, step: int = 0) -> Tensor:
        action = self.actor(obs)
        if explore:
            noise = seeding.randn(self.explore_gens, action.shape[1:], self.device)
            action = (action + noise * self.act_scale * self.exploration_noise).clamp(self.act_low, self.act_high)
        return action

    def greedy(self, obs: Tensor) -> Tensor:
        return self.actor(obs)

    def td_target(self, batch: Batch) -> Tensor:
        next_action = self.actor_target(batch.next_obs)
        if self.policy_noise > 0:  # TD3's target-policy smoothing, noise scaled by the action range
            noise = seeding.randn(self.update_gens, next_action.shape[1:], self.device)
            noise = (noise * self.policy_noise).clamp(-self.noise_clip, self.noise_clip) * self.act_scale
            next_action = (next_action + noise).clamp(self.act_low, self.act_high)
        next_q = reduce_critics(self.critic_target(batch.next_obs, next_action), self.target_mode)
        return batch.reward[:, None] + batch.discount[:, None] * next_q

    def policy_loss(self, obs: Tensor) -> tuple[Tensor, dict[str, Tensor]]:
        return -self.critic(obs, self.actor(obs))[:, 0].mean(-1), {}
