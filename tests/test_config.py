"""Tier 1: every config composes and validates; the paper's defaults arrive without typing them."""

import itertools

import pytest
from omegaconf import OmegaConf

from asymq.config import CONF_DIR, compose, options
from asymq.checks import validate
from asymq.config import ConfigError

ALGOS = ["ddpg", "td3", "sac_s", "sac_d", "avg", "redq"]
DISCRETE_ALGOS = ["dqn", "double_dqn"]
LOSSES = ["mse", "smse", "smse_star", "l1", "l2"]
ENVS = ["hopper", "walker2d", "halfcheetah", "ant", "humanoid", "swimmer", "pendulum"]
DISCRETE_ENVS = (
    ["cartpole"]
    + [f"minatar_{g}" for g in ("asterix", "breakout", "freeway", "seaquest", "space_invaders")]
    + [
        f"atari_{g}"
        for g in ("breakout", "space_invaders", "seaquest", "road_runner", "beam_rider", "riverraid", "asterix")
    ]
)
TABLE2 = {  # paper Table 2: (DDPG+SMSE, SAC-S+SMSE)
    "ant": (20, 5),
    "walker2d": (3, 5),
    "hopper": (3, 5),
    "swimmer": (50, 10),
    "humanoid": (20, 5),
    "halfcheetah": (50, 50),
}


def test_group_files_are_exactly_the_documented_choices():
    for group, names in (("algo", ALGOS + DISCRETE_ALGOS), ("loss", LOSSES), ("env", ENVS + DISCRETE_ENVS)):
        assert options(group) == sorted(names)


FAST_PAIRS = {("ddpg", "smse"), ("dqn", "smse")}  # the headline pair of each family: the fast tier's share


@pytest.mark.parametrize(
    "algo, loss",
    [
        p if p in FAST_PAIRS else pytest.param(*p, marks=pytest.mark.slow)
        for p in itertools.product(ALGOS + DISCRETE_ALGOS, LOSSES)
    ],
)
def test_every_algo_loss_env_composes_and_validates(algo, loss):
    for env in DISCRETE_ENVS if algo in DISCRETE_ALGOS else ENVS:
        cfg = compose([f"algo={algo}", f"loss={loss}", f"env={env}"])
        validate(cfg)
        assert cfg.algo.name == algo and cfg.loss.name == loss and cfg.env.name == env


def test_headline_defaults():
    cfg = compose()
    assert (cfg.algo.name, cfg.loss.name, cfg.env.id) == ("ddpg", "smse", "Hopper-v4")
    assert cfg.loss.T == 3 and cfg.loss.clip == 2 and cfg.total_steps == 1_000_000
    assert cfg.eval_episodes == 10 and cfg.wandb.mode == "disabled" and cfg.device == "auto"
    assert cfg.algo.learning_starts == 25_000 and cfg.algo.lr == 3e-4 and cfg.algo.policy_frequency == 2


@pytest.mark.parametrize(
    "env", [e if e in ("ant", "hopper") else pytest.param(e, marks=pytest.mark.slow) for e in sorted(TABLE2)]
)
def test_table2_temperatures_are_the_defaults_and_the_command_line_wins(env):
    ddpg_T, sac_T = TABLE2[env]
    assert compose(["algo=ddpg", "loss=smse", f"env={env}"]).loss.T == ddpg_T
    assert compose(["algo=sac_s", "loss=smse", f"env={env}"]).loss.T == sac_T
    assert compose(["algo=ddpg", "loss=smse", f"env={env}", "loss.T=7"]).loss.T == 7
    assert compose(["algo=td3", "loss=smse", f"env={env}"]).loss.T == 10  # no paper value: the loss's own
    assert compose(["algo=ddpg", "loss=l2", f"env={env}"]).loss.T == 1.5


@pytest.mark.slow  # composes all 20 envs
def test_step_budgets_and_versions_come_from_env_files():
    for env in ENVS + DISCRETE_ENVS:
        cfg = compose([f"env={env}"])
        expected = {"ant": 1_500_000, "pendulum": 30_000, "cartpole": 500_000}.get(
            env, 5_000_000 if env.startswith("minatar") else 10_000_000 if env.startswith("atari") else 1_000_000
        )
        assert cfg.total_steps == expected
        files = [CONF_DIR / "env" / f"{env}.yaml"] + [
            CONF_DIR / "env" / f"{b}.yaml"
            for b in OmegaConf.load(CONF_DIR / "env" / f"{env}.yaml").get("defaults", [])
            if b != "_self_"
        ]
        setting = next(f.read_text() for f in files if "total_steps:" in f.read_text())  # the file or its base
        assert "#" in setting.split("total_steps:")[1].split("\n")[0]  # with its source
    assert compose(["env=walker2d", "env.version=v5"]).env.id == "Walker2d-v5"
    assert compose(["env=ant", "total_steps=5000"]).total_steps == 5000


