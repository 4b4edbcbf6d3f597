"""Resuming through the real checkpoint path: a run stopped by SIGTERM between two train.csv rows
and trained on with the same call. The episode the stop cut short ends there for n-step returns,
and the first train.csv row after the resume summarises its whole interval."""

from __future__ import annotations

import math
import os
import shutil
import signal

import numpy as np
import pandas as pd
import pytest
import torch

from asymq import checkpoint
from asymq.components import Interval, TrainLog
from asymq.recorder import TIMING_COLUMNS
from asymq.rundir import population
from asymq.train import train
from asymq.trainer import StopSignals, Trainer
from conftest import short_cfg

LOG = "log_every=150"  # rows at 150, 300, 450 and 500 (debug=tiny: learning from step 200 on)
STOP = 250  # between the rows at 150 and 300, after the first episode ended (at 200: Pendulum's are 200 long)


def train_recorded(cfgs, dirs, monkeypatch, stop_at=None):
    """Train ``cfgs`` into ``dirs`` (SIGTERM when the loop reaches step ``stop_at``, if given) and
    return what the loop handed the train log, with the step t of the env step it came at:
    (t, "episode", (member, return, length)) and (t, "metrics", the update's metrics)."""
    records, now = [], {}
    collect, add_episode, add_metrics = Trainer._collect, TrainLog.add_episode, TrainLog.add_metrics

    def collect_at(self, t):
        now["t"] = t
        collect(self, t)
        if t + self.N == stop_at:  # seen before the next env step, as a preemption is
            assert isinstance(getattr(signal.getsignal(signal.SIGTERM), "__self__", None), StopSignals)
            os.kill(os.getpid(), signal.SIGTERM)

    def episode(self, e, episode_return, length):
        records.append((now["t"], "episode", (e, episode_return, length)))
        add_episode(self, e, episode_return, length)

    def metrics(self, m):
        records.append((now["t"], "metrics", {k: v.detach().clone() for k, v in m.items()}))
        add_metrics(self, m)

    with monkeypatch.context() as patch:
        patch.setattr(Trainer, "_collect", collect_at)
        patch.setattr(TrainLog, "add_episode", episode)
        patch.setattr(TrainLog, "add_metrics", metrics)
        if stop_at is None:
            train(population(cfgs, dirs))
        else:
            with pytest.raises(SystemExit):
                train(population(cfgs, dirs))
    return records


def row_of(records, members, columns):
    """The train.csv columns a row over ``records`` holds for each member (TrainLog's sums)."""
    interval = Interval(members, 0, 0.0)
    for _, kind, x in records:
        if kind == "episode":
            interval.episodes[x[0]].append(x[1:])
        else:
            interval.add_metrics(x)
    means = interval.means()
    rows = []
    for e in range(members):
        eps = np.array(interval.episodes[e], dtype=float).reshape(-1, 2)
        row = {
            "episodes": len(eps),
            "episode_return": float(eps[:, 0].mean()) if len(eps) else math.nan,
            "episode_length": float(eps[:, 1].mean()) if len(eps) else math.nan,
        }
        rows.append({**row, **{c: float(means[c][e]) for c in columns if c in means}})
    return rows


def between(records, start, stop):
    return [r for r in records if start <= r[0] < stop]


def same(records_a, records_b):
    return len(records_a) == len(records_b) and all(
        ta == tb and ka == kb and (xa == xb if ka == "episode" else all(torch.equal(xa[k], xb[k]) for k in xa))
        for (ta, ka, xa), (tb, kb, xb) in zip(records_a, records_b)
    )


def copy_run(run_dir, to, as_older_asymq):
    """A copy of a stopped run; ``as_older_asymq``: its checkpoint without the train log's interval."""
    shutil.copytree(run_dir, to)
    if as_older_asymq:
        state = checkpoint.load(to / checkpoint.FILE)
        state.pop("train_log", None)
        checkpoint.save(to / checkpoint.FILE, state)


