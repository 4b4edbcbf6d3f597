"""Tier 2/3 through the real CLI: bad input, the headline command, resume after SIGKILL, W&B
offline, and multiruns with Hydra's basic launcher and submitit_local."""

from __future__ import annotations

import fcntl
import os
import pty
import select
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pandas as pd
import pytest
import wandb

from asymq.recorder import wandb_history
from conftest import SHORT, SMALL_NETS, cli, summary, wandb_records


BAD_INPUT = [
    (["loss.T=0"], "loss.T must be nonzero"),
    (["loss=l2", "loss.T=0"], "loss.T must be > 0 for l2"),
    (["loss.clip=1"], "loss.clip must be > 1"),
    (["loss=smse_star", "loss.ebr_low=0.99"], "loss.ebr_low must be below loss.ebr_high"),
    (["loss=smse_star", "loss.multiplier=1"], "loss.multiplier must be > 1"),
    (["total_steps=1000"], "total_steps (1000) must exceed algo.learning_starts (25000)"),
    (["device=cuda"], "no usable CUDA GPU; use device=cpu"),
    (["algo.num_critics=0"], "algo.num_critics must be >= 1"),
    (["env.version=v9"], "not a registered gymnasium environment"),
    (["algo=nope"], "sac_d"),
    (["loss=nope"], "smse_star"),
    (["env=nope"], "halfcheetah"),
    (["env=hoper"], "env=hoper names no env config (did you mean env=hopper?); choose from ant,"),
    (["--multirun", "loss=mse,smsee"], "loss=smsee names no loss config (did you mean loss=smse?)"),
    (["env=_mujoco"], "env=_mujoco names no env config; choose from"),  # a private base is no choice
    (["loss.tau=1"], "loss.tau is not a key of loss=smse (its keys: T, clip)"),
    (["totl_steps=5"], "totl_steps is not a key of the config (did you mean total_steps?)"),
    (
        ["algo=td3", "algo.policy_nois=0.1"],
        "algo.policy_nois is not a key of algo=td3 (did you mean algo.policy_noise?)",
    ),
    (["--multirun", "seed=1,2", "bias.point=3"], "bias.point is not a key of bias (did you mean bias.points?)"),
    (["bais.points=3"], "bais is not a key of the config (did you mean bias?); correct its name"),
    (["loss=mse", "loss.T=5"], "loss=mse has no keys; remove loss.T."),
    (
        ["env.max_episode_steps=100"],
        "env.max_episode_steps is an optional key that env=hopper does not set; "
        "add it with +env.max_episode_steps=VALUE.",
    ),
    (["sweep=null"], "sweep=null names no sweep config; leave sweep out (or write ~sweep) for none."),
    (["algo.hidden=[]"], "algo.hidden=[] leaves the networks linear"),  # not a linear critic
    (["algo.hidden=[0]"], "algo.hidden must list layer widths, each a whole number >= 1 (got [0])"),
    (["algo.hidden=[-5]"], "algo.hidden must list layer widths, each a whole number >= 1 (got [-5])"),
    (["algo.buffer_size=1"], "algo.buffer_size=1 holds too few transitions"),
    ([f"loss.T={'9' * 401}"], "loss.T must be a number or null"),  # past float's range
    (["env=pendulum", "env.id=CartPole-v1"], "env.id=CartPole-v1 has discrete actions, but env=pendulum"),
    (["hydra.run.dir="], "hydra.run.dir= is empty (an unset shell variable?)"),  # would train into the cwd
]
# The fast tier's share: refusals before Hydra starts (a choice or key that does not exist, an empty
# run dir) and one that Hydra composes and the run's checks refuse; each of the others starts torch.
FAST_BAD_INPUT = {
    "loss.T=0",
    "algo=nope",
    "env=hoper",
    "--multirun loss=mse,smsee",
    "env=_mujoco",
    "totl_steps=5",
    "sweep=null",
    "hydra.run.dir=",
}