def test_the_cli_keys_users_type_exist():
    cfg = compose(["loss=smse_star"])
    for key in (
        "seed",
        "device",
        "total_steps",
        "algo.learning_starts",
        "algo.policy_frequency",
        "algo.num_critics",
        "algo.target",
        "eval_every",
        "eval_episodes",
        "checkpoint_every",
        "wandb.mode",
        "wandb.project",
        "loss.T",
        "loss.clip",
        "loss.ebr_low",
        "loss.ebr_high",
        "loss.multiplier",
        "loss.every",
    ):
        assert OmegaConf.select(cfg, key, default="missing") != "missing", key
    assert cfg.loss.every == cfg.algo.policy_frequency == 2
    assert compose(["loss=smse_star", "algo.policy_frequency=1"]).loss.every == 1
    assert compose(["loss.clip=null"]).loss.clip is None


def test_ensemble_defaults():
    redq, avg = compose(["algo=redq", "env=hopper"]).algo, compose(["algo=avg", "env=ant"]).algo
    assert (redq.num_critics, redq.num_min, redq.utd, redq.target, redq.actor_q) == (10, 2, 20, "min_subset", "mean")
    assert (avg.target, avg.num_critics, avg.utd) == ("mean", 10, 20)
    assert redq.learning_starts == avg.learning_starts == 5000 and redq.policy_frequency == 1
    assert (redq.target_entropy, avg.target_entropy) == (-1, -4)  # REDQ/MBPO table
    assert compose(["algo=redq", "env=pendulum"]).algo.target_entropy == "auto"
    assert compose(["algo=sac_s", "env=hopper"]).algo.target_entropy == "auto"


def test_td3_and_sac_d_are_their_parents_plus_knobs():
    ddpg, td3 = compose(["algo=ddpg"]).algo, compose(["algo=td3"]).algo
    assert (td3.num_critics, td3.policy_noise, td3.noise_clip) == (2, 0.2, 0.5)
    assert td3._target_ == ddpg._target_ and td3.lr == ddpg.lr
    sac_s, sac_d = compose(["algo=sac_s"]).algo, compose(["algo=sac_d"]).algo
    assert (sac_s.num_critics, sac_d.num_critics, sac_d.target) == (1, 2, "min")


@pytest.mark.parametrize(
    "overrides, words",
    [
        (["algo.target=median"], "algo.target must be one of min, mean"),
        (["algo=sac_s", "algo.actor_q=max"], "algo.actor_q must be min or mean"),
        (["algo.batch_size=0"], "algo.batch_size must be a whole number"),
        (["algo.utd=0"], "algo.utd"),
        (["eval_episodes=0"], "eval_episodes must be"),
        (["wandb.mode=cloud"], "wandb.mode must be"),
        (["device=tpu"], "device must be auto, cpu or cuda"),
        (["loss=smse_star", "loss.every=0"], "loss.every"),
        # a value of the wrong type is named before any comparison could raise a TypeError
        (["algo.lr=abc"], r"algo.lr must be a number \(got abc\)"),
        (["algo.gamma=true"], r"algo.gamma must be a number \(got true\)"),  # a bool passes 0 <= True <= 1
        (["algo.utd=abc"], "algo.utd must be a number"),
        (["algo=td3", "algo.policy_noise=x"], "algo.policy_noise must be a number"),
        (["algo=sac_s", "algo.autotune=maybe"], "algo.autotune must be true or false"),
        (["algo.hidden=[64,abc]"], "algo.hidden must be a list of whole numbers"),
        (["algo=dqn", "env=cartpole", "algo.target_every=1.5"], "algo.target_every must be a whole number"),
        (["loss.clip=abc"], "loss.clip must be a number or null"),
        (["algo.target=null"], "algo.target must be one of min, mean"),  # a string setting: its check names the values
    ],
)
def test_validation_names_the_fix(overrides, words):
    with pytest.raises(ConfigError, match=words):
        validate(compose(overrides))


@pytest.mark.parametrize(
    "overrides",
    [
        ["loss.T=null"],
        ["loss.clip=null"],
        ["algo.lr=1e-3"],
        ["loss.T=-5"],
        ["algo=sac_s", "algo.target_entropy=-2"],
        ["algo=sac_s", "algo.autotune=false"],
    ],
)
def test_validation_takes_every_documented_spelling(overrides):
    validate(compose(overrides))  # loss.T=null is T = ∞ (conf/loss/smse.yaml)


def test_run_dir_names_leave_out_what_the_one_table_says():
    """config.yaml's override_dirname.exclude_keys is asymq/config.py NOT_EXPERIMENT's "dirname"
    keys (a group as its sub-keys)."""
    from asymq.config import keys_where

    excluded = OmegaConf.load(CONF_DIR / "config.yaml").hydra.job.config.override_dirname.exclude_keys
    groups = {"wandb": ["wandb.mode", "wandb.project", "wandb.entity"]}
    assert sorted(excluded) == sorted(k for key in keys_where("dirname") for k in groups.get(key, [key]))
