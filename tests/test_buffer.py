"""Tier 1: replay-buffer semantics (termination vs truncation, episode boundaries, wrap-around,
member independence, memory)."""

import numpy as np
import pytest
import torch

from asymq import checkpoint
from asymq.buffer import ReplayBuffer

CPU = torch.device("cpu")


def gens(*seeds):
    return [torch.Generator().manual_seed(s) for s in seeds]


def fill(buffer, episodes, members=1):
    """Write episodes whose observations encode (episode id, time) so every sampled transition can
    be checked; ``episodes`` is a list of (length, how it ends) with 'term' or 'trunc'."""
    E = members
    ep = [0] * E
    step = [0] * E
    plan = [list(episodes) for _ in range(E)]
    for e in range(E):  # member e's episodes are shifted so members differ
        plan[e] = plan[e][e:] + plan[e][:e]
    buffer.start(np.array([[ep[e], 0.0] for e in range(E)]))
    while any(plan):
        action, reward, term, nxt, done, reset = [], [], [], [], [], []
        for e in range(E):
            length, end = plan[e][0] if plan[e] else (10**9, "")
            step[e] += 1
            finished = step[e] == length
            action.append([ep[e] * 1000.0 + step[e] - 1])
            reward.append(float(step[e]))
            term.append(finished and end == "term")
            nxt.append([ep[e], float(step[e])])
            done.append(finished)
            if finished:
                plan[e].pop(0)
                ep[e] += 1
                step[e] = 0
            reset.append([ep[e], 0.0])
        buffer.add(np.array(action), np.array(reward), np.array(term), np.array(nxt), np.array(done), np.array(reset))


def check_transitions(batch):
    obs, nxt = batch.obs.numpy(), batch.next_obs.numpy()
    assert (obs[..., 0] == nxt[..., 0]).all(), "a transition joins two episodes"
    assert (nxt[..., 1] == obs[..., 1] + 1).all()
    assert (batch.action[..., 0].numpy() == obs[..., 0] * 1000 + obs[..., 1]).all()
    assert (batch.reward.numpy() == nxt[..., 1]).all()


def test_termination_does_not_bootstrap_truncation_does():
    buffer = ReplayBuffer(1, 100, (2,), (1,), CPU)
    fill(buffer, [(3, "term"), (4, "trunc"), (2, "term")])
    assert len(buffer) == 9
    batch = buffer.sample(500, gens(0), 0.99)
    check_transitions(batch)
    obs, nxt, term = batch.obs.numpy()[0], batch.next_obs.numpy()[0], batch.discount.numpy()[0] == 0
    last = {0: 3, 1: 4, 2: 2}
    ends = np.array([nxt[i, 1] == last[int(obs[i, 0])] for i in range(len(obs))])
    kinds = np.array([int(o) for o in obs[:, 0]])
    assert (term[ends & (kinds != 1)] == 1).all()  # terminations: no bootstrap
    assert (term[ends & (kinds == 1)] == 0).all()  # truncation: bootstraps ...
    assert (nxt[ends & (kinds == 1), 1] == 4).all()  # ... from the true final observation
    assert (term[~ends] == 0).all()
    assert set(kinds) == {0, 1, 2}


def test_sampling_is_uniform_over_transitions():
    buffer = ReplayBuffer(1, 100, (2,), (1,), CPU)
    fill(buffer, [(1, "term")] * 5 + [(5, "trunc")])  # final rows are many here: must never be drawn
    batch = buffer.sample(20000, gens(1), 0.99)
    check_transitions(batch)
    keys = batch.obs.numpy()[0, :, 0] * 10 + batch.obs.numpy()[0, :, 1]
    _, counts = np.unique(keys, return_counts=True)
    assert len(counts) == 10
    assert counts.min() > 0.8 * 2000 and counts.max() < 1.2 * 2000


def test_wrap_around_keeps_only_whole_recent_transitions():
    buffer = ReplayBuffer(1, 17, (2,), (1,), CPU)
    fill(buffer, [(4, "term"), (7, "trunc"), (3, "term"), (6, "term"), (5, "trunc")])
    assert len(buffer) <= 16
    batch = buffer.sample(2000, gens(2), 0.99)
    check_transitions(batch)
    assert batch.obs[..., 0].min() >= 2  # the oldest episodes were overwritten
    assert torch.isin(torch.tensor([4.0]), batch.obs[..., 0])  # the newest episode is there


def test_members_are_independent():
    pair = ReplayBuffer(2, 50, (2,), (1,), CPU)
    fill(pair, [(3, "term"), (5, "trunc"), (4, "term")], members=2)
    lone = ReplayBuffer(1, 50, (2,), (1,), CPU)
    fill(lone, [(3, "term"), (5, "trunc"), (4, "term")], members=1)
    a, b = pair.sample(64, gens(7, 8), 0.99), lone.sample(64, gens(7), 0.99)
    for x, y in zip(a, b):
        assert torch.equal(x[:1], y)
    check_transitions(a)


def test_member_state_round_trip():
    buffer = ReplayBuffer(2, 13, (2,), (1,), CPU)
    fill(buffer, [(3, "term"), (5, "trunc"), (4, "term"), (6, "term")], members=2)
    copy = ReplayBuffer(2, 13, (2,), (1,), CPU)
    for e in range(2):
        copy.load_member_state(e, buffer.member_state(e))
    for x, y in zip(buffer.sample(32, gens(3, 4), 0.99), copy.sample(32, gens(3, 4), 0.99)):
        assert torch.equal(x, y)