def test_first_row_after_a_resume_is_the_whole_interval(tmp_path, monkeypatch):
    """A population of two stopped at step 250 and resumed: its row at 300 holds the episodes and
    metric means of all of (150, 300], those before the stop (the uninterrupted run's: the runs are
    one until then) and those after; the other rows are those of the resume without the interval.
    An old checkpoint, without the interval, resumes as before: that row covers (250, 300] only,
    and so do a population's where one member's is old."""
    cfgs = [short_cfg(f"seed={s}", LOG) for s in (1, 2)]
    whole = train_recorded(cfgs, [tmp_path / "whole0", tmp_path / "whole1"], monkeypatch)
    stopped = [tmp_path / "stopped0", tmp_path / "stopped1"]
    before = train_recorded(cfgs, stopped, monkeypatch, stop_at=STOP)
    assert same(before, between(whole, 0, STOP))
    old, mixed = [tmp_path / "old0", tmp_path / "old1"], [tmp_path / "mixed0", tmp_path / "mixed1"]
    for e in range(2):
        copy_run(stopped[e], old[e], as_older_asymq=True)
        copy_run(stopped[e], mixed[e], as_older_asymq=e == 1)
    after = train_recorded(cfgs, stopped, monkeypatch)
    train_recorded(cfgs, old, monkeypatch)
    train_recorded(cfgs, mixed, monkeypatch)  # one member's checkpoint old: both resume as before

    for e in range(2):
        rows = pd.read_csv(stopped[e] / "train.csv").set_index("step")
        rows_old = pd.read_csv(old[e] / "train.csv").set_index("step")
        columns = [c for c in rows.columns if c not in TIMING_COLUMNS]
        assert list(rows.index) == [150, 300, 450, 500]
        want = row_of(between(whole, 150, STOP) + between(after, STOP, 300), 2, columns)[e]
        want_old = row_of(between(after, STOP, 300), 2, columns)[e]
        assert want["episodes"] == 1 and want_old["episodes"] == 0  # the episode that ended at 200
        for got, expected in ((rows, want), (rows_old, want_old)):
            pd.testing.assert_series_equal(
                got.loc[300, list(expected)],
                pd.Series(expected, name=300),
                check_dtype=False,
                check_index_type=False,
                rtol=0,
                atol=0,
            )
        pd.testing.assert_frame_equal(rows.drop(index=300)[columns], rows_old.drop(index=300)[columns])
        pd.testing.assert_frame_equal(pd.read_csv(mixed[e] / "train.csv")[columns], rows_old.reset_index()[columns])


def test_n_step_returns_stop_where_the_resume_cut_the_episode(tmp_run, monkeypatch):
    """n = 3 through the checkpoint: the episode under way at the stop (50 steps in; Pendulum's
    are 200 long) ends there as truncated. Its last transitions sum the rewards up to the stop and
    bootstrap from its last stored observation, not from the next episode's first steps; the next
    episode's sums as usual."""
    cfg = short_cfg("algo.n_step=3")
    train_recorded([cfg], [tmp_run], monkeypatch, stop_at=STOP)
    cut, _, in_episode = checkpoint.load(tmp_run / checkpoint.FILE)["buffer"]["streams"][0]["counters"].tolist()
    assert in_episode == STOP - 200  # row `cut` holds the cut episode's last observation
    kept = {}
    finish = Trainer._finish

    def finish_and_keep(self):
        kept["buffer"], kept["gamma"] = self.buffer, self.agent.gamma
        return finish(self)

    monkeypatch.setattr(Trainer, "_finish", finish_and_keep)
    train(population([cfg], [tmp_run]))
    buffer, gamma = kept["buffer"], kept["gamma"]
    batch = buffer.sample(20_000, [torch.Generator().manual_seed(0)], gamma, 3)
    drawn = {tuple(batch.obs[0, i].tolist()): i for i in range(batch.obs.shape[1])}
    reward, obs = buffer.reward[0], buffer.obs[0]
    for row in [cut - 10, cut - 3, cut - 2, cut - 1, cut + 1, cut + 2, cut + 10]:
        k = min(3, cut - row) if row < cut else 3  # steps summed: to the cut, or the full 3
        i = drawn[tuple(obs[row].tolist())]
        assert float(batch.reward[0, i]) == pytest.approx(
            sum(gamma**j * float(reward[row + j]) for j in range(k)), rel=1e-6
        )
        assert float(batch.discount[0, i]) == pytest.approx(gamma**k, rel=1e-6)
        assert torch.equal(batch.next_obs[0, i], obs[row + k])
