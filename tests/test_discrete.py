"""DQN and DoubleDQN: targets, n-step returns, stacked frames stored once, the Atari and MinAtar
pipelines, fractional update ratios, CartPole learning, and every algo × loss on MinAtar and Atari."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import torch
from torch import nn

from asymq import envs
from asymq.agents.dqn import DQNAgent
from asymq.buffer import Batch, ReplayBuffer
from asymq.config import compose
from asymq.envs import EnvSpec
from asymq.losses import MSE
from asymq.nets import QNetwork, set_precision
from asymq.checks import validate
from asymq.config import ConfigError, agent_kwargs
from asymq.rundir import population
from asymq.train import train

from conftest import summary, without_timing

CPU = torch.device("cpu")
GAMMA = 0.9


def dqn(target="max", **over):
    cfg = compose(["algo=dqn", "loss=mse", "env=cartpole"]).algo
    kwargs = {**agent_kwargs(cfg), **over, "target": target}
    spec = EnvSpec((4,), np.dtype("float32"), (), None, None, 3, 500)
    return DQNAgent(**kwargs, spec=spec, loss=MSE(), seeds=[1], device=CPU)


class Fixed(nn.Module):
    """A 'network' that returns hand-made Q values [E, 1, B, A] whatever the input."""

    def __init__(self, q: list[list[float]]) -> None:
        super().__init__()
        self.q = torch.tensor(q)[None, None]

    def forward(self, obs):
        return self.q


def test_dqn_takes_the_target_max_doubledqn_the_online_argmax():
    online, target = [[2.0, 0.0, 9.0], [1.0, 7.0, 0.0]], [[1.0, 5.0, 3.0], [4.0, 2.0, 6.0]]
    batch = Batch(
        torch.zeros(1, 2, 4),
        torch.zeros(1, 2, dtype=torch.long),
        torch.tensor([[1.0, 0.5]]),
        torch.zeros(1, 2, 4),
        torch.tensor([[0.9, 0.0]]),
    )
    for kind, expected in (("max", [1 + 0.9 * 5, 0.5]), ("double", [1 + 0.9 * 3, 0.5])):
        a = dqn(kind)
        a.critic, a.critic_target = Fixed(online), Fixed(target)
        assert torch.allclose(a.td_target(batch), torch.tensor([[expected]]))
    a = dqn()
    a.critic = Fixed(online)
    picked = a.q_values(batch._replace(action=torch.tensor([[2, 1]])))
    assert torch.equal(picked, torch.tensor([[[9.0, 7.0]]]))


def test_epsilon_schedule_and_target_copies():
    a = dqn(eps_start=1.0, eps_end=0.1, eps_decay_steps=100, eps_decay_begin=50, target_every=3)
    assert [a.epsilon(s) for s in (0, 50, 100, 150, 10**6)] == pytest.approx([1.0, 1.0, 0.55, 0.1, 0.1])
    before = [p.clone() for p in a.critic_target.parameters()]
    with torch.no_grad():
        for p in a.critic.parameters():
            p.add_(1.0)
    a.update_targets(), a.update_targets()
    assert all(torch.equal(p, q) for p, q in zip(before, a.critic_target.parameters()))
    a.update_targets()  # the third gradient step: a hard copy
    assert all(torch.equal(p, q) for p, q in zip(a.critic.parameters(), a.critic_target.parameters()))


def episode_buffer(episodes, capacity=100, frame_stack=1):
    """One stream; observations [episode, t]; rewards 2^t; ``episodes``: (length, 'term'|'trunc')."""
    shape = (frame_stack, 2) if frame_stack > 1 else (2,)
    buffer = ReplayBuffer(1, capacity, shape, (), CPU, act_dtype=torch.long, frame_stack=frame_stack)
    obs = lambda ep, t: np.broadcast_to(np.array([ep, t], float), shape)[None].copy()
    buffer.start(obs(0, 0))
    for ep, (length, end) in enumerate(episodes):
        for t in range(length):
            last = t == length - 1
            buffer.add(
                np.array([t]),
                np.array([2.0**t]),
                np.array([last and end == "term"]),
                obs(ep, t + 1),
                np.array([last]),
                obs(ep + 1, 0),
            )
    return buffer


def all_transitions(buffer, n_step):
    batch = buffer.sample(4000, [torch.Generator().manual_seed(0)], GAMMA, n_step)
    out = {}
    for i in range(batch.obs.shape[1]):
        ep, t = batch.obs[0, i].reshape(-1, 2)[-1].tolist()
        out[(int(ep), int(t))] = (
            batch.reward[0, i].item(),
            batch.discount[0, i].item(),
            *batch.next_obs[0, i].reshape(-1, 2)[-1].tolist(),
        )
    return out


def test_n_step_returns_stop_at_termination_and_truncation():
    g = GAMMA
    got = all_transitions(episode_buffer([(5, "term"), (4, "trunc"), (3, "term")]), n_step=3)
    assert len(got) == 12
    # inside an episode: three rewards, bootstrap from t+3 with γ³
    assert got[(0, 0)] == pytest.approx((1 + 2 * g + 4 * g**2, g**3, 0, 3))
    # a termination inside the window: the sum stops there and does not bootstrap
    assert got[(0, 3)] == pytest.approx((8 + 16 * g, 0.0, 0, 5))
    assert got[(0, 4)] == pytest.approx((16, 0.0, 0, 5))
    # a truncation inside the window: stop there, bootstrap from the true final observation
    assert got[(1, 2)] == pytest.approx((4 + 8 * g, g**2, 1, 4))
    assert got[(1, 3)] == pytest.approx((8, g, 1, 4))
    # the newest data cut the window short: bootstrap from the latest observation
    open_ended = episode_buffer([(5, "term")])
    open_ended.add(
        np.array([0]), np.array([1.0]), np.array([False]), np.array([[1, 1]]), np.array([False]), np.array([[2, 0]])
    )  # episode 1 has begun: one step so far
    assert all_transitions(open_ended, n_step=3)[(1, 0)] == pytest.approx((1, g, 1, 1))


def test_stacked_frames_are_stored_once_and_rebuilt_with_reset_padding():
    """Frames as FrameStackObservation gives them: the newest last, a new episode padded with its
    first frame; the buffer keeps one frame per row and rebuilds the same stacks."""
    buffer = ReplayBuffer(1, 1000, (4, 84, 84), (), CPU, obs_dtype=torch.uint8, act_dtype=torch.long, frame_stack=4)
    assert buffer.obs.shape == (1, 1000, 84, 84)  # one frame a row: 1M frames ≈ 7 GB, not 28+
    frames, stack, stacks = iter(range(1, 256)), [], {}

    def stacked(first):
        nonlocal stack
        f = np.full((84, 84), next(frames), np.uint8)
        stack = [f] * 4 if first else stack[1:] + [f]
        return np.stack(stack)[None]

    obs = stacked(True)
    buffer.start(obs)
    for t, end in enumerate([False] * 6 + [True] + [False] * 2 + [True] + [False] * 3):
        nxt = stacked(False)
        stacks[int(obs[0, -1, 0, 0])] = (obs[0], nxt[0])
        reset = stacked(True) if end else None
        buffer.add(np.array([t % 4]), np.array([1.0]), np.array([end]), nxt, np.array([end]), reset if end else nxt)
        obs = reset if end else nxt
    batch = buffer.sample(500, [torch.Generator().manual_seed(1)], GAMMA)
    assert batch.obs.shape == (1, 500, 4, 84, 84) and batch.obs.dtype == torch.uint8
    for o, n in zip(batch.obs[0], batch.next_obs[0]):
        want_o, want_n = stacks[int(o[-1, 0, 0])]
        assert np.array_equal(o.numpy(), want_o) and np.array_equal(n.numpy(), want_n)
    assert len({int(o[-1, 0, 0]) for o in batch.obs[0]}) == 13


def test_wrapping_drops_transitions_whose_stack_was_overwritten():
    buffer = episode_buffer([(30, "trunc")], capacity=12, frame_stack=4)
    batch = buffer.sample(2000, [torch.Generator().manual_seed(2)], GAMMA)
    stacks = batch.obs[0].reshape(2000, 4, 2)[:, :, 1]  # the t of each stacked frame
    assert (stacks[:, 1:] - stacks[:, :-1] == 1).all()  # every stack is four consecutive frames


def test_atari_pipeline_frames_lives_and_rewards():
    cfg = compose(["algo=dqn", "env=atari_breakout"]).env
    env = envs.make(cfg, train=True)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (4, 84, 84) and obs.dtype == np.uint8
    ale = env.unwrapped.ale
    lives, rewards, terminated = ale.lives(), set(), False
    rng = np.random.default_rng(0)
    for _ in range(3000):
        obs, r, terminated, truncated, _ = env.step(int(rng.integers(4)))
        rewards.add(float(r))
        if terminated:
            break
    assert terminated and 0 < ale.lives() < lives  # a lost life ends the agent's episode ...
    frame = ale.getEpisodeFrameNumber()
    env.reset()
    assert ale.getEpisodeFrameNumber() > frame  # ... but the game goes on (no real reset)
    assert rewards <= {-1.0, 0.0, 1.0}
    names = []
    wrapper = env
    while hasattr(wrapper, "env"):
        names.append(type(wrapper).__name__)
        wrapper = wrapper.env
    assert (
        names[:5]
        == ["FrameStackObservation", "TransformReward", "FireReset", "EpisodicLife", "RecordEpisodeStatistics"]
        and "AtariPreprocessing" in names
    )
    evaluation = envs.make(compose(["algo=dqn", "env=atari_space_invaders"]).env, train=False)
    evaluation.reset(seed=0)
    seen = set()
    for _ in range(400):
        _, r, terminated, truncated, _ = evaluation.step(1)  # FIRE
        seen.add(float(r))
        if terminated or truncated:
            break
    assert max(seen) > 1  # unclipped game scores while evaluating


def test_minatar_observations_and_seaquest_cap():
    spec = envs.spec_of(compose(["algo=dqn", "env=minatar_breakout"]).env)
    assert spec.obs_shape == (10, 10, 4) and spec.obs_dtype == np.bool_ and spec.n_actions == 6
    seaquest = envs.make(compose(["algo=dqn", "env=minatar_seaquest"]).env)
    limits = []
    wrapper = seaquest
    while hasattr(wrapper, "env"):
        if isinstance(wrapper, __import__("gymnasium").wrappers.TimeLimit):
            limits.append(wrapper._max_episode_steps)
        wrapper = wrapper.env
    assert 10000 in limits


def test_paper_temperatures_and_family_defaults():
    for env, T in (
        ("minatar_asterix", 1),
        ("minatar_breakout", 20),
        ("atari_riverraid", 100),
        ("atari_beam_rider", 20),
    ):
        assert compose(["algo=dqn", "loss=smse", f"env={env}"]).loss.T == T
    assert compose(["algo=dqn", "loss=smse", "env=atari_breakout", "loss.T=5"]).loss.T == 5
    m, a = compose(["algo=dqn", "env=minatar_breakout"]), compose(["algo=double_dqn", "env=atari_breakout"])
    assert (m.algo.optimizer, m.algo.lr, m.algo.learning_starts, m.algo.target_every, m.algo.n_step) == (
        "rmsprop",
        2.5e-4,
        5000,
        1000,
        1,
    )
    assert (m.total_steps, m.algo.buffer_size, m.algo.eps_end, m.algo.eps_decay_begin) == (
        5_000_000,
        100_000,
        0.1,
        5000,
    )
    assert (a.algo.target, a.algo.optimizer, a.algo.lr, a.algo.n_step, a.algo.target_every, a.algo.utd) == (
        "double",
        "adam",
        1e-4,
        3,
        500,
        0.1,
    )
    assert (a.env.num_envs, a.total_steps, a.algo.eps_end, a.algo.eps_decay_steps, a.env.eval_epsilon) == (
        10,
        10_000_000,
        0.05,
        1_000_000,
        0.005,
    )
    assert compose(["algo=dqn", "env=minatar_breakout", "algo.lr=1e-3"]).algo.lr == 1e-3
    # evaluation as the code the paper ran: Tianshou tests 10 episodes per 100k-step epoch on raw frames;
    # CleanRL's DQN (MinAtar) evaluates 10 episodes at ε = 0.05
    assert (a.eval_every, a.eval_episodes, a.algo.obs_scale) == (100_000, 10, 1.0)
    assert (m.eval_every, m.eval_episodes, m.env.eval_epsilon) == (100_000, 10, 0.05)
    assert compose(["env=hopper"]).eval_every == 5000


@pytest.mark.parametrize(
    "overrides, words",
    [
        (["algo=dqn", "env=hopper"], "algo=dqn needs discrete actions but env=hopper has continuous ones"),
        (["algo=td3", "env=atari_breakout"], "the discrete algos (double_dqn, dqn) fit atari_*, cartpole, minatar_*"),
        (["algo=dqn", "env=atari_breakout", "total_steps=1205"], "must be a multiple of env.num_envs (10)"),
        (["algo=dqn", "env=cartpole", "algo.target=min"], "algo.target must be one of max, double"),
    ],
)
def test_bad_discrete_settings_name_the_fix(overrides, words):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(").replace(")", r"\)").replace("*", r"\*")):
        validate(compose(overrides))


def test_fractional_updates_per_env_step_over_several_envs(tmp_run, monkeypatch):
    counts = []
    original = DQNAgent.critic_step
    monkeypatch.setattr(DQNAgent, "critic_step", lambda self, b, step: counts.append(step) or original(self, b, step))
    cfg = compose(
        [
            "algo=dqn",
            "env=cartpole",
            "env.num_envs=4",
            "algo.utd=0.1",
            "total_steps=1000",
            "algo.learning_starts=200",
            "eval_every=1000",
            "eval_episodes=1",
            "log_every=100",
        ]
    )
    train(population([cfg], [tmp_run]))
    assert len(counts) == pytest.approx((1000 - 204) * 0.1, abs=1)  # 1 update per 10 env steps over 4 envs
    df = pd.read_csv(tmp_run / "train.csv")
    assert list(df.step) == list(range(100, 1001, 100))


@pytest.mark.slow
def test_dqn_learns_cartpole(tmp_run):
    """DQN+MSE (CleanRL's CartPole settings, shortened: learning_starts 1000, ε decay over 8000
    steps, 1 update per 4 steps) passes the 'solved' bar of 195 within 20,000 steps: its best
    evaluation (every 5000 steps, 5 episodes; seed 1 scores 50, 293, 300, 314)."""
    cfg = compose(
        [
            "algo=dqn",
            "loss=mse",
            "env=cartpole",
            "total_steps=20000",
            "algo.learning_starts=1000",
            "algo.eps_decay_steps=8000",
            "algo.utd=0.25",
            "eval_every=5000",
            "eval_episodes=5",
        ]
    )
    train(population([cfg], [tmp_run]))
    best = summary(tmp_run)["best_eval_return"]
    assert best > 195, f"DQN reached only {best:.0f}"


SMOKE = {
    "minatar_breakout": ["total_steps=600", "algo.learning_starts=300"],
    "atari_breakout": [
        "env.num_envs=2",
        "total_steps=200",
        "algo.learning_starts=100",
        "algo.batch_size=8",
        "env.max_episode_steps=2000",
    ],
}


FAST_SMOKE = {("minatar_breakout", "dqn", "smse"), ("atari_breakout", "double_dqn", "l2")}  # one run a pipeline


@pytest.mark.parametrize(
    "env, algo, loss",
    [
        c if c in FAST_SMOKE else pytest.param(*c, marks=pytest.mark.slow)
        for c in (
            (e, a, loss)
            for e in sorted(SMOKE)
            for a in ("dqn", "double_dqn")
            for loss in ("mse", "smse", "smse_star", "l1", "l2")
        )
    ],
)
def test_every_discrete_algo_and_loss_runs(env, algo, loss, tmp_run):
    cfg = compose(
        [
            f"algo={algo}",
            f"loss={loss}",
            f"env={env}",
            *SMOKE[env],
            "eval_every=100000",
            "eval_episodes=1",
            "log_every=100",
        ]
    )
    [final] = train(population([cfg], [tmp_run]))
    s = summary(tmp_run)
    assert final is not None and math.isfinite(final) and s["status"] == "finished"
    last = pd.read_csv(tmp_run / "train.csv").iloc[-1]
    assert math.isfinite(last.critic_loss) and math.isnan(last.actor_loss)
    assert s["flops_per_env_step"]["counted_critic"] > 0


def test_fire_reset_presses_fire_once_after_each_reset():
    import gymnasium as gym

    class Recorder(gym.Env):
        observation_space, action_space = gym.spaces.Discrete(1), gym.spaces.Discrete(4)

        def __init__(self):
            self.actions = []

        def reset(self, seed=None, options=None):
            self.actions.append("reset")
            return 0, {}

        def step(self, action):
            self.actions.append(int(action))
            return 0, 0.0, False, False, {}

    inner = Recorder()
    env = envs.FireReset(inner)
    env.reset()
    env.step(3)
    env.reset()
    assert inner.actions == ["reset", 1, 3, "reset", 1]


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
@pytest.mark.parametrize("torso, shape", [("minatar", (10, 10, 4)), ("nature", (4, 84, 84))])
def test_a_conv_population_member_is_its_lone_network_bit_for_bit(torso, shape, precision):
    """Member 1 of a 3-member Q-network computes what its lone network computes, forward and
    backward, to the bit: each member convolves alone. (One grouped convolution over the members
    would take other kernels: at fp32 MinAtar's outputs differ then by 3e-8, the Nature CNN's by
    3e-6; at bf16, emulated on the AMD EPYC, they match even so.)"""
    torch.manual_seed(0)
    pop = QNetwork(3, shape, 6, torso, [], [torch.Generator().manual_seed(s) for s in (1, 2, 3)])
    lone = QNetwork(1, shape, 6, torso, [], [torch.Generator().manual_seed(2)])
    with torch.no_grad():
        for p, q in zip(pop.parameters(), lone.parameters()):
            q.copy_(p[1:2])
    if precision == "bf16":
        set_precision(pop, "bf16")
        set_precision(lone, "bf16")
    obs = (
        torch.rand(3, 16, *shape) > 0.7
        if torso == "minatar"
        else torch.randint(0, 256, (3, 16, *shape), dtype=torch.uint8)
    )
    q_pop, q_lone = pop(obs), lone(obs[1:2])
    (q_pop**2).sum().backward()
    (q_lone**2).sum().backward()
    assert torch.equal(q_pop[1:2], q_lone)
    for (name, p), q in zip(pop.named_parameters(), lone.parameters()):
        assert torch.equal(p.grad[1:2], q.grad), name
    assert not torch.equal(q_pop[0], q_pop[1])  # the members do differ


@pytest.mark.slow
def test_packed_minatar_dqn_member_matches_its_lone_run(tmp_path):
    """End to end on MinAtar (conv torso, RMSprop): a member of a population of two, differing in
    seed and T, writes its lone run's train.csv, eval.csv and weights exactly."""

    def cfg(seed, T):
        return compose(
            [
                "algo=dqn",
                "env=minatar_breakout",
                "loss=smse",
                f"loss.T={T}",
                f"seed={seed}",
                "total_steps=800",
                "algo.learning_starts=300",
                "eval_every=400",
                "eval_episodes=2",
                "log_every=200",
                "device=cpu",
            ]
        )

    pop = [tmp_path / "pop1", tmp_path / "pop2"]
    train(population([cfg(1, 20), cfg(2, 5)], pop))
    train(population([cfg(2, 5)], [tmp_path / "lone"]))
    for name in ("train.csv", "eval.csv"):
        pd.testing.assert_frame_equal(
            without_timing(pop[1] / name), without_timing(tmp_path / "lone" / name), rtol=0, atol=0
        )
    ours, lone = (torch.load(d / "model.pt", weights_only=True) for d in (pop[1], tmp_path / "lone"))
    assert all(torch.equal(ours[k], lone[k]) for k in lone)
