"""asymq/report/stretches.py on synthetic train.csv frames and summaries, and the Recorder's previous_step."""

import pandas as pd
import pytest

from asymq.recorder import Recorder
from asymq.report.stretches import MIN_JUMP_S, Stall, Stretch, lost_stretches, stalls, wall_split

PACE = 0.01  # seconds per step: 100 steps/s, 10 s a row


def frame(last: int = 200_000, jumps: dict[int, float] | None = None) -> pd.DataFrame:
    """train.csv rows every 1000 steps at PACE, with ``jumps[s]`` extra seconds before the row at step s."""
    steps = range(1000, last + 1, 1000)
    extra = jumps or {}
    time = pd.Series([1000 * PACE + extra.get(s, 0.0) for s in steps]).cumsum()
    return pd.DataFrame({"step": list(steps), "sps": 1 / PACE, "time": time})


def summary(*resumes: dict) -> dict:
    return {"segments": [{"from_step": 0}, *resumes]}


def test_a_run_without_a_resume_has_no_stretch_and_no_stall():
    train = frame()
    assert lost_stretches(train, summary()) == [] and stalls(train, summary()) == []
    assert wall_split(train, summary()) == {
        "trained_s": pytest.approx(train.time.iloc[-1]),
        "retrained_s": 0,
        "stalled_s": 0,
    }


def test_a_sigterm_resume_loses_nothing():
    """Resumed where it stopped (not a multiple of checkpoint_every): the jump is the startup alone."""
    train, s = frame(jumps={124_000: 20.0}), summary({"from_step": 123_456})
    assert lost_stretches(train, s) == [] and stalls(train, s) == []


def test_a_resume_from_a_periodic_checkpoint_after_a_time_jump_is_one_estimated_stretch():
    train, s = frame(jumps={101_000: 600.0}), summary({"from_step": 100_000})
    [stretch] = lost_stretches(train, s)
    assert stretch == Stretch(100_000, 160_000, pytest.approx(600.0), 60_000, False)
    assert stalls(train, s) == []


def test_a_jump_under_the_threshold_at_a_resume_is_no_stretch():
    train, s = frame(jumps={101_000: MIN_JUMP_S - 30}), summary({"from_step": 100_000})
    assert lost_stretches(train, s) == []


def test_a_recorded_previous_step_beyond_from_step_is_an_exact_stretch():
    """Sign (b) alone suffices: here the jump (60 s) is under the threshold."""
    train, s = frame(jumps={101_000: 60.0}), summary({"from_step": 100_000, "previous_step": 106_000})
    [stretch] = lost_stretches(train, s)
    assert (stretch.from_step, stretch.to_step, stretch.exact) == (100_000, 106_000, True)
    assert stretch.lost_s == pytest.approx(60.0) and stretch.steps_estimate == 6000


def test_a_recorded_previous_step_at_from_step_means_nothing_was_lost():
    train, s = frame(jumps={101_000: 600.0}), summary({"from_step": 100_000, "previous_step": 100_000})
    assert lost_stretches(train, s) == []
    assert stalls(train, s) == [Stall(100_000, 101_000, pytest.approx(600.0))]  # a slow start, not lost steps


def test_a_pause_inside_a_segment_is_a_stall_not_a_lost_stretch():
    train = frame(jumps={128_000: 600.0, 129_000: 1900.0})
    s = summary({"from_step": 100_000, "previous_step": 100_000})
    assert lost_stretches(train, s) == []
    assert stalls(train, s) == [Stall(127_000, 129_000, pytest.approx(2500.0))]


def test_a_bias_measurement_logged_before_the_checkpoint_is_not_a_jump():
    """bias.csv's row at the checkpoint's step carries the time after the measurement (300 s here)."""
    train, s = frame(jumps={101_000: 300.0}), summary({"from_step": 100_000})
    at = float(train.time[train.step == 100_000].iloc[0])
    bias = pd.DataFrame({"step": [100_000], "time": [at + 300.0]})
    assert len(lost_stretches(train, s)) == 1  # without bias.csv it looks like a loss
    assert lost_stretches(train, s, [bias]) == [] and stalls(train, s, [bias]) == []


def test_the_wall_split_adds_up_to_the_runs_time():
    train = frame(jumps={50_000: 900.0, 101_000: 600.0})
    split = wall_split(train, summary({"from_step": 100_000}))
    assert split["retrained_s"] == pytest.approx(600.0) and split["stalled_s"] == pytest.approx(900.0)
    assert sum(split.values()) == pytest.approx(train.time.iloc[-1])
    assert split["trained_s"] == pytest.approx(200_000 * PACE)


def test_a_resume_records_the_furthest_step_of_the_previous_summary(tmp_path):
    """Trained to 3000 (summary written at the evaluation), checkpointed at 2000, killed: the
    resume from 2000 records previous_step 3000, an exact stretch. A SIGTERM checkpoint records
    its own step: nothing lost."""

    def recorder(step: int) -> Recorder:
        return Recorder(tmp_path, {"members": 1}, (), step, {"mode": "disabled"}, "g", {})

    def train(rec: Recorder, *steps: int) -> None:
        for step in steps:
            rec.log_train({"step": step, "sps": 100.0, "time": rec.elapsed()})

    first = recorder(0)
    assert "previous_step" not in first.summary["segments"][0]
    train(first, 1000, 2000)
    first.checkpointed(2000)
    train(first, 3000)
    first.log_eval({"step": 3000, "return_mean": 1.0, "time": first.elapsed()})
    for log in first.logs.values():  # killed: no finish
        log.close()

    second = recorder(2000)
    assert [g["from_step"] for g in second.summary["segments"]] == [0, 2000]
    assert second.summary["segments"][-1]["previous_step"] == 3000
    train(second, 3000)
    second.checkpointed(3500)  # SIGTERM between rows
    second.finish("interrupted")

    third = recorder(3500)
    assert third.summary["segments"][-1]["previous_step"] == 3500
    third.finish("interrupted")
    [stretch] = lost_stretches(pd.read_csv(tmp_path / "train.csv"), third.summary)
    assert (stretch.from_step, stretch.to_step, stretch.exact) == (2000, 3000, True)
