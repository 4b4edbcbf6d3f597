"""The trainer's named schedules and the seams its components use (asymq/schedule.py,
asymq/components.py, bias.Measured)."""

from __future__ import annotations

import inspect

import pytest

from asymq.bias import Measured
from asymq.schedule import AtSteps, Every, EverySteps

from test_agents import agent


@pytest.mark.parametrize("stride", [1, 3, 10])
def test_every_steps_is_due_once_per_multiple_passed_and_at_the_last_step(stride):
    total = 100 if stride != 3 else 99
    every = EverySteps(25, stride, total)
    due = [s for s in range(stride, total + 1, stride) if every(s)]
    assert [s // 25 for s in due[:-1]] == list(
        range(1, len(due))
    )  # each multiple of 25 once, on the step that passes it
    assert due[-1] == total and all(s - stride < (s // 25) * 25 <= s for s in due[:-1])


def test_every_steps_without_at_last_skips_the_final_step():
    assert [s for s in range(10, 101, 10) if EverySteps(50, 10, 100, at_last=False)(s)] == [50]


def test_at_steps_names_the_point_a_step_passes():
    at = AtSteps([33, 67, 100], stride=10)
    assert [(s, at.point(s)) for s in range(10, 101, 10) if at(s)] == [(40, 1), (70, 2), (100, 3)]


def test_every_counts_calls():
    copy = Every(3)
    assert [copy() for _ in range(7)] == [False, False, True, False, False, True, False] and copy.count == 7


@pytest.mark.parametrize("algo", ["ddpg", "sac_s"])
def test_agents_have_what_the_bias_measurement_needs(algo):
    """Every member of the bias.Measured protocol exists on the agent classes (the oracle of
    tests/test_bias.py subclasses the protocol)."""
    a = agent(algo)
    wanted = set(Measured.__annotations__) | {
        n for n, v in vars(Measured).items() if inspect.isfunction(v) and not n.startswith("_")
    }
    assert wanted == {
        "device",
        "discrete",
        "gamma",
        "stochastic_policy",
        "eval_epsilon",
        "greedy",
        "value_policy",
        "critic_values",
    }
    assert [n for n in wanted if not hasattr(a, n)] == []
