"""Tier 1: networks with the member axis, and each algorithm's critic target on hand-made tensors."""

import math

import numpy as np
import pytest
import torch
from torch import nn

from asymq import seeding
from asymq.agents.base import reduce_critics
from asymq.buffer import Batch
from asymq.config import compose
from asymq.envs import EnvSpec
from asymq.losses import MSE
from asymq.nets import EnsembleLinear, GaussianActor, QEnsemble
from asymq.build import make_agent

SPEC = EnvSpec(
    (3,), np.dtype("float32"), (2,), np.array([-2.0, -1.0], np.float32), np.array([2.0, 1.0], np.float32), None, 200
)
CPU = torch.device("cpu")


def agent(algo, seeds=(1,)):
    """The agent the trainer would build (asymq.build.make_agent) for ``algo`` with small nets."""
    return make_agent(
        compose([f"algo={algo}", "loss=mse", "env=pendulum", "algo.hidden=[32,32]"]), SPEC, MSE(), list(seeds), CPU
    )


def rewound(agent, fn):
    """``fn()``, then the agent's update stream wound back, so a test can redraw the same noise."""
    state = agent.update_gens[0].get_state()
    out = fn()
    agent.update_gens[0].set_state(state)
    return out, agent.update_gens[0]


def batch(E=1, B=8, seed=0):
    """A random batch whose ``discount`` is γ (1 − terminated) with γ = 0.99, as the buffer stores it,
    so a TD target reads y = r + discount · Q'."""
    g = torch.Generator().manual_seed(seed)
    return Batch(
        torch.randn(E, B, 3, generator=g),
        torch.rand(E, B, 2, generator=g) * 2 - 1,
        torch.randn(E, B, generator=g),
        torch.randn(E, B, 3, generator=g),
        0.99 * (torch.rand(E, B, generator=g) >= 0.3).float(),
    )


def test_reduce_critics_on_hand_made_values():
    q = torch.tensor([[[1.0, 5.0, -2.0], [3.0, 4.0, -1.0]]])  # [E=1, K=2, B=3]
    assert torch.equal(reduce_critics(q, "min"), torch.tensor([[[1.0, 4.0, -2.0]]]))
    assert torch.equal(reduce_critics(q, "mean"), torch.tensor([[[2.0, 4.5, -1.5]]]))


def test_ensemble_linear_equals_separate_linears():
    layer = EnsembleLinear(2, 3, 5, 4, seeding.generators([1, 2], "init"))
    x = torch.randn(2, 3, 7, 5)
    y = layer(x)
    for e in range(2):
        for k in range(3):
            lin = nn.Linear(5, 4)
            with torch.no_grad():
                lin.weight.copy_(layer.weight[e, k].T)
                lin.bias.copy_(layer.bias[e, k, 0])
            assert torch.allclose(y[e, k], lin(x[e, k]), atol=1e-6)


def test_member_init_does_not_depend_on_mates():
    pop = QEnsemble(3, 2, 4, 2, [16, 16], seeding.generators([5, 6, 7], "init"))
    lone = QEnsemble(1, 2, 4, 2, [16, 16], seeding.generators([6], "init"))
    for p, q in zip(pop.parameters(), lone.parameters()):
        assert torch.equal(p[1:2], q)
    bound = 1 / math.sqrt(4 + 2)  # nn.Linear's default init range
    first = next(pop.parameters())
    assert first.abs().max() <= bound and first.abs().max() > 0.8 * bound


def test_gaussian_log_prob_matches_torch_distributions():
    actor = GaussianActor(
        1, 3, 2, [16], torch.tensor([2.0, 1.0]), torch.tensor([0.0, 0.0]), seeding.generators([0], "init")
    )
    obs, noise = torch.randn(1, 6, 3), torch.randn(1, 6, 2)
    action, log_prob = actor.sample(obs, noise)
    mean, log_std = actor(obs)
    x = mean + log_std.exp() * noise
    y = torch.tanh(x)
    ref = torch.distributions.Normal(mean, log_std.exp()).log_prob(x) - torch.log(actor.scale * (1 - y**2) + 1e-6)
    assert torch.allclose(log_prob, ref.sum(-1), atol=1e-5)
    assert torch.allclose(action, y * actor.scale)
    assert (log_std >= -5).all() and (log_std <= 2).all()


