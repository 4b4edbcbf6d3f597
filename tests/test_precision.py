"""precision=bf16: which layers run in bf16, what stays fp32, end-to-end runs of every agent family,
and member independence at bf16."""

from __future__ import annotations

import copy
import math

import pandas as pd
import pytest
import torch

from asymq.buffer import Batch
from asymq.config import compose
from asymq.nets import EnsembleConv2d, EnsembleLinear
from asymq.machine import cpu_id, machine, native_bf16
from asymq.build import build_loss, make_agent, set_numerics
from asymq.checks import validate
from asymq.config import ConfigError
from asymq.rundir import population
from asymq.train import train
from asymq import envs

from conftest import short_cfg, summary, without_timing

MINATAR = [
    "env=minatar_breakout",
    "total_steps=600",
    "algo.learning_starts=300",
    "eval_every=100000",
    "eval_episodes=1",
    "log_every=100",
]


def agent_of(*overrides: str):
    cfg = compose(["env=pendulum", *overrides])
    return make_agent(cfg, envs.spec_of(cfg.env), build_loss([cfg.loss]), [1], torch.device("cpu"))


def layer_dtypes(agent, obs: torch.Tensor, action: torch.Tensor | None):
    """{layer name: dtype of its output} over one critic and one actor forward pass."""
    seen, hooks = {}, []
    for name, m in agent.named_modules():
        if isinstance(m, (EnsembleLinear, EnsembleConv2d)):
            hooks.append(m.register_forward_hook(lambda mod, inp, out, name=name: seen.__setitem__(name, out.dtype)))
    with torch.no_grad():
        if action is None:
            agent.critic(obs)
        else:
            agent.critic(obs, action)
            agent.greedy(obs)
    for h in hooks:
        h.remove()
    return seen


@pytest.mark.parametrize("algo", ["ddpg", "sac_s"])
def test_bf16_runs_hidden_layers_in_bf16_and_keeps_heads_and_state_fp32(algo):
    agent = agent_of(f"algo={algo}", "precision=bf16", "algo.hidden=[32,32]")
    seen = layer_dtypes(agent, torch.randn(1, 4, 3), torch.rand(1, 4, 1))
    heads = {n for n in seen if n.endswith(("layers.2", "mean", "log_std"))}
    assert heads and all(seen[n] == torch.float32 for n in heads)
    assert all(d == torch.bfloat16 for n, d in seen.items() if n not in heads)
    assert all(p.dtype == torch.float32 for p in agent.parameters())
    fp32 = agent_of(f"algo={algo}", "algo.hidden=[32,32]")
    assert all(d == torch.float32 for d in layer_dtypes(fp32, torch.randn(1, 4, 3), torch.rand(1, 4, 1)).values())


def test_bf16_td_errors_losses_and_adam_state_are_fp32():
    agent = agent_of("algo=ddpg", "loss=smse_star", "precision=bf16", "algo.hidden=[32,32]")
    b = Batch(
        torch.randn(1, 8, 3),
        torch.rand(1, 8, 1) * 2 - 1,
        torch.randn(1, 8),
        torch.randn(1, 8, 3),
        torch.full((1, 8), 0.99),
    )
    metrics = agent.critic_step(b, 0)
    assert all(v.dtype == torch.float32 for v in metrics.values())
    assert agent.critic(b.obs, b.action).dtype == torch.float32 and agent.td_target(b).dtype == torch.float32
    state = agent.optims["critic"].state
    assert state and all(s["exp_avg"].dtype == torch.float32 for s in state.values())


