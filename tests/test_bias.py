"""Estimation bias (paper Algorithm 2): closed-form Q on a hand-made env, returns-to-go, MuJoCo
state restore, independence from training, the on-trajectory fallback, resume."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch
from conftest import short_cfg, summary, without_timing
from omegaconf import OmegaConf

from asymq import checkpoint
from asymq.bias import BiasMeter, Measured, returns_to_go
from asymq.envs import get_state, set_state
from asymq.config import compose
from asymq.checks import validate
from asymq.config import ConfigError
from asymq.rundir import population
from asymq.train import train
from asymq.trainer import Trainer

GAMMA, END = 0.9, 10


class Crash(Exception):
    pass


class Line(gym.Env):
    """x' = x + 1 and reward 1 + a (a in [-1, 1]); the episode terminates when x reaches 10. Under
    the policy a = 0 that makes Q(x, a) = a + Σ_{t<n} γ^t with n = min(10 − x, horizon): no
    bootstrap after the termination, the sum cut at the horizon."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.state = np.array([float(self.np_random.integers(0, 5))])
        return self.state.astype(np.float32), {}

    def step(self, action):
        self.state = self.state + 1
        return self.state.astype(np.float32), 1.0 + float(action[0]), bool(self.state[0] >= END), False, {}


def true_q(x, a, horizon, bonus=0.0):
    """Q of the policy a = 0 on Line: soft when every later action earns ``bonus``."""
    n = np.minimum(END - x, horizon)
    later = GAMMA * (1 - GAMMA ** (n - 1)) / (1 - GAMMA)
    return a + 1 + (1 + bonus) * later


class Oracle(Measured):
    """An 'agent' whose critics are the true Q plus fixed offsets; it acts with a = 0."""

    discrete, device = False, torch.device("cpu")
    gamma, eval_epsilon = GAMMA, 0.0
    act_low, act_high, act_scale = torch.tensor([-1.0]), torch.tensor([1.0]), torch.tensor([1.0])

    def __init__(self, offsets, horizon, bonus=None):
        self.offsets, self.horizon, self.bonus = offsets, horizon, bonus
        self.stochastic_policy = bonus is not None

    def greedy(self, obs):
        return torch.zeros(*obs.shape[:-1], 1)

    def value_policy(self, obs, gens):
        bonus = None if self.bonus is None else torch.full(obs.shape[:-1], self.bonus)
        return self.greedy(obs), bonus

    def critic_values(self, obs, action):
        q = true_q(obs[..., 0].double().numpy(), action[..., 0].double().numpy(), self.horizon, self.bonus or 0.0)
        return torch.stack([torch.as_tensor(q) + o for o in self.offsets], 1)  # [E, K, n]


def meter(horizon, members=1, **bias):
    cfg = OmegaConf.create(
        {
            "total_steps": 1000,
            "env": {"family": "classic", "num_envs": 1},
            "bias": {
                "points": 1,
                "source": "fresh",
                "noise": 0.5,
                "transitions": 300,
                "pairs": 200,
                "horizon": horizon,
                "rollouts": 3,
                "envs": 16,
                **bias,
            },
        }
    )
    return BiasMeter(cfg, list(range(1, members + 1)), make_env=Line, family="classic")


@pytest.mark.parametrize("offsets, bias, bias_min", [((1.0, 3.0), 2.0, 1.0), ((-4.0,), -4.0, -4.0)])
def test_bias_of_a_known_q(offsets, bias, bias_min):
    """Q_pred − Q_true comes out as the critics' offsets: sign and magnitude, mean and min over
    critics, with terminations inside the horizon and sums cut at it."""
    m = meter(horizon=4)
    [row] = m.measure(Oracle(offsets, horizon=4), point=1)
    assert row["bias_mean"] == pytest.approx(bias, abs=1e-9) and row["bias_std"] == pytest.approx(0, abs=1e-9)
    assert row["bias_min_mean"] == pytest.approx(bias_min, abs=1e-9)
    assert row["bias_over_mean_abs"] == pytest.approx(bias / abs(row["q_true_mean"]))
    assert row["pairs"] == 200 and row["rollouts"] == 1 and row["method"] == "restore"  # deterministic: one rollout


