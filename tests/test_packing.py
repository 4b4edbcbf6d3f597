"""launcher=packed / packed_slurm: a sweep's jobs that share one shape train as populations, and
every job still gets the run directory, files and results it would get alone (docs/design.md#members-are-independent)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from conftest import SMALL_NETS, cli, summary, without_timing

TINY = ["debug=tiny", "algo=ddpg", SMALL_NETS, "total_steps=400", "eval_every=200", "eval_episodes=1"]


def run_dirs(sweep_dir: Path) -> dict[str, Path]:
    return {p.name: p for p in sweep_dir.iterdir() if p.is_dir() and not p.name.startswith(".")}


def files(run: Path) -> set[str]:
    return {str(p.relative_to(run)) for p in run.rglob("*") if p.is_file()}


@pytest.mark.slow
def test_packed_sweep_equals_basic_sweep(tmp_path):
    args = ["seed=1,2", "loss=smse", "loss.T=3,20", *TINY]
    packed = cli(
        "-m", f"hydra.sweep.dir={tmp_path / 'pk'}", "launcher=packed", "hydra.launcher.processes=2", *args, cwd=tmp_path
    )
    assert packed.returncode == 0, packed.stdout[-2000:] + packed.stderr[-2000:]
    assert "pack 0: #0, #1 (2 members)" in packed.stdout + packed.stderr  # 2 processes: 2 packs of 2 side by side
    progress = [ln for ln in (packed.stdout + packed.stderr).splitlines() if "eval return" in ln]
    assert progress and all("] step " in ln and " +1] " in ln for ln in progress)  # each names its pack: [run +1]
    basic = cli("-m", f"hydra.sweep.dir={tmp_path / 'bs'}", *args, cwd=tmp_path)
    assert basic.returncode == 0, basic.stderr[-2000:]
    pk, bs = run_dirs(tmp_path / "pk"), run_dirs(tmp_path / "bs")
    assert sorted(pk) == sorted(bs) and len(pk) == 4
    for name in pk:
        assert files(pk[name]) == files(bs[name]), name
        for csv in ("train.csv", "eval.csv"):
            a, b = without_timing(pk[name] / csv), without_timing(bs[name] / csv)
            assert list(pd.read_csv(pk[name] / csv).columns) == list(pd.read_csv(bs[name] / csv).columns)
            pd.testing.assert_frame_equal(a, b, rtol=0, atol=0)  # the independence test's tolerance
        s, t = summary(pk[name]), summary(bs[name])
        assert s["status"] == t["status"] == "finished" and s["final_eval_return"] == t["final_eval_return"]
        assert s["members"] == 2 and t["members"] == 1
        overrides = [(r / ".hydra" / "overrides.yaml").read_text().splitlines() for r in (pk[name], bs[name])]
        assert [o for o in overrides[0] if "launcher=" not in o] == overrides[1]


def sizes(groups: list[int], max_members: int, processes: int) -> list[list[int]]:
    """The packs plan() makes for jobs in groups of the given sizes, as lists of job indices."""
    from hydra_plugins.asymq_plugins.packed_launcher import Job, plan

    jobs, idx = [], 0
    for g, n in enumerate(groups):
        for _ in range(n):
            jobs.append(Job(idx, [], None, f"run{idx}", key=f"shape{g}"))
            idx += 1
    packs, notes = plan(jobs, max_members, processes)
    assert notes == []
    return [[j.idx for j in pack] for pack in packs]


@pytest.mark.parametrize(
    "cores, packs",
    [
        (1, [[0, 1, 2, 3]]),  # one core: one population of all four
        (2, [[0, 1], [2, 3]]),  # two: cut in two, side by side
        (16, [[0], [1], [2], [3]]),  # more cores than jobs: one job per pack
    ],
)
def test_plan_fills_the_cores_it_is_given(cores, packs):
    assert sizes([4], max_members=10, processes=cores) == packs


def test_plan_keeps_shapes_apart_and_respects_max_members():
    assert sizes([6, 4], max_members=10, processes=2) == [[0, 1, 2, 3, 4, 5], [6, 7, 8, 9]]
    assert sizes([6, 4], max_members=10, processes=1) == [[0, 1, 2, 3, 4, 5], [6, 7, 8, 9]]  # shapes never mix
    assert sizes([7], max_members=3, processes=1) == [[0, 1, 2], [3, 4], [5, 6]]
    assert len(sizes([6, 4], max_members=10, processes=16)) == 10
    assert sizes([], max_members=10, processes=2) == []  # a relaunch with every job finished


def test_plan_packs_by_resume_step_and_says_so():
    """A population trains from one step: jobs of one shape at different checkpoints pack apart."""
    from hydra_plugins.asymq_plugins.packed_launcher import Job, plan

    jobs = [
        Job(i, [], None, f"run{i}", key="shape", resume=r)
        for i, r in enumerate([550000, 550000, 400000, 400000, 400000, None])
    ]
    packs, notes = plan(jobs, max_members=10, processes=2)
    assert [[j.idx for j in p] for p in packs] == [[0, 1], [2, 3, 4], [5]]
    assert notes == [
        "jobs of one shape resume from different steps, so they train in separate packs: "
        "#0, #1 from step 550000; #2, #3, #4 from step 400000; #5 from step 0"
    ]


def test_a_shapes_groups_at_different_steps_stay_side_by_side():
    """A stopped pair of one shape resumes together, ahead of the next shape's fresh jobs, whatever
    the preset's order: a TD3 pair at 438k and 439k steps listed between two fresh SAC-S jobs takes
    both cores first, side by side, and the SAC-S jobs follow."""
    from hydra_plugins.asymq_plugins.packed_launcher import Job, plan

    shapes, resumes = ["td3", "sac", "td3", "sac"], [438020, None, 439172, None]
    jobs = [Job(i, [], None, f"run{i}", key=k, resume=r) for i, (k, r) in enumerate(zip(shapes, resumes))]
    packs, _ = plan(jobs, max_members=1, processes=2)
    assert [[j.idx for j in p] for p in packs] == [[0], [2], [1], [3]]


@pytest.mark.slow
def test_finished_jobs_leave_the_plan_and_an_idle_core_takes_half_a_pack(tmp_path):
    """Two packs side by side, one far shorter: when it ends, the long pack checkpoints and goes on as
    two packs of one (resplit). A relaunch that adds seeds packs only the unfinished jobs, so they
    fill both cores."""
    d = tmp_path / "s"
    args = ["-m", f"hydra.sweep.dir={d}", "launcher=packed", "hydra.launcher.processes=2", *TINY, "eval_every=300"]
    out = cli(*args, "seed=1,2", "total_steps=2100,300", cwd=tmp_path)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text[-3000:]
    assert "pack 0 (#0, #1) checkpoints and goes on as two packs" in text, text[-3000:]  # the 2100-step pack
    assert "pack 2: #0 (1 member), resuming pack 0" in text and "pack 3: #1 (1 member), resuming pack 0" in text
    runs = run_dirs(d)
    for name, run in runs.items():
        s = summary(run)
        assert s["status"] == "finished", name
        steps = list(pd.read_csv(run / "train.csv").step)
        assert steps == list(range(100, s["total_steps"] + 1, 100)), name  # every row once, none lost
        if "total_steps=2100" in name:
            assert 0 < s["resumed_from_step"] < 2100 and len(s["segments"]) == 2
    again = cli(*args, "seed=1,2,3,4", "total_steps=300", cwd=tmp_path)
    text = again.stdout + again.stderr
    assert again.returncode == 0, text[-3000:]
    assert text.count("it already holds a finished run") == 2, text[-3000:]  # seeds 1 and 2: skipped before packing
    assert "pack 0: #2 (1 member)" in text and "pack 1: #3 (1 member)" in text, text[-3000:]


def test_diverging_member_fails_alone_and_the_sweep_says_so(tmp_path):
    """T = 1e-45 without the clip: -td/T overflows at that member's first update."""
    out = cli(
        "-m",
        f"hydra.sweep.dir={tmp_path / 's'}",
        "launcher=packed",
        "hydra.launcher.processes=1",
        "seed=1",
        "loss=smse",
        "loss.T=3,1e-45",
        "loss.clip=null",
        *TINY,
        cwd=tmp_path,
    )
    assert out.returncode != 0 and "run failed; see" in out.stderr  # the multirun reports the failed job
    runs = run_dirs(tmp_path / "s")
    [bad] = [p for n, p in runs.items() if "loss.T=1e-45" in n]
    [good] = [p for n, p in runs.items() if "loss.T=3" in n]
    assert summary(bad)["status"] == "failed" and "NaN or infinite" in summary(bad)["error"]
    assert summary(good)["status"] == "finished" and (good / "model.pt").exists()
    assert summary(good)["members"] == 2