@pytest.mark.parametrize(
    "overrides, words",
    [c if " ".join(c[0]) in FAST_BAD_INPUT else pytest.param(*c, marks=pytest.mark.slow) for c in BAD_INPUT],
)
def test_bad_input_fails_fast_with_one_sentence(overrides, words, tmp_path):
    if "device=cuda" in overrides and __import__("torch").cuda.is_available():
        pytest.skip("this machine has a GPU")
    out = cli(f"hydra.run.dir={tmp_path / 'run'}", "env=hopper", *overrides, cwd=tmp_path, timeout=60)
    assert out.returncode != 0
    assert words in out.stderr, out.stderr
    # it stopped before anything expensive: no env stepped, nothing trained, logged or checkpointed
    made = [
        p.name
        for pattern in ("train.csv", "eval.csv", "summary.json", "*.pt", "wandb")
        for p in (tmp_path / "run").glob(pattern)
    ]
    assert not made and "steps/s" not in out.stderr
    assert not (tmp_path / "run").exists()  # a refused command leaves no run dir behind, not even its log


def test_the_entry_point_refuses_a_misspelt_choice_in_one_sentence_before_hydra_starts(tmp_path, monkeypatch, capsys):
    """``python -m asymq env=hoper`` (asymq/__main__.py, run in this process as ``-m`` runs it): exit
    status 2 and one sentence with the likely fix, and no run directory made."""
    import runpy

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("WANDB_SERVICE", raising=False)  # the entry point drops an inherited one
    monkeypatch.setattr(sys, "argv", ["asymq", f"hydra.run.dir={tmp_path / 'run'}", "env=hoper"])
    with pytest.raises(SystemExit) as stopped:
        runpy.run_module("asymq", run_name="__main__", alter_sys=True)
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: env=hoper names no env config (did you mean env=hopper?)") and err.count("\n") == 1, (
        err
    )
    assert not list(tmp_path.iterdir())


def test_a_refused_command_leaves_no_run_dir_but_a_dir_with_logs_is_kept(tmp_path, monkeypatch):
    """asymq.__main__.leave_nothing after a refusal: a run dir holding only Hydra's log and .hydra/
    goes, with its parents up to the working directory once they are empty; one with a CSV stays."""
    from asymq.__main__ import leave_nothing

    monkeypatch.chdir(tmp_path)
    refused = tmp_path / "outputs" / "date" / "run"
    (refused / ".hydra").mkdir(parents=True)
    (refused / "__main__.log").write_text("")
    (tmp_path / "outputs" / "other").mkdir()
    leave_nothing(refused)
    assert not (tmp_path / "outputs" / "date").exists() and (tmp_path / "outputs" / "other").exists()
    logged = tmp_path / "logged"
    (logged / ".hydra").mkdir(parents=True)
    (logged / "train.csv").write_text("step\n100\n")
    leave_nothing(logged)
    assert (logged / "train.csv").exists() and (logged / ".hydra").exists()