def test_normalised_bias_divides_each_pair_by_its_own_return_floored_at_10():
    """REDQ's bias_utils: mean over pairs of (Q_pred − Q_true) / max(|Q_true|, 10); the pooled
    mean(bias) / mean(|Q_true|) stays as bias_over_mean_abs."""
    q_true = np.array([5.0, -20.0, 100.0])
    q_pred = np.array([[7.0, -10.0, 150.0]])  # biases 2, 10, 50
    row = meter(horizon=4)._row(q_pred, q_true, rollouts=1, cost=0.0, sim_steps=0)
    per_pair = np.array([2 / 10, 10 / 20, 50 / 100])
    assert row["normalised_bias"] == pytest.approx(per_pair.mean())
    assert row["normalised_bias_std"] == pytest.approx(per_pair.std())
    assert row["bias_over_mean_abs"] == pytest.approx((62 / 3) / (125 / 3))


def test_soft_returns_add_the_entropy_bonus_and_average_rollouts():
    """For SAC the Monte-Carlo return is soft: every action after the first adds −α log π."""
    m = meter(horizon=20, members=2)
    rows = m.measure(Oracle((0.0,), horizon=20, bonus=0.5), point=1)
    for row in rows:
        assert row["bias_mean"] == pytest.approx(0, abs=1e-9) and row["rollouts"] == 3
    hard = meter(horizon=20).measure(Oracle((0.0,), horizon=20), point=1)[0]
    assert hard["bias_mean"] == pytest.approx(0, abs=1e-9) and hard["q_true_mean"] < rows[0]["q_true_mean"]


def test_returns_to_go_stop_at_episode_ends_and_the_horizon():
    r = np.array([1.0, 2.0, 4.0, 8.0, 16.0, 32.0])
    end = np.array([False, True, False, False, False, False])
    G, complete = returns_to_go(r, end, 0.5, horizon=3)
    assert G.tolist() == [1 + 0.5 * 2, 2, 4 + 0.5 * 8 + 0.25 * 16, 8 + 0.5 * 16 + 0.25 * 32, 16 + 0.5 * 32, 32]
    assert complete.tolist() == [True, True, True, True, False, False]  # the last two ran off the record


@pytest.mark.parametrize("env_id", ["Hopper-v4", "Ant-v4"])
def test_mujoco_state_restores_the_trajectory(env_id):
    """The saved simulator state puts another simulator back on the same trajectory, contacts
    included: the same actions give the same observations and rewards. (The first reward after a
    restore may differ by ~1e-4: gymnasium's Ant reads body positions that mj_step leaves one
    sub-step stale, and the restore makes them current.)"""
    env, other = gym.make(env_id), gym.make(env_id)
    env.reset(seed=1), other.reset(seed=2)
    rng = np.random.default_rng(0)
    act = lambda: rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
    for _ in range(10):
        env.step(act())
    state, actions = get_state(env), [act() for _ in range(30)]
    first = [env.unwrapped.step(a)[:2] for a in actions]
    set_state(other, state)
    again = [other.unwrapped.step(a)[:2] for a in actions]
    assert all(np.array_equal(o1, o2) for (o1, _), (o2, _) in zip(first, again))
    assert first[0][1] == pytest.approx(again[0][1], abs=1e-3) and [r for _, r in first[1:]] == [
        r for _, r in again[1:]
    ]


BIAS = ["bias.points=2", "bias.transitions=100", "bias.pairs=30", "bias.horizon=40", "bias.envs=30"]


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ddpg", "sac_s"])
def test_measuring_changes_no_training_result(algo, tmp_path):
    """The measurement has its own random streams and envs: train.csv and eval.csv are the same
    with it on or off; bias.csv has one row per point."""
    off, on = tmp_path / "off", tmp_path / "on"
    train(population([short_cfg(f"algo={algo}")], [off]))
    train(population([short_cfg(f"algo={algo}", *BIAS)], [on]))
    for name in ("train.csv", "eval.csv"):
        pd.testing.assert_frame_equal(without_timing(off / name), without_timing(on / name))
    assert not (off / "bias.csv").exists()
    df = pd.read_csv(on / "bias.csv")
    assert list(df.step) == [250, 500] and (df.pairs == 30).all() and df.bias_mean.notna().all()
    assert (df.rollouts == (3 if algo == "sac_s" else 1)).all()


