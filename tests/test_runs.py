"""Tier 2: real short runs on Pendulum-v1 (in-process): every algo × loss, learning, files,
reproducibility, population independence, divergence, checkpoint and resume."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import torch

from asymq import checkpoint
from asymq.recorder import EVAL_COLUMNS, TRAIN_COLUMNS
from asymq.config import ConfigError
from asymq.rundir import population
from asymq.train import train
from asymq.trainer import Trainer

from conftest import short_cfg, summary, without_timing

ALGOS = ["ddpg", "td3", "sac_s", "sac_d"]
LOSSES = ["mse", "smse", "smse_star", "l1", "l2"]


def fast_if(keep, values):
    """``values`` as parameters, those for which ``keep`` is false marked slow: the fast tier trains
    one run (DDPG+SMSE) and checks every file of it; the full tier, every algo and loss."""
    return [
        v if keep(v) else pytest.param(*(v if isinstance(v, tuple) else (v,)), marks=pytest.mark.slow) for v in values
    ]


@pytest.fixture(scope="session")
def finished(tmp_path_factory):
    """``finished(algo, loss)``: the run dir of a short Pendulum run of that pair, trained once per
    test process and shared by the tests below, each of which checks one thing of it."""
    runs = {}

    def run(algo: str, loss: str):
        if (algo, loss) not in runs:
            d = tmp_path_factory.mktemp(f"{algo}_{loss}")
            [final] = train(population([short_cfg(f"algo={algo}", f"loss={loss}")], [d]))
            runs[algo, loss] = d, final
        return runs[algo, loss]

    return run


@pytest.mark.parametrize(
    "algo, loss", fast_if(lambda p: p == ("ddpg", "smse"), [(a, loss) for a in ALGOS for loss in LOSSES])
)
def test_every_algo_and_loss_finishes_with_its_files(algo, loss, finished):
    run, final = finished(algo, loss)
    s = summary(run)
    assert final is not None and math.isfinite(final)
    assert s["status"] == "finished" and s["step"] == 500 and s["final_eval_return"] == final
    assert [n for n in (".hydra/config.yaml", "train.csv", "eval.csv", "model.pt") if not (run / n).exists()] == []
    assert not (run / checkpoint.FILE).exists()  # dropped once the run finished


@pytest.mark.parametrize("algo", fast_if(lambda a: a == "ddpg", ALGOS))
def test_train_csv_has_a_row_every_log_every_with_finite_metrics(algo, finished):
    df = pd.read_csv(finished(algo, "smse")[0] / "train.csv")
    assert list(df.step) == [100, 200, 300, 400, 500] and set(TRAIN_COLUMNS) <= set(df.columns)
    last = df.iloc[-1]
    assert [
        c for c in ("critic_loss", "actor_loss", "q_mean", "ebr", "w_min", "w_max", "sps") if not math.isfinite(last[c])
    ] == []


@pytest.mark.parametrize("algo", fast_if(lambda a: a == "ddpg", ALGOS))
def test_train_csv_counts_the_episodes_that_ended(algo, finished):
    df = pd.read_csv(finished(algo, "smse")[0] / "train.csv")
    assert df.episode_return.notna().sum() >= 2 and (df.episode_length.dropna() == 200).all()  # Pendulum: 200 steps


@pytest.mark.parametrize(
    "loss, T", fast_if(lambda p: p[0] == "smse", [("mse", math.inf), ("smse", 10.0), ("l1", 10.0), ("l2", 1.5)])
)
def test_temperature_column_is_the_losss_fixed_T(loss, T, finished):
    assert (pd.read_csv(finished("ddpg", loss)[0] / "train.csv")["T"].iloc[2:] == T).all()


@pytest.mark.slow
def test_smse_star_moves_T_by_factors_of_its_multiplier(finished):
    T = pd.read_csv(finished("ddpg", "smse_star")[0] / "train.csv")["T"].iloc[2:]
    steps = np.log(T / 10.0) / np.log(1.01)  # from its initial 10, by 1.01 per update
    assert not (T == 10.0).all() and np.allclose(steps, np.round(steps), atol=1e-2)


@pytest.mark.parametrize("algo", fast_if(lambda a: a == "ddpg", ALGOS))
def test_eval_csv_has_a_row_every_eval_every(algo, finished):
    ev = pd.read_csv(finished(algo, "smse")[0] / "eval.csv")
    assert list(ev.columns) == list(EVAL_COLUMNS) and list(ev.step) == [250, 500]


@pytest.mark.parametrize("algo", fast_if(lambda a: a == "ddpg", ALGOS))
def test_model_holds_one_member(algo, finished):
    model = torch.load(finished(algo, "smse")[0] / "model.pt", weights_only=True)
    assert all(v.shape[0] == 1 for v in model.values() if v.dim())


@pytest.mark.slow
@pytest.mark.parametrize("algo, steps", [("ddpg", 9000), ("td3", 9000), ("sac_s", 8000)])
def test_learns_pendulum(algo, steps, tmp_run):
    """Each family learns Pendulum-v1 to above −400 (random policy: about −1200) within the budget,
    with 64-64 networks (SMALL_NETS), learning_starts 1000 and SMSE at T=10: its best evaluation
    (every 1000 steps, 5 episodes) passes the bar; the best, since single evaluations are noisy (TD3
    seed 1 scores −304, −1256, −182 at 7k, 8k, 9k steps). On the AMD EPYC VM seeds 1-3 of each pass;
    the closest is DDPG seed 2, −399 at 9k (seed 1, the test's: −336 at 7k)."""
    cfg = short_cfg(
        f"algo={algo}",
        "loss=smse",
        f"total_steps={steps}",
        "algo.learning_starts=1000",
        "eval_every=1000",
        "eval_episodes=5",
        "log_every=1000",
    )
    train(population([cfg], [tmp_run]))
    best = summary(tmp_run)["best_eval_return"]
    assert best > -400, f"{algo} reached only {best:.0f}"


@pytest.mark.slow
@pytest.mark.parametrize("algo, loss", [("td3", "smse"), ("sac_s", "smse_star")])
def test_same_seed_same_csv(algo, loss, tmp_path):
    runs = [tmp_path / "a", tmp_path / "b"]
    for d in runs:
        train(population([short_cfg(f"algo={algo}", f"loss={loss}")], [d]))
    for name in ("train.csv", "eval.csv"):
        pd.testing.assert_frame_equal(without_timing(runs[0] / name), without_timing(runs[1] / name))
    other = tmp_path / "c"
    train(population([short_cfg(f"algo={algo}", f"loss={loss}", "seed=2")], [other]))
    assert not without_timing(other / "train.csv").equals(without_timing(runs[0] / "train.csv"))


@pytest.mark.slow
def test_population_member_matches_lone_run(tmp_path):
    """Members differing in seed and loss parameters train as one population; each matches its lone
    run. The batched matmuls run the same kernel per member on CPU, so the match is exact."""
    settings = [("seed=1", "loss.T=3"), ("seed=2", "loss.T=20"), ("seed=3", "loss.T=-5")]
    cfgs = [short_cfg("algo=td3", "loss=smse_star", *s) for s in settings]
    pop_dirs = [tmp_path / f"pop{i}" for i in range(3)]
    results = train(population(cfgs, pop_dirs))
    lone = tmp_path / "lone"
    [lone_result] = train(population([short_cfg("algo=td3", "loss=smse_star", *settings[1])], [lone]))
    assert results[1] == lone_result
    for name in ("train.csv", "eval.csv"):
        pd.testing.assert_frame_equal(without_timing(pop_dirs[1] / name), without_timing(lone / name), rtol=0, atol=0)
    assert len({r for r in results}) == 3  # and the members did differ
    assert summary(pop_dirs[0])["members"] == 3


@pytest.mark.slow
@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_mixed_loss_population_members_match_lone_runs(precision, tmp_path):
    """One population of five losses (a Table-1 row): each member's files equal its lone run's, bit
    for bit, at fp32 and at bf16 (the bf16 batched matmuls also run one kernel per member on CPU),
    and SMSE*'s T, EBR and the loss columns are its own, over 100 updates (cheap where bf16 is emulated)."""
    losses = ["mse", "smse", "smse_star", "l1", "l2"]
    cfgs = [
        short_cfg("algo=ddpg", f"loss={loss}", f"seed={i + 1}", f"precision={precision}", "total_steps=300")
        for i, loss in enumerate(losses)
    ]
    pop_dirs = [tmp_path / f"pop_{loss}" for loss in losses]
    results = train(population(cfgs, pop_dirs))
    for i in (0, 2, 3):
        lone = tmp_path / f"lone_{losses[i]}"
        [lone_result] = train(population([cfgs[i]], [lone]))
        assert results[i] == lone_result
        for name in ("train.csv", "eval.csv"):
            pd.testing.assert_frame_equal(
                without_timing(pop_dirs[i] / name), without_timing(lone / name), rtol=0, atol=0
            )
    T = [pd.read_csv(d / "train.csv")["T"].iloc[-1] for d in pop_dirs]
    assert T[0] == math.inf and T[1] == 10 and T[2] != 10 and T[4] == 1.5
    assert summary(pop_dirs[0])["members"] == 5 and summary(pop_dirs[0])["precision"] == precision


@pytest.mark.slow
def test_mixed_loss_member_resumes_alone(tmp_path, monkeypatch):
    """A mixed population's member checkpoints hold each member's own loss state as its lone run
    would (SMSE*'s T and update count; nothing for MSE), so each member resumes alone, to the
    numbers of a lone run interrupted at the same step."""
    cfgs = [
        short_cfg("algo=ddpg", loss, f"seed={i + 1}", "checkpoint_every=300", "total_steps=600")
        for i, loss in enumerate(["loss=mse", "loss=smse_star"])
    ]
    original_save = Trainer.save_checkpoint

    def save_then_crash(self):
        original_save(self)
        raise Crash

    packed, lone = [tmp_path / "packed0", tmp_path / "packed1"], [tmp_path / "lone0", tmp_path / "lone1"]
    monkeypatch.setattr(Trainer, "save_checkpoint", save_then_crash)
    for group_cfgs, group_dirs in [(cfgs, packed), ([cfgs[0]], [lone[0]]), ([cfgs[1]], [lone[1]])]:
        with pytest.raises(Crash):
            train(population(group_cfgs, group_dirs))
    monkeypatch.setattr(Trainer, "save_checkpoint", original_save)
    states = [checkpoint.load(d / checkpoint.FILE) for d in packed]
    assert states[0]["agent"]["loss"] == {} and set(states[1]["agent"]["loss"]) == {"T", "updates"}
    for cfg, p, alone in zip(cfgs, packed, lone):
        train(population([cfg], [p]))  # the packed member, resumed on its own
        train(population([cfg], [alone]))
        assert summary(p)["resumed_from_step"] == 300
        for name in ("train.csv", "eval.csv"):
            pd.testing.assert_frame_equal(without_timing(p / name), without_timing(alone / name), rtol=0, atol=0)


def test_population_rejects_runs_of_another_shape(tmp_path):
    with pytest.raises(ConfigError, match="differ only in seed and loss, not in algo"):
        train(population([short_cfg("algo=ddpg"), short_cfg("algo=td3")], [tmp_path / "a", tmp_path / "b"]))


@pytest.mark.slow
def test_divergent_member_fails_alone(tmp_path):
    """T so small that -td/T overflows: that member's loss is NaN at its first update."""
    cfgs = [short_cfg("seed=1", "loss.T=3"), short_cfg("seed=2", "loss.T=1e-45", "loss.clip=null")]
    dirs = [tmp_path / "ok", tmp_path / "nan"]
    results = train(population(cfgs, dirs))
    assert results[0] is not None and results[1] is None
    bad = summary(dirs[1])
    assert bad["status"] == "failed" and "NaN or infinite at step 202" in bad["error"]
    assert (dirs[1] / "train.csv").exists() and not (dirs[1] / "model.pt").exists()
    assert summary(dirs[0])["status"] == "finished" and (dirs[0] / "model.pt").exists()
    lone = tmp_path / "lone"
    train(population([short_cfg("seed=1", "loss.T=3")], [lone]))
    pd.testing.assert_frame_equal(without_timing(dirs[0] / "eval.csv"), without_timing(lone / "eval.csv"))


class Crash(Exception):
    pass


def test_checkpoint_holds_everything_and_resume_continues(tmp_run, monkeypatch):
    """A run that dies right after its checkpoint at step 300 resumes there: same agent, optimizer,
    SMSE* T, buffer and random streams, no repeated warm-up, every CSV step once."""
    cfg = short_cfg("algo=sac_s", "loss=smse_star", "checkpoint_every=300", "total_steps=600")
    saved = {}
    original_save = Trainer.save_checkpoint

    def save_then_crash(self):
        original_save(self)
        saved.update(agent=self.agent.member_checkpoint(0), credit=self.credit)
        raise Crash

    monkeypatch.setattr(Trainer, "save_checkpoint", save_then_crash)
    with pytest.raises(Crash):
        train(population([cfg], [tmp_run]))
    assert summary(tmp_run)["status"] == "failed"
    monkeypatch.setattr(Trainer, "save_checkpoint", original_save)

    loaded = {}
    original_load = Trainer.load_checkpoints

    def load_and_look(self, states):
        original_load(self, states)
        loaded.update(step=self.step, agent=self.agent.member_checkpoint(0), credit=self.credit)

    monkeypatch.setattr(Trainer, "load_checkpoints", load_and_look)
    [final] = train(population([cfg], [tmp_run]))
    assert final is not None and loaded["step"] == 300 and loaded["credit"] == saved["credit"]
    a, b = list(_tensors(saved["agent"])), list(_tensors(loaded["agent"]))
    assert len(a) == len(b) > 20 and all(torch.equal(x, y) for x, y in zip(a, b))
    s = summary(tmp_run)
    assert s["status"] == "finished" and s["resumed_from_step"] == 300
    df = pd.read_csv(tmp_run / "train.csv")
    assert list(df.step) == [100, 200, 300, 400, 500, 600]
    assert df.critic_loss.iloc[3:].notna().all()  # updates resume at once, no second warm-up
    assert list(pd.read_csv(tmp_run / "eval.csv").step) == [250, 500, 600]


def _tensors(tree):
    if isinstance(tree, torch.Tensor):
        yield tree
    elif isinstance(tree, dict):
        for k in sorted(tree, key=str):
            yield from _tensors(tree[k])
    elif isinstance(tree, (list, tuple)):
        for v in tree:
            yield from _tensors(v)


def test_buffer_survives_the_checkpoint(tmp_run, monkeypatch):
    cfg = short_cfg("checkpoint_every=300", "total_steps=600")
    seen = {}
    original_save = Trainer.save_checkpoint

    def save_then_crash(self):
        original_save(self)
        seen["rows"] = [t.clone() for t in (self.buffer.obs, self.buffer.action, self.buffer.reward)]
        seen["count"] = self.buffer.count.copy()
        raise Crash

    monkeypatch.setattr(Trainer, "save_checkpoint", save_then_crash)
    with pytest.raises(Crash):
        train(population([cfg], [tmp_run]))
    state = checkpoint.load(tmp_run / checkpoint.FILE)
    stream = state["buffer"]["streams"][0]
    n = stream["obs"].shape[0]
    assert n == 300 + 1 + 1  # 300 transitions, the first observation, the final one of episode 1
    assert stream["valid_rows"].shape[0] == seen["count"][0] == 300
    for saved, live in zip((stream[k] for k in ("obs", "action", "reward")), seen["rows"]):
        assert torch.equal(saved, live[0, :n])


def test_finished_run_is_not_overwritten(tmp_run):
    train(population([short_cfg()], [tmp_run]))
    before = {p.name: p.read_bytes() for p in tmp_run.rglob("*") if p.is_file()}
    with pytest.raises(ConfigError, match="already holds a finished run"):
        train(population([short_cfg("loss.T=3")], [tmp_run]))
    after = {p.name: p.read_bytes() for p in tmp_run.rglob("*") if p.is_file()}
    assert before == after


def test_resume_with_other_settings_is_refused(tmp_run, monkeypatch):
    monkeypatch.setattr(Trainer, "save_checkpoint", _save_and_crash(Trainer.save_checkpoint))
    with pytest.raises(Crash):
        train(population([short_cfg("checkpoint_every=300")], [tmp_run]))
    with pytest.raises(ConfigError, match=r"other settings \(loss.T\)"):
        train(population([short_cfg("checkpoint_every=300", "loss.T=3")], [tmp_run]))


def _save_and_crash(original):
    def wrapped(self):
        original(self)
        raise Crash

    return wrapped


@pytest.mark.slow
def test_a_run_dir_in_use_is_refused(tmp_run):
    from asymq.rundir import lock_run_dir

    held = lock_run_dir(tmp_run)
    with pytest.raises(ConfigError, match="another process is training in"):
        train(population([short_cfg()], [tmp_run]))
    held.close()
    train(population([short_cfg()], [tmp_run]))
    assert summary(tmp_run)["status"] == "finished"


@pytest.mark.slow
def test_restart_without_checkpoint_keeps_other_settings_records(tmp_run, monkeypatch):
    """Killed before its first checkpoint: the same command starts over, another one is refused."""

    def crash(self):
        raise Crash

    monkeypatch.setattr(Trainer, "_finish", crash)
    with pytest.raises(Crash):
        train(population([short_cfg()], [tmp_run]))
    monkeypatch.undo()
    with pytest.raises(ConfigError, match=r"other settings \(seed\)"):
        train(population([short_cfg("seed=5")], [tmp_run]))
    train(population([short_cfg()], [tmp_run]))
    assert list(pd.read_csv(tmp_run / "train.csv").step) == [100, 200, 300, 400, 500]
