"""DQN and DoubleDQN as one class (CleanRL's dqn.py / dqn_atari.py shape).

One knob makes the difference, ``target``: ``max`` takes the target net's max over next actions
(DQN); ``double`` evaluates the online net's argmax with the target net (DoubleDQN). The greedy
policy acts ε-greedily with a linear ε schedule; the target net is copied every ``target_every``
gradient steps (τ = 1: a hard copy). With n-step batches the target is R + γ^k·Q(s_{t+k}).
"""

from __future__ import annotations

import torch
from torch import Tensor
from torch.utils.flop_counter import FlopCounterMode

from asymq import seeding
from asymq.agents.base import Agent, frozen_copy, polyak
from asymq.buffer import Batch
from asymq.nets import QNetwork
from asymq.optim import LeanRMSprop
from asymq.schedule import Every


def epsilon_greedy(greedy: Tensor, eps: float, gens: list[torch.Generator], n_actions: int) -> Tensor:
    """Per member e, each of the greedy actions [E, ...] replaced with probability ``eps`` by a
    uniform one, drawn from member e's generator (a coin, then the action, for every position)."""
    coin = seeding.rand(gens, greedy.shape[1:], greedy.device)
    other = torch.stack([torch.randint(n_actions, greedy.shape[1:], generator=g, device=greedy.device) for g in gens])
    return torch.where(coin < eps, other, greedy)


class DQNAgent(Agent):
    discrete = True
    has_actor = False
    targets_follow = "critic"  # update_targets after every gradient step: it counts them and copies on schedule

    def __init__(
        self,
        *,
        torso: str,
        optimizer: str,
        rmsprop_alpha: float,
        rmsprop_eps: float,
        target_every: int,
        eps_start: float,
        eps_end: float,
        eps_decay_steps: int,
        eps_decay_begin: int,
        eval_epsilon: float,
        obs_scale: float,
        **common: object,
    ) -> None:
        spec = common["spec"]
        super().__init__(**common)
        self.n_actions = spec.n_actions
        self.eval_epsilon = eval_epsilon
        self.eps = (eps_start, eps_end, eps_decay_steps, eps_decay_begin)
        self.critic = QNetwork(
            self.members, spec.obs_shape, spec.n_actions, torso, self.hidden, self.init_gens, obs_scale
        )
        self.register_buffer("updates", torch.zeros(self.members, dtype=torch.long))  # gradient steps, checkpointed
        self.target_copy = Every(target_every)  # the target net is a hard copy every target_every gradient steps
        self.to(self.device)
        self.critic_target = frozen_copy(self.critic)
        self.targets = [(self.critic, self.critic_target)]
        self.eval_gens = seeding.generators(common["seeds"], "eval_act", self.device)
        self.gen_streams["eval_act"] = self.eval_gens
        params = self.critic.parameters()
        self.optims = {
            "critic": self.adam(params)
            if optimizer == "adam"
            else LeanRMSprop(params, lr=self.lr, alpha=rmsprop_alpha, eps=rmsprop_eps)
        }

    @classmethod
    def valid_targets(cls) -> tuple[str, ...]:
        return ("max", "double")

    @classmethod
    def check(
        cls,
        *,
        optimizer: str,
        target_every: int,
        eps_start: float,
        eps_end: float,
        eps_decay_steps: int,
        eval_epsilon: float,
        torso: str,
        **rest: object,
    ) -> None:
        super().check(torso=torso, **rest)  # the base's hidden check lets a conv torso feed the head directly
        if optimizer not in ("adam", "rmsprop"):
            raise ValueError(
                f"algo.optimizer must be adam or rmsprop (centered, the MinAtar paper's) (got {optimizer})."
            )
        if torso not in ("mlp", "minatar", "nature"):
            raise ValueError(f"algo.torso must be mlp, minatar or nature (got {torso}).")
        if not (isinstance(target_every, int) and target_every >= 1) or not eps_decay_steps >= 1:
            raise ValueError(
                f"algo.target_every and algo.eps_decay_steps must be whole numbers >= 1 "
                f"(got {target_every}, {eps_decay_steps})."
            )
        if not all(0 <= e <= 1 for e in (eps_start, eps_end, eval_epsilon)):
            raise ValueError(
                f"algo.eps_start, algo.eps_end and algo.eval_epsilon must lie in [0, 1] "
                f"(got {eps_start}, {eps_end}, {eval_epsilon})."
            )

    def critic_forward_flops(self, batch_size: int) -> int:
        with torch.no_grad(), FlopCounterMode(display=False) as counter:
            self.critic(torch.zeros((self.members, batch_size, *self.obs_shape), device=self.device))
        return counter.get_total_flops() // self.members

    def target_critics(self) -> int:
        return 2 if self.target_mode == "double" else 1  # DoubleDQN also runs the online net on s'

    def epsilon(self, step: int) -> float:
        """ε after ``step`` env steps: linear from eps_start to eps_end over eps_decay_steps,
        starting at eps_decay_begin."""
        start, end, steps, begin = self.eps
        return end + (start - end) * min(max(1 - (step - begin) / steps, 0.0), 1.0)

    def random_action(self, n: int) -> Tensor:
        return torch.stack(
            [torch.randint(self.n_actions, (n,), generator=g, device=self.device) for g in self.explore_gens]
        )

    def greedy(self, obs: Tensor) -> Tensor:
        return self.critic(obs)[:, 0].argmax(-1)

    @torch.no_grad()
    def act(self, obs: Tensor, explore: bool, step: int = 0) -> Tensor:
        greedy = self.greedy(obs)
        eps, gens = (self.epsilon(step), self.explore_gens) if explore else (self.eval_epsilon, self.eval_gens)
        return greedy if eps == 0 else epsilon_greedy(greedy, eps, gens, self.n_actions)

    def q_values(self, batch: Batch) -> Tensor:
        return self.critic(batch.obs).gather(-1, batch.action[:, None, :, None]).squeeze(-1)

    def td_target(self, batch: Batch) -> Tensor:
        next_q = self.critic_target(batch.next_obs)
        if self.target_mode == "double":
            best = self.critic(batch.next_obs).argmax(-1, keepdim=True)
            next_q = next_q.gather(-1, best).squeeze(-1)
        else:
            next_q = next_q.amax(-1)
        return batch.reward[:, None] + batch.discount[:, None] * next_q

    def update_targets(self) -> None:
        """After every gradient step: count it, and copy the net into the target when the copy is due
        (the host-side schedule decides, so nothing waits for the device)."""
        self.updates += 1
        if self.target_copy():
            polyak(self.critic, self.critic_target, 1.0)

    def load_member_checkpoints(self, states: list[dict]) -> None:
        super().load_member_checkpoints(states)
        self.target_copy.count = int(self.updates[0])