def test_help_lists_each_groups_choices_without_the_private_bases_then_the_config(tmp_path):
    out = cli("algo=td3", "--help", cwd=tmp_path, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert "algo: avg, ddpg, double_dqn, dqn, redq, sac_d, sac_s, td3" in lines
    assert "loss: l1, l2, mse, smse, smse_star" in lines
    assert "launcher: basic, packed, packed_slurm, slurm, submitit_local" in lines
    assert "_mujoco" not in out.stdout and "_offpolicy" not in out.stdout
    config = out.stdout.split("== The config of this command")[1]
    assert "name: td3" in config and "policy_noise: 0.2" in config  # the config the overrides compose
    assert not list(tmp_path.iterdir())  # help trains nothing and writes nothing


@pytest.mark.slow
def test_headline_command_starts_with_the_paper_settings_and_a_progress_bar(tmp_path):
    """``python -m asymq`` with no arguments: DDPG + SMSE (T=3, Table 2) on Hopper-v4 for 1M steps,
    showing a progress bar on a terminal; stopped once it has made progress."""
    pid, fd = pty.fork()
    if pid == 0:  # child: the command, on a 120-column pseudo-terminal, from another directory
        fcntl.ioctl(1, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
        os.chdir(tmp_path)
        os.environ["WANDB_MODE"] = "disabled"
        os.execv(sys.executable, [sys.executable, "-m", "asymq", "hydra.run.dir=headline"])
    output, deadline = b"", time.time() + 120
    run = tmp_path / "headline"
    try:
        while time.time() < deadline:
            if select.select([fd], [], [], 0.5)[0]:
                try:
                    output += os.read(fd, 4096)
                except OSError:
                    break
            if (run / "train.csv").exists() and len(pd.read_csv(run / "train.csv")) >= 2 and b"step/s" in output:
                break
    finally:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
    text = output.decode(errors="replace")
    assert "step/s" in text and "/1000000" in text, text[-2000:]
    config = (run / ".hydra" / "config.yaml").read_text()
    for line in ("name: ddpg", "name: smse", "T: 3", "id: Hopper-v4", "total_steps: 1000000"):
        assert line in config, line
    assert summary(run)["status"] == "running"


@pytest.mark.slow
def test_resume_after_sigkill_finishes_with_every_step_once(tmp_path):
    run = tmp_path / "run"
    args = [
        f"hydra.run.dir={run}",
        "env=pendulum",
        SMALL_NETS,
        "total_steps=3000",
        "algo.learning_starts=300",
        "eval_every=1000",
        "eval_episodes=1",
        "checkpoint_every=1000",
        "log_every=100",
    ]
    env = {**os.environ, "WANDB_MODE": "disabled"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "asymq", *args],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.time() + 240
        while not (run / "checkpoint.pt").exists() and time.time() < deadline:
            time.sleep(0.2)
        assert (run / "checkpoint.pt").exists()
        while len(pd.read_csv(run / "train.csv")) < 13 and time.time() < deadline:  # past the checkpoint
            time.sleep(0.2)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert summary(run)["status"] == "running"
    out = cli(*args, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    s = summary(run)
    assert s["status"] == "finished" and s["resumed_from_step"] in (1000, 2000)
    assert list(pd.read_csv(run / "train.csv").step) == list(range(100, 3001, 100))
    assert list(pd.read_csv(run / "eval.csv").step) == [1000, 2000, 3000]
    assert (run / "model.pt").exists() and not (run / "checkpoint.pt").exists()
    again = cli(*args, cwd=tmp_path)  # a finished run is not redone or overwritten
    assert again.returncode == 2 and "already holds a finished run" in again.stderr


@pytest.mark.slow
def test_wandb_offline_run_makes_a_dashboard_and_resumes_into_the_same_run(tmp_path):
    run = tmp_path / "run"
    settings = [
        "env=pendulum",
        SMALL_NETS,
        "algo.learning_starts=200",
        "eval_every=250",
        "eval_episodes=2",
        "log_every=100",
        "total_steps=3000",
        "checkpoint_every=1000",
    ]  # spelled out: the W&B group name holds them
    args = [f"hydra.run.dir={run}", *settings, "wandb.mode=offline"]
    # A W&B service left running by the caller (WANDB_SERVICE, inherited from a process that ran
    # wandb.setup) outlives the killed run and would keep its run id "in use" against the resume.
    wandb.setup().ensure_service()
    env = {**os.environ, "WANDB_MODE": "offline"}
    assert env.get("WANDB_SERVICE")
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "asymq", *args],
            cwd=tmp_path,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        deadline = time.time() + 240
        while not (run / "checkpoint.pt").exists() and time.time() < deadline:
            time.sleep(0.2)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        out = subprocess.run(
            [sys.executable, "-m", "asymq", *args], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
        )
    finally:
        wandb.teardown()
    assert out.returncode == 0, out.stderr[-3000:]
    dirs = sorted((run / "wandb").glob("offline-run-*"))
    assert len(dirs) == 2 and len({d.name.rsplit("-", 1)[1] for d in dirs}) == 1  # one run id: resumed
    records = wandb_records(run)
    runs = [r.run for r in records if r.WhichOneof("record_type") == "run"]
    assert runs and {r.run_id for r in runs} == {dirs[0].name.rsplit("-", 1)[1]}
    first = runs[-1]
    group = "Pendulum-v1/ddpg/smse(T=10,clip=2)," + ",".join(sorted(settings[1:]))  # everything but the seed
    assert len(group) > 128 and first.run_group == group[:111] + first.run_group[111:]  # W&B's limit: hashed tail
    assert len(first.run_group) == 128
    assert first.job_type == "ddpg+smse" and list(first.tags) == ["pendulum", "ddpg", "smse"]
    metrics = {
        (m.metric.glob_name or m.metric.name): m.metric.step_metric
        for m in records
        if m.WhichOneof("record_type") == "metric"
    }
    assert metrics["train/*"] == metrics["eval/*"] == "step"
    history = [
        {i.key or "/".join(i.nested_key): i.value_json for i in r.history.item}
        for r in records
        if r.WhichOneof("record_type") == "history"
    ]
    assert any("eval/return_mean" in h for h in history) and any("train/critic_loss" in h for h in history)
    summaries = {
        u.key or "/".join(u.nested_key): u.value_json
        for r in records
        if r.WhichOneof("record_type") == "summary"
        for u in r.summary.update
    }
    assert float(summaries["final_eval_return"]) == pytest.approx(summary(run)["final_eval_return"])
    # The killed segment's file may hold nothing at all: the resume replays what W&B lacks, so the
    # W&B run holds every CSV row, and each row up to the resume step exactly once.
    rows, resumed = wandb_history(run), summary(run)["resumed_from_step"]
    for prefix in ("train", "eval"):
        logged = [r["step"] for r in rows if any(k.startswith(prefix + "/") for k in r)]
        assert set(pd.read_csv(run / f"{prefix}.csv").step) <= set(logged)
        early = [s for s in logged if s <= resumed]
        assert (
            len(early) == len(set(early)) == len([s for s in pd.read_csv(run / f"{prefix}.csv").step if s <= resumed])
        )


def _finished_runs(sweep: Path, keys: tuple[str, ...]) -> list[str]:
    """The finished runs' directory names (Hydra's override_dirname), cut down to ``keys``."""
    names = [p.parent.name for p in sweep.glob("*/summary.json") if summary(p.parent)["status"] == "finished"]
    return sorted(",".join(kv for kv in n.split(",") if kv.split("=")[0] in keys) for n in names)


@pytest.mark.slow
def test_multirun_basic_launcher(tmp_path):
    sweep = tmp_path / "sweep"
    out = cli("-m", f"hydra.sweep.dir={sweep}", *SHORT, SMALL_NETS, "loss.T=3,5", "seed=1,2", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert _finished_runs(sweep, ("loss.T", "seed")) == [
        "loss.T=3,seed=1",
        "loss.T=3,seed=2",
        "loss.T=5,seed=1",
        "loss.T=5,seed=2",
    ]
    [run] = [p for p in sweep.iterdir() if "loss.T=5" in p.name and "seed=2" in p.name]
    assert "- seed=2" in (run / ".hydra" / "overrides.yaml").read_text()
    before = {p: p.read_bytes() for p in sweep.rglob("*.csv")}
    again = cli("-m", f"hydra.sweep.dir={sweep}", *SHORT, SMALL_NETS, "loss.T=3,5", "seed=1,2", cwd=tmp_path)
    assert again.returncode == 0 and again.stdout.count("already holds a finished run") == 4
    assert {p: p.read_bytes() for p in sweep.rglob("*.csv")} == before  # relaunch: skipped, not redone


@pytest.mark.slow
@pytest.mark.parametrize("launcher", ["hydra/launcher=submitit_local", "launcher=submitit_local"])
def test_multirun_submitit_local(launcher, tmp_path):
    sweep = tmp_path / "sweep"
    out = cli("-m", f"hydra.sweep.dir={sweep}", launcher, *SHORT, SMALL_NETS, "loss.T=3,5", cwd=tmp_path, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert _finished_runs(sweep, ("loss.T",)) == ["loss.T=3", "loss.T=5"]