@pytest.mark.slow
def test_games_without_restorable_state_fall_back_to_their_own_play(tmp_path):
    cfg = compose(
        [
            "algo=dqn",
            "env=minatar_breakout",
            "total_steps=400",
            "algo.learning_starts=100",
            "eval_every=400",
            "eval_episodes=1",
            "log_every=200",
            "checkpoint_every=100000",
            "bias.points=1",
            "bias.transitions=400",
            "bias.pairs=50",
            "bias.horizon=20",
        ]
    )
    train(population([cfg], [tmp_path / "run"]))
    [row] = pd.read_csv(tmp_path / "run" / "bias.csv").to_dict("records")
    assert row["method"] == "on_trajectory" and 0 < row["pairs"] <= 50 and np.isfinite(row["bias_mean"])


@pytest.mark.slow
def test_replay_source_keeps_its_sample_across_a_resume(tmp_run, monkeypatch):
    """bias.source=replay samples the training transitions; the sample is in the checkpoint, and a
    resumed run writes every bias.csv step once."""
    cfg = short_cfg("bias.source=replay", "checkpoint_every=300", "total_steps=600", *BIAS[1:], "bias.points=3")
    saved = {}
    original = Trainer.save_checkpoint

    def save_then_crash(self):
        original(self)
        saved["items"] = [it[2].copy() for it in self.bias.reservoir.items[0]]
        raise Crash

    monkeypatch.setattr(Trainer, "save_checkpoint", save_then_crash)
    with pytest.raises(Crash):
        train(population([cfg], [tmp_run]))
    monkeypatch.setattr(Trainer, "save_checkpoint", original)
    assert "bias" in checkpoint.load(tmp_run / checkpoint.FILE)
    loaded = {}
    original_load = Trainer.load_checkpoints

    def load_and_look(self, states):
        original_load(self, states)
        loaded["items"] = [it[2] for it in self.bias.reservoir.items[0]]

    monkeypatch.setattr(Trainer, "load_checkpoints", load_and_look)
    train(population([cfg], [tmp_run]))
    assert len(saved["items"]) == 30 and all(np.array_equal(a, b) for a, b in zip(saved["items"], loaded["items"]))
    assert list(pd.read_csv(tmp_run / "bias.csv").step) == [200, 400, 600]
    assert summary(tmp_run)["status"] == "finished"


@pytest.mark.parametrize(
    "override, words",
    [
        ("bias.points=-1", "bias.points must be a whole number >= 0"),
        ("bias.source=buffer", "bias.source must be fresh or replay"),
        ("bias.points=9999", "lower bias.points"),
    ],
)
def test_bad_bias_settings_fail_with_the_fix(override, words):
    with pytest.raises(ConfigError, match=words):
        validate(short_cfg(override))


@pytest.mark.slow
def test_a_population_member_measures_what_its_lone_run_does(tmp_path):
    """Each member explores, samples and rolls out from its own streams and simulators: its
    bias.csv equals its lone run's (SAC: sampled rollouts)."""
    cfgs = [short_cfg("algo=sac_s", f"seed={s}", f"loss.T={T}", *BIAS) for s, T in ((1, 3.0), (2, 20.0))]
    train(population(cfgs, [tmp_path / "p0", tmp_path / "p1"]))
    train(population([cfgs[1]], [tmp_path / "lone"]))
    drop = ["time", "cost_s"]
    pd.testing.assert_frame_equal(
        pd.read_csv(tmp_path / "p1" / "bias.csv").drop(columns=drop),
        pd.read_csv(tmp_path / "lone" / "bias.csv").drop(columns=drop),
    )


def test_dqn_on_cartpole_restores_the_classic_state(tmp_path):
    cfg = compose(
        [
            "algo=dqn",
            "env=cartpole",
            "total_steps=600",
            "algo.learning_starts=200",
            "eval_every=600",
            "eval_episodes=1",
            "checkpoint_every=100000",
            *BIAS,
        ]
    )
    train(population([cfg], [tmp_path / "run"]))
    df = pd.read_csv(tmp_path / "run" / "bias.csv")
    assert (df.method == "restore").all() and (df.rollouts == 1).all() and (df.q_true_mean > 0).all()
