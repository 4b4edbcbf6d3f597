"""AVG and REDQ: N critics as one batched ensemble, random-subset targets, G critic updates per
env step, FLOPs in summary.json."""

from __future__ import annotations

import math

import pytest
import torch
from torch import nn

from asymq import seeding
from asymq.agents.sac import SACAgent
from asymq.config import compose
from asymq.losses import MSE
from asymq.nets import QEnsemble
from asymq.checks import validate
from asymq.config import ConfigError, agent_kwargs
from asymq.rundir import population
from asymq.train import train

from conftest import SMALL_NETS, short_cfg, summary
from test_agents import CPU, SPEC, batch, rewound

SMALL = [SMALL_NETS]


def ensemble(algo="redq", seeds=(1,), **over):
    cfg = compose([f"algo={algo}", "loss=mse", "env=pendulum"]).algo
    kwargs = {**agent_kwargs(cfg), **over, "hidden": [32, 32]}
    return SACAgent(**kwargs, spec=SPEC, loss=MSE(), seeds=list(seeds), device=CPU)


def test_ensemble_equals_separate_mlps_with_the_same_weights():
    q = QEnsemble(2, 10, 3, 2, [16, 16], seeding.generators([1, 2], "init"))
    obs, act = torch.randn(2, 7, 3), torch.randn(2, 7, 2)
    out = q(obs, act)
    assert out.shape == (2, 10, 7)
    for e in range(2):
        for k in range(10):
            layers = []
            for i, layer in enumerate(q.net.layers):
                lin = nn.Linear(*layer.weight.shape[2:])
                with torch.no_grad():
                    lin.weight.copy_(layer.weight[e, k].T)
                    lin.bias.copy_(layer.bias[e, k, 0])
                layers += [lin, nn.ReLU()] if i < len(q.net.layers) - 1 else [lin]
            mlp = nn.Sequential(*layers)
            assert torch.allclose(out[e, k], mlp(torch.cat([obs[e], act[e]], -1)).squeeze(-1), atol=1e-6)


def test_subset_forward_is_the_subset_of_the_full_forward():
    q = QEnsemble(2, 10, 3, 2, [16], seeding.generators([1, 2], "init"))
    obs, act = torch.randn(2, 5, 3), torch.randn(2, 5, 2)
    subset = torch.tensor([[7, 2], [0, 9]])
    assert torch.allclose(q(obs, act, subset), q(obs, act)[torch.arange(2)[:, None], subset], atol=1e-6)


def test_subsets_hold_m_distinct_critics_change_between_updates_and_are_per_member():
    pop, lone = ensemble(seeds=(1, 2)), ensemble(seeds=(2,))
    draws = [pop.draw_subsets() for _ in range(30)]
    lone_draws = [lone.draw_subsets() for _ in range(30)]
    for d, ld in zip(draws, lone_draws):
        assert d.shape == (2, 2) and (d[:, 0] != d[:, 1]).all() and ((0 <= d) & (d < 10)).all()
        assert torch.equal(d[1:], ld)
    assert len({tuple(d[0].tolist()) for d in draws}) > 10


def test_redq_target_is_subset_min_minus_the_entropy_term():
    a = ensemble("redq")
    with torch.no_grad():
        a.log_alpha.fill_(math.log(0.2))
    b = batch()
    y, g = rewound(a, lambda: a.td_target(b))
    subset = torch.randperm(10, generator=g)[:2]
    noise = torch.randn((8, 2), generator=g)
    with torch.no_grad():
        next_a, log_prob = a.actor.sample(b.next_obs, noise[None])
        q_all = a.critic_target(b.next_obs, next_a)
    target_q = q_all[:, subset].min(1, keepdim=True).values - 0.2 * log_prob[:, None]
    assert torch.allclose(y, b.reward[:, None] + b.discount[:, None] * target_q, atol=1e-6)
    assert not torch.allclose(q_all[:, subset].min(1).values, q_all.min(1).values)  # not the min over all N


def test_avg_target_is_the_mean_of_all_critics():
    a = ensemble("avg")
    b = batch()
    y, g = rewound(a, lambda: a.td_target(b))
    noise = torch.randn((8, 2), generator=g)
    with torch.no_grad():
        next_a, log_prob = a.actor.sample(b.next_obs, noise[None])
        q = a.critic_target(b.next_obs, next_a).mean(1, keepdim=True) - a.alpha * log_prob[:, None]
    assert torch.allclose(y, b.reward[:, None] + b.discount[:, None] * q, atol=1e-6)


