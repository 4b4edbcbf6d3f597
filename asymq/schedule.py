"""Named schedules: what happens every so many of something.

The trainer's step counts env transitions per member and moves ``stride`` (the member's number of
envs) at a time, so a step schedule is due at the step that passes its mark, not only at an exact
multiple.
"""

from __future__ import annotations


class Every:
    """Due on every ``every``-th call, counting the calls (``count`` is the state to checkpoint)."""

    def __init__(self, every: int, count: int = 0) -> None:
        self.every, self.count = int(every), int(count)

    def __call__(self) -> bool:
        self.count += 1
        return self.count % self.every == 0


class EverySteps:
    """Due at the step that passes a multiple of ``every`` (each step moves ``stride``). The final
    step (``last``) is always due with ``at_last``, and never without it (a checkpoint there would be
    deleted at once)."""

    def __init__(self, every: int, stride: int, last: int, at_last: bool = True) -> None:
        self.every, self.stride, self.last, self.at_last = int(every), int(stride), int(last), at_last

    def __call__(self, step: int) -> bool:
        if step >= self.last:
            return self.at_last
        return step // self.every > (step - self.stride) // self.every


class AtSteps:
    """Due at the step that passes one of ``marks``; ``point(step)`` is that mark's number (1, 2, ...)."""

    def __init__(self, marks: list[int], stride: int) -> None:
        self.marks, self.stride = list(marks), int(stride)

    def point(self, step: int) -> int | None:
        passed = [k for k, mark in enumerate(self.marks, 1) if step - self.stride < mark <= step]
        return passed[-1] if passed else None

    def __call__(self, step: int) -> bool:
        return self.point(step) is not None
