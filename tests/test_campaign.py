"""The results campaign runner (python -m asymq.campaign) on its tiny stage: it survives SIGKILL,
skips finished runs, copies their small files into results/, and a fresh machine trains nothing
that results/ already holds."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hydra import compose as hydra_compose
from hydra import initialize_config_dir

from asymq import campaign
from asymq.config import CONF_DIR, compose
from asymq.checks import validate
from conftest import summary

SMALL_FILES = {".hydra/config.yaml", ".hydra/overrides.yaml", "eval.csv", "summary.json", "train.csv"}


def runner(tmp_path: Path, *args: str) -> list[str]:
    return [sys.executable, "-m", "asymq.campaign", *args, "--results", str(tmp_path / "results")]


def env(tmp_path: Path) -> dict:
    return {**os.environ, "ASYMQ_CAMPAIGN_DIR": str(tmp_path / "campaign"), "WANDB_MODE": "disabled"}


def start(tmp_path: Path, *args: str, stderr: int = subprocess.PIPE) -> subprocess.Popen:
    """The runner in a session of its own, so that ``kill_group`` reaches its sweep and packs too."""
    return subprocess.Popen(
        runner(tmp_path, *args),
        cwd=tmp_path,
        env=env(tmp_path),
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=stderr,
        text=True,
    )


def kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def call(tmp_path: Path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """The runner to its end. Past ``timeout`` (or on any error) its whole process group is killed: a
    starved test leaves no sweep training behind it."""
    proc = start(tmp_path, *args)
    try:
        out, err = proc.communicate(timeout=timeout)
    finally:
        kill_group(proc)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def at_first_checkpoint(tmp_path: Path) -> subprocess.Popen:
    """The tiny stage's runner (stderr into stdout), still running once one of its runs has checkpointed."""
    proc, stage = start(tmp_path, "tiny", stderr=subprocess.STDOUT), tmp_path / "campaign" / "tiny"
    deadline = time.time() + 300
    try:
        while not any(
            (summary(d) if (d / "summary.json").exists() else {}).get("checkpoint_step") for d in stage.glob("*/")
        ):
            assert proc.poll() is None and time.time() < deadline
            time.sleep(0.2)
    except BaseException:
        kill_group(proc)
        raise
    return proc


def csv_bytes(root: Path) -> dict:
    return {p: p.read_bytes() for p in sorted(root.rglob("*.csv"))}


FAST_STAGES = ("tiny", "stage1", "stage2", "stage3")  # the fast tier's share; the full tier composes every stage


@pytest.mark.parametrize(
    "stage", [s if s in FAST_STAGES else pytest.param(s, marks=pytest.mark.slow) for s in campaign.stages()]
)
def test_every_stage_composes_into_valid_runs_outside_the_work_tree(stage, tmp_path, monkeypatch):
    monkeypatch.setenv("ASYMQ_CAMPAIGN_DIR", str(tmp_path))
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = hydra_compose("config", [f"campaign={stage}"], return_hydra_config=True)
    assert cfg.hydra.sweep.dir == str(tmp_path / stage) and cfg.hydra.mode.name == "MULTIRUN"
    assert cfg.hydra.launcher._target_.endswith("PackedLauncher") and cfg.precision == "fp32"
    grids = [dict(g) for g in cfg.hydra.sweeper.grids] or [{}]  # a stage of params alone is one grid
    seeds = {s for g in grids for s in str(g.get("seed", cfg.hydra.sweeper.params.get("seed"))).split(",")}
    assert seeds == ({"1", "2"} if stage == "tiny" else {"1", "2", "3", "4", "5"})  # fixed: no cherry-picking
    for grid in grids:  # one job of every grid (the first value of each swept key)
        params = {**cfg.hydra.sweeper.params, **grid}
        validate(compose([f"campaign={stage}", *[f"{k}={str(v).split(',')[0]}" for k, v in params.items()]]))