def test_resume_start_cuts_the_episode_without_joining():
    buffer = ReplayBuffer(1, 50, (2,), (1,), CPU)
    fill(buffer, [(3, "term"), (4, "trunc")])
    n = len(buffer)
    buffer.start(np.array([[99.0, 0.0]]))  # as after a resume: a new episode begins
    buffer.add(
        np.array([[99000.0]]),
        np.array([1.0]),
        np.array([False]),
        np.array([[99.0, 1.0]]),
        np.array([False]),
        np.array([[0.0, 0.0]]),
    )
    assert len(buffer) == n + 1
    check_transitions(buffer.sample(500, gens(5), 0.99))


def test_observations_are_stored_once_humanoid_fits_2gb():
    """A 1M-step Humanoid buffer (obs 376, act 17) for one member: about 1.6 GB, no next-obs copy."""
    buffer = ReplayBuffer(1, 1_000_000, (376,), (17,), CPU)  # zero pages: allocation is lazy
    tensors = [buffer.obs, buffer.action, buffer.reward, buffer.terminated, buffer.ends, buffer.valid_rows]
    total = sum(x.nbytes for x in tensors) + buffer.is_valid.nbytes
    assert total < 2.0e9
    assert buffer.obs.shape[1] == 1_000_000 and not hasattr(buffer, "next_obs")


def test_too_small_capacity_is_refused():
    with pytest.raises(ValueError, match="at least 3 rows per env"):
        ReplayBuffer(1, 2, (1,), (1,), CPU)


def test_member_state_holds_only_the_written_rows_of_that_member(tmp_path):
    buffer = ReplayBuffer(3, 200_000, (2,), (1,), CPU)
    fill(buffer, [(5, "term"), (5, "trunc")], members=3)
    path = tmp_path / "member.pt"
    torch.save(buffer.member_state(1), path)
    obs_bytes = 200_000 * 2 * 4
    assert path.stat().st_size < obs_bytes / 100  # a few kB: 13 rows, not 200,000
    assert torch.load(path, weights_only=True)["streams"][0]["obs"].shape == (int(buffer.filled[1]), 2)


def test_one_step_path_equals_the_general_sampler():
    """The lean path (one env per member, 1-step returns, no stacks) draws the same rows and
    returns the same tensors as the general n-step sampler, wrapped ring and several members."""
    buffer = ReplayBuffer(3, 40, (2,), (1,), CPU)
    fill(buffer, [(7, "term"), (9, "trunc"), (5, "term"), (12, "trunc"), (6, "term")] * 2, members=3)
    assert buffer.one_step_path
    lean = buffer.sample(256, gens(1, 2, 3), 0.99)
    buffer.one_step_path = False
    general = buffer.sample(256, gens(1, 2, 3), 0.99)
    check_transitions(lean)
    for a, b in zip(lean, general):
        assert a.dtype == b.dtype and torch.equal(a, b)


def n_step_targets(buffer, gamma, n_step, draws=4096):
    """Every stored transition's n-step target, keyed by its observation (unique here): (reward sum,
    discount, observation bootstrapped from), read off one batch large enough to draw them all."""
    b = buffer.sample(draws, gens(0), gamma, n_step)
    return {
        tuple(b.obs[0, i].tolist()): (float(b.reward[0, i]), float(b.discount[0, i]), tuple(b.next_obs[0, i].tolist()))
        for i in range(draws)
    }


def test_resume_cut_ends_the_episode_for_n_step_returns(tmp_path):
    """A resume cuts the open episode short: with n = 3 its last transitions sum rewards up to the
    cut only and bootstrap from its last stored observation, as at a truncation. The buffer goes
    through the trainer's path: member_state into a checkpoint file, a new buffer, load, start.
    (Unfixed, the last two sums ran on through a stale row of 7 into the new episode's 100:
    R = 3.25 and 29.5 instead of 1.5 and 1.)"""

    def step(buffer, reward, next_obs, done=False, reset_obs=0.0):
        buffer.add(
            np.zeros((1, 1)),
            np.array([reward]),
            np.array([False]),
            np.array([[next_obs]]),
            np.array([done]),
            np.array([[reset_obs]]),
        )

    old = ReplayBuffer(1, 8, (1,), (1,), CPU)  # 8 rows: the ring wraps, rows keep stale rewards
    old.start(np.array([[0.0]]))
    for i in range(1, 7):  # episode 1: six rewards of 7, truncated; observations 0..6 in rows 0..6
        step(old, 7.0, i, done=i == 6, reset_obs=10.0)
    for i in (11, 12, 13):  # episode 2 (rows 7, 0, 1, its last observation in row 2), cut by the resume
        step(old, 1.0, i)
    checkpoint.save(tmp_path / "checkpoint.pt", {"buffer": old.member_state(0)})

    new = ReplayBuffer(1, 8, (1,), (1,), CPU)  # as the Trainer: built and started, loaded, started again
    new.start(np.array([[-1.0]]))
    new.load_member_state(0, checkpoint.load(tmp_path / "checkpoint.pt")["buffer"])
    new.start(np.array([[20.0]]))
    for i in (21, 22):  # episode 3: rewards of 100
        step(new, 100.0, i)

    assert n_step_targets(new, 0.5, 3) == {
        (10.0,): (1 + 0.5 + 0.25, 0.125, (13.0,)),
        (11.0,): (1 + 0.5, 0.25, (13.0,)),
        (12.0,): (1.0, 0.5, (13.0,)),
        (20.0,): (100 + 50, 0.25, (22.0,)),  # the newest row ends the sum as before
        (21.0,): (100.0, 0.5, (22.0,)),
    }