def test_policy_uses_the_mean_of_all_online_critics():
    a = ensemble("redq")
    obs = batch().obs
    (loss, _), g = rewound(a, lambda: a.policy_loss(obs))
    noise = torch.randn((8, 2), generator=g)
    action, log_prob = a.actor.sample(obs, noise[None])
    expected = (a.alpha[:, None] * log_prob - a.critic(obs, action).mean(1)).mean(-1)
    assert torch.allclose(loss, expected, atol=1e-6)


def test_g_critic_updates_with_polyak_each_then_one_policy_update_per_env_step(monkeypatch):
    a = ensemble("redq")
    calls = []
    for name in ("critic_step", "actor_step", "update_targets"):
        original = getattr(a, name)
        monkeypatch.setattr(a, name, lambda *args, _o=original, _n=name: calls.append(_n) or _o(*args))
    b = batch(B=16)
    a.update(lambda: b, step=7, n_updates=20)
    assert calls == ["critic_step", "update_targets"] * 20 + ["actor_step"]


def test_trainer_gives_utd_critic_updates_per_env_step(tmp_run, monkeypatch):
    counts = []
    original = SACAgent.critic_step
    monkeypatch.setattr(SACAgent, "critic_step", lambda self, b, step: counts.append(step) or original(self, b, step))
    train(population([short_cfg("algo=redq", "algo.utd=3", "total_steps=260", *SMALL)], [tmp_run]))
    assert counts == [t for t in range(201, 260) for _ in range(3)]


@pytest.mark.slow
@pytest.mark.parametrize("loss", ["mse", "smse", "smse_star", "l1", "l2"])
@pytest.mark.parametrize("algo", ["avg", "redq"])
def test_short_runs_with_every_loss(algo, loss, tmp_run):
    [final] = train(
        population([short_cfg(f"algo={algo}", f"loss={loss}", "algo.utd=2", "total_steps=400", *SMALL)], [tmp_run])
    )
    assert final is not None and summary(tmp_run)["status"] == "finished"


def test_flops_in_summary_give_table5s_ratio(tmp_path):
    runs = {}
    for algo, extra in (("redq", ["algo.utd=20"]), ("sac_s", [])):
        d = tmp_path / algo
        train(population([short_cfg(f"algo={algo}", "total_steps=205", *extra, *SMALL)], [d]))
        runs[algo] = summary(d)["flops_per_env_step"]
    redq, sac = runs["redq"], runs["sac_s"]
    assert (redq["G"], redq["M"], redq["N"]) == (20, 2, 10) and (sac["G"], sac["M"], sac["N"]) == (1, 1, 1)
    assert redq["paper_estimate"] / sac["paper_estimate"] == pytest.approx(1480 / 9)  # about 164
    assert redq["counted_total"] / sac["counted_total"] > 50  # measured, not estimated
    assert redq["counted_critic"] > 0 and redq["counted_policy"] > 0


@pytest.mark.slow
def test_redq_learns_pendulum(tmp_run):
    """REDQ (N=10, M=2, G=5, 64-64 networks to keep the test short) passes −400 on Pendulum-v1
    within 3000 steps (1000 of them random): its best evaluation (every 500 steps, 5 episodes).
    On the AMD EPYC VM seeds 1-3 score −171, −124 and −225; G=10 scores −166 on seed 1 for 1.75× the
    CPU time (145 s against 83 s)."""
    cfg = short_cfg(
        "algo=redq",
        "loss=mse",
        "total_steps=3000",
        "algo.learning_starts=1000",
        "algo.utd=5",
        "eval_every=500",
        "eval_episodes=5",
        "log_every=1000",
        *SMALL,
    )
    train(population([cfg], [tmp_run]))
    best = summary(tmp_run)["best_eval_return"]
    assert best > -400, f"REDQ reached only {best:.0f}"


@pytest.mark.parametrize(
    "overrides, words",
    [
        (["algo.num_min=11"], "algo.num_min must be a whole number from 1 to algo.num_critics (10)"),
        (["algo.num_min=0"], "algo.num_min"),
        (["algo.utd=0"], "algo.utd"),
        (["algo.num_critics=0"], "algo.num_critics must be >= 1"),
    ],
)
def test_bad_ensemble_settings_name_the_fix(overrides, words):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(").replace(")", r"\)")):
        validate(compose(["algo=redq", *overrides]))