@pytest.mark.parametrize(
    "overrides",
    [
        ["algo=ddpg", "loss=smse"],
        *(
            pytest.param(o, marks=pytest.mark.slow)
            for o in (
                ["algo=sac_s", "loss=smse_star"],
                ["algo=redq", "loss=mse", "algo.utd=2", "total_steps=300"],
                ["algo=dqn", "loss=smse", *MINATAR],
            )
        ),
    ],
)
def test_bf16_end_to_end(overrides, tmp_run):
    cfg = (
        short_cfg(*overrides, "precision=bf16")
        if "algo=dqn" not in overrides
        else compose([*overrides, "precision=bf16"])
    )
    [final] = train(population([cfg], [tmp_run]))
    s = summary(tmp_run)
    assert final is not None and math.isfinite(final) and s["status"] == "finished" and s["precision"] == "bf16"
    df = pd.read_csv(tmp_run / "train.csv")
    assert math.isfinite(df.critic_loss.iloc[-1])


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["td3", "sac_d"])
def test_bf16_population_member_matches_lone_run_bit_for_bit(algo, tmp_path):
    """At bf16 too, a member's numbers do not depend on its mates: the CPU's bf16 batched matmul runs
    each member's matrices alone, so the match is exact (rtol = atol = 0), with K = 2 critics. 100
    updates are enough for an exact match to mean something, and cheap where bf16 is emulated."""
    cfgs = [
        short_cfg(f"algo={algo}", "loss=smse", f"seed={s}", f"loss.T={T}", "precision=bf16", "total_steps=300")
        for s, T in ((1, 3), (2, 20), (3, -5))
    ]
    dirs = [tmp_path / f"pop{i}" for i in range(3)]
    results = train(population(cfgs, dirs))
    lone = tmp_path / "lone"
    [lone_result] = train(population([cfgs[2]], [lone]))
    assert results[2] == lone_result
    for name in ("train.csv", "eval.csv"):
        pd.testing.assert_frame_equal(without_timing(dirs[2] / name), without_timing(lone / name), rtol=0, atol=0)


@pytest.mark.slow
def test_bf16_and_fp32_runs_differ_but_stay_close(tmp_path):
    """bf16 is a real change of arithmetic (not a no-op) and not a broken one: over a 500-step
    Pendulum run its critic losses stay within a factor of the fp32 run's."""
    runs = {}
    for precision in ("fp32", "bf16"):
        train(population([short_cfg("algo=ddpg", "loss=smse", f"precision={precision}")], [tmp_path / precision]))
        runs[precision] = pd.read_csv(tmp_path / precision / "train.csv").critic_loss.iloc[3:]
    assert not runs["fp32"].equals(runs["bf16"])
    ratio = (runs["bf16"] / runs["fp32"]).to_numpy()
    assert ((0.5 < ratio) & (ratio < 2)).all()


def to_bf16_grid(t: torch.Tensor) -> torch.Tensor:
    """``t`` rounded to the nearest bf16 numbers, in its own dtype."""
    return t.to(torch.bfloat16).to(t.dtype)


def layer_pass(layer, x: torch.Tensor, grad: torch.Tensor) -> list[torch.Tensor]:
    """A layer's output, and its input's and parameters' gradients under the upstream gradient ``grad``."""
    layer.zero_grad()
    x = x.clone().requires_grad_()
    y = layer(x, 0) if isinstance(layer, EnsembleConv2d) else layer(x)
    (y.to(grad.dtype) * grad).sum().backward()
    return [y, x.grad, layer.weight.grad, layer.bias.grad]


@pytest.mark.parametrize("kind", ["linear", "conv"])
def test_bf16_as_fp32_products_round_once_like_a_bf16_kernel(kind, monkeypatch):
    """Where the CPU has no bf16 instructions, a bf16 layer multiplies its bf16 operands as fp32
    tensors (nets.BF16_AS_FP32). That must be a bf16 kernel's arithmetic, forward and backward: every
    result is the exact value for the bf16-rounded operands, rounded once to bf16; only the order of
    the fp32 sums may move a rare element by one rounding step. The exact values come from the same
    layer in float64. (torch's own bf16 convolution on an AVX2 Zen 3 fails this: its input gradient
    rounds partial sums to bf16, and half its elements differ.)"""
    monkeypatch.setattr("asymq.nets.BF16_AS_FP32", True)
    g = [torch.Generator().manual_seed(0)]
    if kind == "linear":
        layer, x, out = EnsembleLinear(1, 2, 48, 64, g), torch.randn(1, 2, 96, 48, generator=g[0]), (1, 2, 96, 64)
    else:
        layer, x, out = EnsembleConv2d(1, 4, 16, 3, 1, g), torch.randn(32, 4, 10, 10, generator=g[0]), (32, 16, 8, 8)
    with torch.no_grad():
        for param in layer.parameters():
            param.copy_(to_bf16_grid(param))
    exact = copy.deepcopy(layer).double()
    layer.compute_dtype, exact.compute_dtype = torch.bfloat16, torch.float64
    x = to_bf16_grid(x)
    grad = to_bf16_grid(torch.randn(out, generator=g[0]))
    for name, got, want in zip(
        ["output", "input grad", "weight grad", "bias grad"],
        layer_pass(layer, x, grad),
        layer_pass(exact, x.double(), grad.double()),
    ):
        assert got.dtype == (torch.bfloat16 if name == "output" else torch.float32), name
        unequal = (got.double() != to_bf16_grid(want.float()).double()).float().mean().item()
        assert unequal < 2e-3, f"{name}: {unequal:.2%} of the elements are not the exact value rounded once"