def test_ddpg_target_is_r_plus_gamma_target_q_of_target_action():
    a = agent("ddpg")
    b = batch()
    y = a.td_target(b)
    with torch.no_grad():
        next_a = a.actor_target(b.next_obs)
        q = a.critic_target(b.next_obs, next_a)
    assert y.shape == (1, 1, 8)
    assert torch.allclose(y, b.reward[:, None] + b.discount[:, None] * q)
    term = b.discount[0] == 0
    assert torch.allclose(y[0, 0, term], b.reward[0, term])  # terminal: no bootstrap


def test_td3_target_smooths_then_takes_the_min():
    a = agent("td3")
    b = batch()
    y, g = rewound(a, lambda: a.td_target(b))
    noise = torch.randn((8, 2), generator=g)
    noise = (noise * 0.2).clamp(-0.5, 0.5) * torch.tensor([2.0, 1.0])
    with torch.no_grad():
        next_a = (a.actor_target(b.next_obs) + noise).clamp(torch.tensor([-2.0, -1.0]), torch.tensor([2.0, 1.0]))
        q = a.critic_target(b.next_obs, next_a)
    assert q.shape == (1, 2, 8)
    expected = b.reward[:, None] + b.discount[:, None] * q.min(1, keepdim=True).values
    assert torch.allclose(y, expected)
    assert not torch.allclose(y, b.reward[:, None] + b.discount[:, None] * q[:, :1])


def test_td3_actor_follows_critic_one():
    a = agent("td3")
    obs = batch().obs
    loss, _ = a.policy_loss(obs)
    assert torch.allclose(loss, -a.critic(obs, a.actor(obs))[:, 0].mean(-1))


@pytest.mark.parametrize("algo, K", [("sac_s", 1), ("sac_d", 2)])
def test_sac_target_has_the_entropy_term(algo, K):
    a = agent(algo)
    with torch.no_grad():
        a.log_alpha.fill_(math.log(0.3))
    b = batch()
    y, g = rewound(a, lambda: a.td_target(b))
    noise = torch.randn((8, 2), generator=g)
    with torch.no_grad():
        next_a, log_prob = a.actor.sample(b.next_obs, noise[None])
        q = a.critic_target(b.next_obs, next_a)
    assert q.shape == (1, K, 8)
    soft = q.min(1, keepdim=True).values - 0.3 * log_prob[:, None]
    assert torch.allclose(y, b.reward[:, None] + b.discount[:, None] * soft, atol=1e-6)


def test_update_schedule_and_frozen_critic_in_actor_step():
    a = agent("ddpg")
    b = batch(B=16)
    critic_before = [p.clone() for p in a.critic.parameters()]
    target_before = [p.clone() for p in a.critic_target.parameters()]
    a.actor_step(b.obs)
    assert all(torch.equal(p, q) for p, q in zip(critic_before, a.critic.parameters()))
    assert all(p.grad is None for p in a.critic.parameters())
    a.update(lambda: b, step=3, n_updates=1)  # odd step: critic only, targets untouched
    assert all(torch.equal(p, q) for p, q in zip(target_before, a.critic_target.parameters()))
    metrics = a.update(lambda: b, step=4, n_updates=1)  # policy_frequency 2: actor + Polyak
    assert "actor_loss" in metrics
    assert not all(torch.equal(p, q) for p, q in zip(target_before, a.critic_target.parameters()))


def test_sac_takes_policy_frequency_actor_steps_and_polyaks_every_critic_step():
    a = agent("sac_s")
    calls = []
    original = a.actor_step
    a.actor_step = lambda obs: calls.append(1) or original(obs)
    b = batch(B=16)
    target_before = [p.clone() for p in a.critic_target.parameters()]
    a.update(lambda: b, step=3, n_updates=1)
    assert calls == [] and not all(torch.equal(p, q) for p, q in zip(target_before, a.critic_target.parameters()))
    a.update(lambda: b, step=4, n_updates=1)
    assert calls == [1, 1]


def test_population_update_equals_lone_updates():
    """Two members updated together match each member updated alone (summed losses, one Adam)."""
    pop = agent("td3", seeds=(1, 2))
    lone = agent("td3", seeds=(2,))
    b = batch(E=2, B=16)
    for step in range(4):
        pop.update(lambda: b, step, 1)
        lone.update(lambda: Batch(*(x[1:] for x in b)), step, 1)
    for p, q in zip(pop.parameters(), lone.parameters()):
        assert torch.allclose(p[1:], q, atol=1e-6)