@pytest.mark.slow
def test_the_runner_resumes_after_sigkill_skips_finished_runs_and_copies_them(tmp_path):
    proc = at_first_checkpoint(tmp_path)
    kill_group(proc)  # the machine goes away: runner, sweep and packs at once
    first = proc.communicate()[0].splitlines()[0]
    assert "no run dirs" in first and "every run starts at step 0" in first
    stage = tmp_path / "campaign" / "tiny"
    assert not (tmp_path / "results" / "tiny").exists()
    standing = call(tmp_path, "tiny", "--status")
    assert standing.returncode == 0 and "0/4 runs finished; the stage plans 4 runs" in standing.stdout, standing.stderr
    assert ", checkpoint " in standing.stdout  # the step a relaunch resumes from
    collected = call(tmp_path, "tiny", "--collect-only")
    assert collected.returncode == 0 and "copied 0 into" in collected.stdout, collected.stderr
    written = (tmp_path / "results" / "tiny" / "standing.md").read_text()  # for the results page
    rows = [line for line in written.splitlines() if line.startswith("| algo=")]
    assert "0 of the 4 runs started so far finished" in written and len(rows) == len(list(stage.glob("*/.hydra")))
    steps = [summary(d).get("checkpoint_step") for d in stage.glob("*/") if (d / "summary.json").exists()]
    assert all(f"| {s:,} |" in written for s in steps if s)  # the step each resumes from

    again = call(tmp_path, "tiny", timeout=600)
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    assert "resume from their checkpoints (steps" in again.stdout
    runs = sorted(stage.glob("*/summary.json"))
    assert len(runs) == 4 and all(summary(p.parent)["status"] == "finished" for p in runs)
    assert any(summary(p.parent)["resumed_from_step"] for p in runs)
    results = tmp_path / "results" / "tiny"
    for run in (p.parent for p in runs):
        copied = results / run.name
        assert {str(p.relative_to(copied)) for p in copied.rglob("*") if p.is_file()} == SMALL_FILES
        assert (copied / "eval.csv").read_bytes() == (run / "eval.csv").read_bytes()
    assert "copied 4 into" in again.stdout
    assert not (results / "standing.md").exists()  # every run finished: nothing stands open
    standing = call(tmp_path, "tiny", "--status")
    assert "4/4 runs finished" in standing.stdout and standing.stdout.count(": finished, 2,000/2,000 steps") == 4

    before = csv_bytes(stage)
    done = call(tmp_path, "tiny", timeout=300)
    assert done.returncode == 0 and "4 finished (skipped)" in done.stdout and "copied 0 into" in done.stdout
    assert csv_bytes(stage) == before

    # a fresh machine: the campaign dir is gone, results/ (committed) holds the finished runs
    import shutil

    shutil.rmtree(tmp_path / "campaign")
    fresh = call(tmp_path, "tiny", timeout=300)
    assert (
        fresh.returncode == 0 and "restored 4 finished runs" in fresh.stdout and "4 finished (skipped)" in fresh.stdout
    )
    assert {p.relative_to(stage): b for p, b in csv_bytes(stage).items()} == {
        p.relative_to(stage): b for p, b in before.items()
    }


@pytest.mark.slow
def test_sigterm_to_the_runners_process_group_checkpoints_every_run_and_writes_standing(tmp_path):
    """``kill -- -PGID`` (or Ctrl-C) reaches runner, sweep and packs at once: the runs checkpoint, and the
    runner outlives the signal to write results/<stage>/standing.md."""
    proc, stage = at_first_checkpoint(tmp_path), tmp_path / "campaign" / "tiny"
    os.killpg(proc.pid, signal.SIGTERM)
    try:
        out = proc.communicate(timeout=120)[0]
    finally:
        kill_group(proc)
    assert proc.returncode != 0 and "(sweep exit status" in out, out[-3000:]
    # each stopped pack names the runner's command, which also collects, not its own sweep's
    lines = [line for line in out.splitlines() if "resume with: " in line]
    assert lines and all(
        line.split("resume with: ")[1].startswith(f"cd {tmp_path} && ")
        and line.endswith(f"python -m asymq.campaign tiny --results {tmp_path / 'results'}")
        for line in lines
    ), out[-3000:]
    written = (tmp_path / "results" / "tiny" / "standing.md").read_text()
    rows = [line for line in written.splitlines() if line.startswith("| algo=")]
    assert rows and len(rows) == len(list(stage.glob("*/.hydra")))  # one per run dir
    runs = [d for d in stage.glob("*/") if (d / "summary.json").exists()]  # a run may not have begun yet
    assert runs and all(summary(d)["status"] == "interrupted" for d in runs), out[-3000:]
    assert all(f"| {d.name} | interrupted | " in written for d in runs)
    steps = [summary(d).get("checkpoint_step") for d in runs]
    assert all(f"| {s:,} |" in written for s in steps if s)  # where each resumes
    # a run stopped between logged rows has done the steps of its SIGTERM checkpoint, not of its last row
    assert all(summary(d)["step"] == summary(d)["checkpoint_step"] for d in runs if summary(d).get("checkpoint_step"))
    assert all(f"| {s:,} / 2,000 |" in written for s in steps if s)


def test_an_unknown_stage_is_one_sentence(tmp_path):
    out = call(tmp_path, "stage9", timeout=60)
    assert out.returncode == 2 and "unknown campaign stage stage9; choose from" in out.stderr
    assert not (tmp_path / "campaign").exists()


