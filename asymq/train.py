"""Training a population: runs that differ only in seed and loss, one agent over all of them
(docs/design.md#data-path, #packing); a lone run is a population of one. The path reads one way:
checks (asymq/checks.py) → run dirs (asymq/rundir.py) → building (asymq/build.py) → the Trainer.
Bad input fails in the first two, in a second, before any environment or network exists.
"""

from __future__ import annotations

import logging
from typing import TextIO

from asymq import checkpoint, envs
from asymq.build import build_loss, make_agent, make_buffer, make_recorders, resolve_device, set_numerics
from asymq.checks import check_population, check_spec, validate
from asymq.config import ConfigError
from asymq.rundir import Member, check_run_dir, lock_run_dir, resume_command, save_hydra_files, unlock_run_dir
from asymq.trainer import Trainer

log = logging.getLogger("asymq")


def train(members: list[Member]) -> list[float | None]:
    """Train ``members`` as one population, each writing into its own run dir; returns the final
    evaluation return of each (None where it failed). From Python, ``rundir.population(cfgs,
    run_dirs)`` makes the members."""
    cfgs = [m.cfg for m in members]
    for cfg in cfgs:
        validate(cfg)
    check_population(cfgs)
    locks: list[TextIO] = []
    try:
        for m in members:
            locks.append(lock_run_dir(m.run_dir))
        return _train_locked(members)
    finally:  # released even when the run raises and its traceback lives on
        for handle in locks:
            unlock_run_dir(handle)


def _train_locked(members: list[Member]) -> list[float | None]:
    resume = [check_run_dir(m.cfg, m.run_dir) for m in members]
    if any(resume) and not all(resume):
        raise ConfigError("some members of this population have checkpoints and some do not; train them separately.")
    for m in members:
        save_hydra_files(m)
    states, step = load_checkpoints(members) if all(resume) else (None, 0)

    cfg = members[0].cfg
    device = resolve_device(cfg.device)
    set_numerics(cfg, device)
    seeds = [int(m.cfg.seed) for m in members]
    spec = envs.spec_of(cfg.env)
    check_spec(cfg, spec)
    agent = make_agent(cfg, spec, build_loss([m.cfg.loss for m in members]), seeds, device)
    buffer = make_buffer(cfg, spec, len(members), device)
    recorders = make_recorders(members, agent, device, step, [s.get("files") for s in states] if states else None)
    trainer = Trainer(cfg, agent, buffer, recorders, [m.run_dir for m in members], seeds, resume_command(members), step)
    if states:
        trainer.load_checkpoints(states)
        log.info("resumed %d run(s) from step %d", len(members), step)
    return trainer.run()


def load_checkpoints(members: list[Member]) -> tuple[list[dict], int]:
    """The members' checkpoints, which must be at one step, and that step."""
    try:
        states, warnings = checkpoint.load_population([m.run_dir for m in members])
    except checkpoint.Unreadable as err:
        raise ConfigError(str(err)) from None
    for line in warnings:
        log.warning("%s", line)
    if len({int(s["step"]) for s in states}) > 1:
        raise ConfigError("the members' checkpoints are at different steps; train them separately.")
    return states, int(states[0]["step"])