@pytest.mark.parametrize("bad", ["fp16", "bogus"])
def test_unknown_precision_is_one_sentence_naming_the_choices(bad):
    with pytest.raises(ConfigError, match=r"precision must be fp32 or bf16 \(got " + bad):
        validate(compose(["env=pendulum", f"precision={bad}"]))


XEON_AMX = (
    "processor\t: 0\nmodel name\t: Intel(R) Xeon(R) Platinum 8480+\n"
    "flags\t\t: fpu sse2 avx2 avx512f avx512bw avx512_bf16 amx_bf16 amx_tile\n\n"
    "processor\t: 1\nmodel name\t: Intel(R) Xeon(R) Platinum 8480+\nflags\t\t: fpu\n"
)
EPYC_ZEN1 = "processor\t: 0\nmodel name\t: AMD EPYC 7551\nflags\t\t: fpu sse2 avx avx2 fma\n"


def test_native_bf16_reads_the_cpus_own_flags():
    assert native_bf16(XEON_AMX) is True  # the first processor's flags count
    assert native_bf16(EPYC_ZEN1) is False
    assert native_bf16("flags\t: fpu avx512f avx512bw avx512_vnni\n") is False  # AVX-512 without its BF16 part
    assert native_bf16("processor\t: 0\nFeatures\t: fp asimd sve bf16 i8mm\n") is True  # Arm
    assert native_bf16("") is None  # unreadable: no claim either way


@pytest.mark.parametrize(
    "precision,native,warned",
    [("bf16", False, True), ("bf16", True, False), ("bf16", None, False), ("fp32", False, False)],
)
def test_bf16_on_a_cpu_without_bf16_instructions_warns_with_the_fix(precision, native, warned, monkeypatch, caplog):
    monkeypatch.setattr("asymq.build.native_bf16", lambda: native)
    set_numerics(compose(["env=pendulum", f"precision={precision}"]), torch.device("cpu"))
    slow = [r.getMessage() for r in caplog.records if "precision=bf16 gains no speed here" in r.getMessage()]
    assert bool(slow) == warned
    if warned:
        assert "neither AMX-BF16 nor AVX512-BF16" in slow[0] and slow[0].endswith(
            "precision=fp32 trains faster on this machine."
        )


@pytest.mark.parametrize("native", [True, False, None])
def test_a_segments_machine_records_whether_its_cpu_has_bf16_instructions(native, monkeypatch):
    """The run table marks bf16 runs trained as fp32 products by this field; unreadable flags claim nothing."""
    monkeypatch.setattr("asymq.machine.native_bf16", lambda: native)
    m = machine()
    assert m.get("bf16_instructions", "absent") == ("absent" if native is None else native)


def test_cpu_id_is_the_x86_family_and_model_of_the_first_processor():
    zen4 = (
        "processor\t: 0\ncpu family\t: 25\nmodel\t\t: 17\nmodel name\t: AMD EPYC\n\nprocessor\t: 1\ncpu family\t: 26\n"
    )
    assert cpu_id(zen4) == "25/17"
    assert cpu_id("processor\t: 0\nFeatures\t: fp asimd\nCPU part\t: 0xd40\n") is None  # Arm: no x86 family
