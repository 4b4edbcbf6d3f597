"""What every actor-critic agent shares: the update schedule, the critic step, the actor step.

An algorithm only decides (a) how it acts, (b) the critic target y (``td_target``) and (c) the
policy loss (``policy_loss``); the loss object only sees ``td = y - Q``. All tensors carry the
member axis E first; losses are summed over members, so one Adam over the stacked parameters
equals E separate Adams (Adam is elementwise).
"""

from __future__ import annotations

import copy
from contextlib import nullcontext
from typing import Callable, ContextManager

import numpy as np
import torch
from torch import Tensor, nn

from asymq import seeding
from asymq.buffer import Batch
from asymq.envs import EnvSpec
from asymq.losses import CriticLoss
from asymq.optim import LeanAdam
from asymq.tree import member_slice, stack_members

TARGETS = ("min", "mean")


def as_input(obs: np.ndarray, device: torch.device) -> Tensor:
    """Observations as the networks take them: floats as float32, frames (uint8, bool) as they are."""
    x = torch.as_tensor(obs, device=device)
    return x.float() if x.is_floating_point() else x


def env_actions(action: Tensor, discrete: bool) -> np.ndarray:
    """Actions as the envs take them; a diverged member's NaNs (continuous actions) become 0, so they
    never reach an env."""
    a = action.cpu().numpy()
    return a if discrete else np.nan_to_num(a)


def reduce_critics(q: Tensor, how: str) -> Tensor:
    """Combine K critics' values [E, K, B] into one [E, 1, B]: min (clipped double Q) or mean."""
    return q.amin(1, keepdim=True) if how == "min" else q.mean(1, keepdim=True)


def polyak(online: nn.Module, target: nn.Module, tau: float) -> None:
    """θ' ← τ θ + (1 − τ) θ'."""
    with torch.no_grad():
        torch._foreach_lerp_(list(target.parameters()), list(online.parameters()), tau)


def frozen_copy(module: nn.Module) -> nn.Module:
    """A target network: a copy that takes no gradients."""
    target = copy.deepcopy(module)
    target.requires_grad_(False)
    return target