def test_status_gives_an_unfinished_runs_recent_speed_and_the_hours_left_at_it(tmp_path):
    """--status reads the median sps of train.csv's last rows (older, slower rows do not count)."""
    import json

    run = tmp_path / "stage" / "seed=1"
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "config.yaml").write_text("seed: 1\n")
    (run / "summary.json").write_text(json.dumps({"status": "running", "step": 100_000, "total_steps": 1_000_000}))
    sps = [10.0] * 30 + [100.0] * campaign.PACE_ROWS  # a slow stretch long ago, then 100 steps/s
    (run / "train.csv").write_text("step,sps\n" + "".join(f"{1000 * (i + 1)},{s}\n" for i, s in enumerate(sps)))
    three_hours_ago = time.time() - 3 * 3600  # a run killed by SIGKILL keeps "running": its summary's age tells
    os.utime(run / "summary.json", (three_hours_ago, three_hours_ago))
    line = campaign.standing("stage", tmp_path / "stage").splitlines()[1]
    assert "seed=1: running (summary written 3.0 h ago), 100,000/1,000,000 steps" in line
    assert line.endswith(f"100 steps/s over its last {campaign.PACE_ROWS} trained rows, about 2.5 h left at that speed")
    written = campaign.write_standing(tmp_path / "stage", tmp_path / "results").read_text()  # the page's copy
    assert "| seed=1 | running | 100,000 / 1,000,000 | none: starts over | – | 100 (2.5 h left) |" in written
    (run / "summary.json").write_text(json.dumps({"status": "finished", "step": 1_000_000, "total_steps": 1_000_000}))
    assert "steps/s" not in campaign.standing("stage", tmp_path / "stage")


def test_status_leaves_the_random_warm_up_out_of_a_runs_speed(tmp_path):
    """Warm-up rows (no update yet: critic_loss nan) run far faster than training; a run still in
    them has no speed yet, and once it trains only its trained rows count."""
    import json

    run = tmp_path / "stage" / "seed=1"
    run.mkdir(parents=True)
    (run / "summary.json").write_text(json.dumps({"status": "interrupted", "step": 25_000, "total_steps": 1_000_000}))
    warm_up = "".join(f"{1000 * (i + 1)},nan,1800.0\n" for i in range(25))
    (run / "train.csv").write_text("step,critic_loss,sps\n" + warm_up)
    assert campaign.pace(run, 975_000) is None
    assert "steps/s" not in campaign.standing("stage", tmp_path / "stage")
    trained = "".join(f"{1000 * (i + 26)},0.5,75.0\n" for i in range(5))
    (run / "train.csv").write_text("step,critic_loss,sps\n" + warm_up + trained)
    speed, hours = campaign.pace(run, 900_000)
    assert speed == 75.0 and hours == 900_000 / 75 / 3600


def test_the_command_line_selects_planned_runs_and_never_makes_new_ones():
    """A value of a stage's own key picks runs from its plan. As a plain Hydra override, stage 3's
    ``algo=td3`` would also turn SAC-S's grid (T = 5) into a TD3+SMSE run at T = 5, and stage 1's
    ``seed=3`` would add bias-measuring runs at seed 3: neither is in the plan."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from hydra_plugins.asymq_plugins.union_sweeper import expand

    td3, rest = campaign.select("stage3", ["algo=td3", "hydra.launcher.max_members=1"])
    assert rest == ["hydra.launcher.max_members=1"]  # not a key of the plan: passed on
    runs = [dict(o.split("=", 1) for o in job) for job in td3]
    assert len(runs) == 10 and {r["algo"] for r in runs} == {"td3"}
    assert sorted({(r["loss"], r.get("loss.T")) for r in runs}) == [("mse", None), ("smse", "3")]
    seed3, _ = campaign.select("stage1", ["seed=3"])
    assert sorted(",".join(sorted(job)) for job in seed3) == [
        "algo=ddpg,env=hopper,loss.T=3,loss=smse,seed=3",
        "algo=ddpg,env=hopper,loss=mse,seed=3",
    ]
    assert campaign.select("stage4", ["hydra.launcher.max_members=1"]) == (
        campaign.planned("stage4"),
        ["hydra.launcher.max_members=1"],
    )
    for stage in campaign.stages():  # the sweep, given the selection as grids, runs exactly those jobs
        jobs, _ = campaign.select(stage, ["seed=1,2"])
        grids = OverridesParser.create().parse_overrides([campaign.as_grids(jobs)])[0].value()
        assert expand({}, grids, []) == jobs
    with pytest.raises(
        ValueError,
        match=r"campaign stage4 has no run with seed=6 \(its runs have seed in "
        r"\{1, 2, 3, 4, 5\}\)",
    ):
        campaign.select("stage4", ["seed=6"])


def test_a_value_outside_the_plan_is_refused_before_anything_starts(tmp_path):
    out = call(tmp_path, "tiny", "algo=td3", timeout=60)
    assert out.returncode == 2 and out.stderr.startswith("error: campaign tiny has no run with algo=td3")
    assert not (tmp_path / "campaign").exists() and not (tmp_path / "results").exists()


@pytest.mark.slow
def test_a_selected_run_trains_alone_under_its_planned_name(tmp_path):
    out = call(tmp_path, "tiny", "seed=2", "loss=mse", timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert [d.name for d in campaign.run_dirs(tmp_path / "campaign" / "tiny")] == [
        "algo=ddpg,env=pendulum,loss=mse,seed=2"
    ]
    assert [d.name for d in campaign.run_dirs(tmp_path / "results" / "tiny")] == [
        "algo=ddpg,env=pendulum,loss=mse,seed=2"
    ]