@pytest.mark.slow
def test_unpackable_jobs_run_unpacked_with_a_note(tmp_path):
    out = cli(
        "-m",
        f"hydra.sweep.dir={tmp_path / 's'}",
        "launcher=packed",
        "algo=ddpg,td3",
        *[a for a in TINY if not a.startswith("algo=")],
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    text = out.stdout + out.stderr
    assert "#0 runs unpacked: it differs from every other job in more than seed and loss (algo)" in text
    assert all(
        summary(p)["status"] == "finished" and summary(p)["members"] == 1 for p in run_dirs(tmp_path / "s").values()
    )


def test_composed_jobs_pack_by_shape_and_a_job_of_its_own_shape_is_named_with_what_differs(tmp_path):
    """plan() on composed sweep jobs, in this process: two seeds of DDPG pack as one population;
    TD3 differs from them in more than seed and loss, so it runs unpacked, with a note naming the
    key (algo). The launcher computes the shape as compose_job does: shape_key of the config without
    its hydra node."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from asymq.config import CONF_DIR
    from asymq.rundir import shape_key
    from hydra_plugins.asymq_plugins.packed_launcher import Job, plan, task_config

    jobs = []
    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        for i, overrides in enumerate([["algo=ddpg", "seed=1"], ["algo=td3", "seed=1"], ["algo=ddpg", "seed=2"]]):
            cfg = hydra_compose("config", ["debug=tiny", *overrides], return_hydra_config=True)
            jobs.append(Job(i, overrides, cfg, str(tmp_path / f"run{i}"), key=repr(shape_key(task_config(cfg)))))
    packs, notes = plan(jobs, max_members=10, processes=1)
    assert [[j.idx for j in p] for p in packs] == [[0, 2], [1]]
    assert notes == ["#1 runs unpacked: it differs from every other job in more than seed and loss (algo)"]


def _launch(sweep_dir: Path, *args: str) -> subprocess.Popen:
    env = {**os.environ, "WANDB_MODE": "disabled", "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "asymq",
            "-m",
            f"hydra.sweep.dir={sweep_dir}",
            "launcher=packed",
            "hydra.launcher.processes=2",
            *args,
        ],
        cwd=sweep_dir.parent,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


@pytest.mark.slow
def test_killed_packed_sweep_resumes_every_member(tmp_path):
    """SIGTERM reaches both packs (two processes of two members); each checkpoints and stops. The
    relaunch resumes all four; rows up to the resume step are the uninterrupted run's, bit for bit
    (after it, episodes restart by design: the simulator state is not checkpointed). Under load the
    relaunch's two packs can drift apart, and the launcher then re-splits the slower one for the
    idle core: a second resume, further on. Rows up to the first resume are the first process's."""
    args = ["seed=1,2", "loss=smse", "loss.T=3,20", *TINY, "total_steps=600", "checkpoint_every=200", "eval_every=300"]
    d = tmp_path / "killed"
    d.mkdir()
    proc = _launch(d, *args)
    deadline = time.time() + 120
    while True:
        runs = run_dirs(d) if d.exists() else {}
        if len(runs) == 4 and all(
            (p / "summary.json").exists() and summary(p).get("checkpoint_step") for p in runs.values()
        ):
            break
        assert time.time() < deadline and proc.poll() is None, "no checkpoint in time"
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode != 0
    runs = run_dirs(d)
    assert all(summary(p)["status"] == "interrupted" for p in runs.values()), out[-2000:]
    again = _launch(d, *args)
    out, _ = again.communicate(timeout=120)
    assert again.returncode == 0, out[-3000:]
    ref = tmp_path / "ref"
    ref.mkdir()
    whole = _launch(ref, *args, "hydra.launcher.resplit=false")  # uninterrupted, even if its packs drift apart
    out, _ = whole.communicate(timeout=120)
    assert whole.returncode == 0, out[-3000:]
    for name, run in runs.items():
        s = summary(run)
        assert s["status"] == "finished" and len(s["segments"]) >= 2, s["segments"]
        first_resume = s["segments"][1]["from_step"]
        assert first_resume >= 200
        for csv, every in (("train.csv", 100), ("eval.csv", 300)):
            df, full = without_timing(run / csv), without_timing(run_dirs(ref)[name] / csv)
            assert list(df.step) == list(range(every, 601, every))
            before = df.step <= first_resume
            pd.testing.assert_frame_equal(df[before], full[before], rtol=0, atol=0)


@pytest.mark.slow
@pytest.mark.xdist_group("slurm")
def test_packed_slurm_sweep_is_two_jobs_of_two(slurm, tmp_path):
    d = tmp_path / "sweep"
    env = {**os.environ, "WANDB_MODE": "disabled"}
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "asymq",
            "-m",
            f"hydra.sweep.dir={d}",
            "launcher=packed_slurm",
            "hydra.launcher.max_members=2",
            "seed=1,2",
            "loss=smse",
            "loss.T=3,20",
            *TINY,
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    runs = run_dirs(d)
    assert len(runs) == 4
    jobs = {summary(p)["slurm_job_id"] for p in runs.values()}
    assert len(jobs) == 2 and None not in jobs  # 4 runs in 2 SLURM jobs
    for p in runs.values():
        s = summary(p)
        assert s["status"] == "finished" and s["members"] == 2 and (p / ".hydra" / "config.yaml").exists()
        assert list(pd.read_csv(p / "train.csv").step) == [100, 200, 300, 400]