class Agent(nn.Module):
    """Base actor-critic agent over a population of E members.

    Subclasses build ``self.actor``, ``self.critic`` and ``self.targets`` (pairs of online and
    target modules), set ``self.optims`` and implement ``act``, ``td_target`` and ``policy_loss``.
    """

    discrete = False  # which action spaces the class fits (checked before building)
    has_actor = True  # DQN: the policy is greedy in Q, there is no actor step
    targets_follow = "actor"  # when update_targets runs: "actor" (DDPG/TD3: with each policy update)
    # or "critic" (SAC: Polyak after every critic update; DQN: its copy schedule)
    actor_steps_per_update = 1  # SAC: policy_frequency actor steps each time (CleanRL)
    extra_metrics: tuple[str, ...] = ()  # train.csv columns beyond the common ones

    def __init__(
        self,
        *,
        spec: EnvSpec,
        loss: CriticLoss,
        seeds: list[int],
        device: torch.device,
        num_critics: int,
        target: str,
        policy_frequency: int,
        gamma: float,
        tau: float,
        lr: float,
        hidden: list[int],
        n_step: int,
    ) -> None:
        super().__init__()
        self.members, self.device = len(seeds), device
        self.num_critics, self.target_mode, self.policy_frequency = num_critics, target, policy_frequency
        self.gamma, self.tau, self.lr, self.hidden, self.n_step = gamma, tau, lr, list(hidden), n_step
        self.obs_shape = tuple(spec.obs_shape)
        if spec.n_actions is None:
            self.obs_dim, self.act_dim = int(spec.obs_shape[0]), int(spec.act_shape[0])
            self.register_buffer("act_low", torch.as_tensor(spec.act_low), persistent=False)
            self.register_buffer("act_high", torch.as_tensor(spec.act_high), persistent=False)
            self.register_buffer("act_scale", (self.act_high - self.act_low) / 2, persistent=False)
            self.register_buffer("act_bias", (self.act_high + self.act_low) / 2, persistent=False)
        self.loss = loss
        self.init_gens = seeding.generators(seeds, "init")
        self.explore_gens = seeding.generators(seeds, "explore", device)
        self.update_gens = seeding.generators(seeds, "update", device)
        self.gen_streams = {"explore": self.explore_gens, "update": self.update_gens}  # checkpointed
        # First step at which a member's critic loss was not finite (-1: none yet).
        self.register_buffer("first_bad_step", torch.full((self.members,), -1, dtype=torch.long))
        self.optims: dict[str, torch.optim.Optimizer] = {}
        self.targets: list[tuple[nn.Module, nn.Module]] = []

    @classmethod
    def check(
        cls,
        *,
        num_critics: int,
        target: str,
        policy_frequency: int,
        batch_size: int,
        gamma: float,
        tau: float,
        lr: float,
        utd: float,
        learning_starts: int,
        buffer_size: int,
        n_step: int,
        hidden: list[int],
        **rest: object,
    ) -> None:
        """Raise ValueError with one sentence naming the fix for invalid hyperparameters."""
        if not (
            isinstance(hidden, list) and all(isinstance(h, int) and not isinstance(h, bool) and h >= 1 for h in hidden)
        ):
            raise ValueError(
                f"algo.hidden must list layer widths, each a whole number >= 1 (got {hidden}); "
                f"e.g. algo.hidden=[256,256]."
            )
        if not hidden and rest.get("torso", "mlp") == "mlp":  # a conv torso (MinAtar, Atari) may feed the head directly
            raise ValueError(
                "algo.hidden=[] leaves the networks linear (an MLP without a hidden layer); give one or "
                "more layer widths, e.g. algo.hidden=[256,256]."
            )
        if not num_critics >= 1:
            raise ValueError(f"algo.num_critics must be >= 1 (got {num_critics}).")
        if target not in cls.valid_targets():
            raise ValueError(f"algo.target must be one of {', '.join(cls.valid_targets())} (got {target}).")
        for key, value in dict(
            policy_frequency=policy_frequency, batch_size=batch_size, buffer_size=buffer_size, n_step=n_step
        ).items():
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"algo.{key} must be a whole number >= 1 (got {value}).")
        if not (isinstance(learning_starts, int) and learning_starts >= 0):
            raise ValueError(f"algo.learning_starts must be a whole number >= 0 (got {learning_starts}).")
        if not 0 <= gamma <= 1 or not 0 < tau <= 1 or not lr > 0:
            raise ValueError(
                f"need 0 <= algo.gamma <= 1, 0 < algo.tau <= 1 and algo.lr > 0 (got {gamma}, {tau}, {lr})."
            )
        if not utd > 0:
            raise ValueError(f"algo.utd (critic updates per env step) must be > 0 (got {utd}).")

    @classmethod
    def valid_targets(cls) -> tuple[str, ...]:
        return TARGETS

    def adam(self, params: object) -> torch.optim.Adam:
        return LeanAdam(params, lr=self.lr)

    # --- acting ------------------------------------------------------------------------------
    def random_action(self, n: int) -> Tensor:
        """Uniform random actions [E, n, act] (the warm-up before learning_starts)."""
        u = seeding.rand(self.explore_gens, (n, self.act_dim), self.device)
        return self.act_low + u * (self.act_high - self.act_low)

    def act(self, obs: Tensor, explore: bool, step: int = 0) -> Tensor:
        """Actions [E, n, *act] for observations [E, n, *obs] (``step``: env steps so far)."""
        raise NotImplementedError

    # --- the policy and values the critic estimates (the estimation-bias measurement) -----------
    stochastic_policy = False  # SAC: Q^π is the soft value of a sampled policy
    eval_epsilon = 0.0  # DQN: ε of its evaluation policy (on-trajectory bias plays with it)

    def greedy(self, obs: Tensor) -> Tensor:
        """The deterministic action [E, n, *act] (no noise, no random stream touched)."""
        raise NotImplementedError

    def value_policy(self, obs: Tensor, gens: list[torch.Generator]) -> tuple[Tensor, Tensor | None]:
        """An action of the policy whose value the critic estimates, drawn from ``gens`` if it is
        stochastic, and the entropy bonus its return adds [E, n] (SAC: −α log π; else None)."""
        return self.greedy(obs), None

    def critic_values(self, obs: Tensor, action: Tensor) -> Tensor:
        """Q(s, a) of every critic [E, K, n]."""
        return self.q_values(Batch(obs, action, None, None, None))

    # --- learning ----------------------------------------------------------------------------
    def td_target(self, batch: Batch) -> Tensor:
        """The critic target y, [E, 1, B] (or [E, K, B])."""
        raise NotImplementedError

    def q_values(self, batch: Batch) -> Tensor:
        """Q(s, a) of the batch [E, K, B]."""
        return self.critic(batch.obs, batch.action)

    def policy_loss(self, obs: Tensor) -> tuple[Tensor, dict[str, Tensor]]:
        """Policy loss per member [E] and extra metrics."""
        raise NotImplementedError

    def critic_forward_flops(self, batch_size: int) -> int:
        """FLOPs of one critic's forward pass on a batch (Table 5's Fwd)."""
        return self.critic.net.flops(batch_size)

    def target_critics(self) -> int:
        """How many target critics one TD target evaluates (the paper's M in Table 5's estimate)."""
        return self.num_critics

    def policy_due(self, step: int) -> bool:
        """Whether the policy learns at ``step`` (every policy_frequency env steps; never for DQN)."""
        return self.has_actor and step % self.policy_frequency == 0

    def update(
        self,
        sample: Callable[[], Batch],
        step: int,
        n_updates: int,
        around: Callable[[str], ContextManager] = lambda part: nullcontext(),
    ) -> dict[str, Tensor]:
        """``n_updates`` critic updates on fresh batches, then the policy if ``step`` is due. Each
        part runs inside ``around("critic")`` / ``around("policy")``: the FLOP counter's hook
        (components.FlopCount), so it counts this very order of calls."""
        with around("critic"):
            metrics, batch = self.update_critic(sample, step, n_updates)
        if batch is not None and self.policy_due(step):
            with around("policy"):
                metrics.update(self.update_actor(batch.obs))
        return metrics

    def update_critic(
        self, sample: Callable[[], Batch], step: int, n_updates: int
    ) -> tuple[dict[str, Tensor], Batch | None]:
        """``n_updates`` critic steps, each on a fresh batch: their last metrics, and the last batch
        (the policy learns on its observations)."""
        metrics: dict[str, Tensor] = {}
        batch = None
        for _ in range(n_updates):
            batch = sample()
            metrics = self.critic_step(batch, step)
            if self.targets_follow == "critic":
                self.update_targets()
        return metrics, batch

    def update_actor(self, obs: Tensor) -> dict[str, Tensor]:
        """The policy's steps on a batch's observations, then the targets if they follow the actor."""
        metrics: dict[str, Tensor] = {}
        for _ in range(self.actor_steps_per_update):
            metrics.update(self.actor_step(obs))
        if self.targets_follow == "actor":
            self.update_targets()
        return metrics

    def critic_step(self, batch: Batch, step: int) -> dict[str, Tensor]:
        with torch.no_grad():
            y = self.td_target(batch)
        q = self.q_values(batch)
        loss, stats = self.loss(y - q)
        self.optims["critic"].zero_grad(set_to_none=True)
        loss.sum().backward()
        self.optims["critic"].step()
        with torch.no_grad():
            bad = ~torch.isfinite(loss) & (self.first_bad_step < 0)
            self.first_bad_step.masked_fill_(bad, step)
        return {"critic_loss": loss.detach(), "q_mean": q.detach().mean((1, 2)), **stats}

    def actor_step(self, obs: Tensor) -> dict[str, Tensor]:
        self.critic.requires_grad_(False)  # the actor's gradient flows through Q, not into it
        loss, extra = self.policy_loss(obs)
        self.optims["actor"].zero_grad(set_to_none=True)
        loss.sum().backward()
        self.optims["actor"].step()
        self.critic.requires_grad_(True)
        return {"actor_loss": loss.detach(), **extra}

    def update_targets(self) -> None:
        for online, target in self.targets:
            polyak(online, target, self.tau)

    # --- checkpoints -------------------------------------------------------------------------
    def network_state(self) -> dict[str, Tensor]:
        """The state dict without the loss's state (networks, targets, counters): model.pt's
        content; a member's loss state is saved apart, in its lone run's layout."""
        return {k: v for k, v in self.state_dict().items() if not k.startswith("loss.")}

    def member_checkpoint(self, e: int) -> dict:
        """Member e's whole agent state, [1, ...] tensors in its lone run's layout: networks,
        targets, optimizers, random streams, and its own loss's state (SMSE*'s T) apart, since
        members of one population may use different losses."""
        state = {
            "model": self.network_state(),
            "optims": {k: o.state_dict() for k, o in self.optims.items()},
            "gens": {k: seeding.get_states(g) for k, g in self.gen_streams.items()},
        }
        return {**member_slice(state, e), "loss": self.loss.member_state(e)}

    def load_member_checkpoints(self, states: list[dict]) -> None:
        """Inverse of member_checkpoint over the population's members."""
        # (checkpoints written before the loss state moved out of "model" keep it there as loss.*)
        losses = [s.get("loss", {k[5:]: v for k, v in s["model"].items() if k.startswith("loss.")}) for s in states]
        state = stack_members([{k: v for k, v in s.items() if k != "loss"} for s in states])
        missing, unexpected = self.load_state_dict(state["model"], strict=False)
        if unexpected or any(not k.startswith("loss.") for k in missing):
            raise RuntimeError(f"checkpoint does not fit this agent (missing {missing}, unexpected {unexpected})")
        for k, o in self.optims.items():
            o.load_state_dict(state["optims"][k])
        for k, gens in self.gen_streams.items():
            seeding.set_states(gens, state["gens"][k])
        for e, loss_state in enumerate(losses):
            self.loss.load_member_state(e, loss_state)
