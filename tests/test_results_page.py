"""The results page (asymq/report/results.py) rebuilt from a small fixture of campaign runs: table
cells against numbers computed by hand, Welch's interval beside the bootstrap, the verdicts (the
equivalence test for "comparable" and bf16 parity among them), the whole-curve metrics, the lost
stretches, the per-run table, and a regeneration that writes the same page."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from asymq.report.build import main as report_main
from asymq.report import stats
from asymq.report.results import verdict
from test_report import write_run

MSE = [1500.0, 1700.0, 1900.0, 2100.0, 2300.0]  # mean 1900, std 316.23
SMSE = [3300.0, 3500.0, 3600.0, 3700.0, 3900.0]  # mean 3600, std 223.61


CAMPAIGN_STEPS = {1000: 500_000, 2000: 750_000, 3000: 1_000_000}  # write_run's evaluations, on a 1M-step grid


def as_campaign_run(d: Path, precision: str = "fp32") -> Path:
    """What the recorder writes about where and how a campaign run trained: 1M steps in a pack of 5,
    its logs on the grid of its config (evaluations and train rows every 250k steps)."""
    from test_report import edit_config

    import pandas as pd

    for name in ("eval.csv", "train.csv"):
        df = pd.read_csv(d / name)
        df.assign(step=df.step.map(CAMPAIGN_STEPS)).to_csv(d / name, index=False)
    edit_config(d, lambda c: c.update({"total_steps": 1_000_000, "eval_every": 250_000, "log_every": 250_000}))
    s = json.loads((d / "summary.json").read_text())
    s.update(
        step=1_000_000,
        total_steps=1_000_000,
        precision=precision,
        members=5,
        segments=[
            {
                "from_step": 0,
                "commit": "a" * 40 + "+dirty",
                "machine": {"host": "vm", "cpu": "Xeon", "cores": 2},
                "members": 5,
            }
        ],
    )
    (d / "summary.json").write_text(json.dumps(s))
    return d


@pytest.fixture
def results(tmp_path) -> Path:
    root = tmp_path / "results" / "stage1"
    for seed, (a, b) in enumerate(zip(MSE, SMSE), 1):
        write_run(root / f"mse_s{seed}", algo="ddpg", loss="mse", env="hopper", env_id="Hopper-v4", seed=seed, final=a)
        write_run(
            root / f"smse_s{seed}",
            algo="ddpg",
            loss="smse",
            env="hopper",
            env_id="Hopper-v4",
            seed=seed,
            final=b,
            T=3.0,
        )
    for d in root.iterdir():
        as_campaign_run(d)
    (root / "notes.md").write_text("Stage 1 ran on a 2-core VM.")
    return tmp_path / "results"


def test_a_table1_cell_of_one_seed_has_no_std(results, tmp_path):
    """One finished seed has no spread: its Table 1 cell is the return and its seed count, never "± nan"."""
    d = write_run(
        results / "stage5" / "smse_s1",
        algo="ddpg",
        loss="smse",
        env="ant",
        env_id="Ant-v4",
        seed=1,
        final=4532.0,
        T=20.0,
    )
    as_campaign_run(d)
    page = tmp_path / "docs" / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "docs" / "results"), "--page", str(page)]) == 0
    table1 = page.read_text().split("## Table 1")[1].split("\n## ")[0]
    row = next(line for line in table1.splitlines() if line.startswith("| Ant-v4 (×10³) |"))
    assert "| 4.53 [T=20, 1 seed] (paper 5.66 ± 0.25) |" in row
    assert "nan" not in table1


def test_the_page_holds_hand_computed_cells_the_paper_and_a_verdict(results, tmp_path):
    page = tmp_path / "docs" / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "docs" / "results"), "--page", str(page)]) == 0
    text = page.read_text()
    rows = {
        line.split(" | ")[1]: line
        for line in text.splitlines()
        if line.startswith("| Hopper-v4 | ddpg") and "| 1M |" in line
    }  # the final-returns table
    assert (
        "| 5 | 1M | fp32 | 1900 ± 316 | 1900 | 1.87 ± 0.33 (×10³) | 1577 ± 819 |" in rows["ddpg+mse"]
    )  # mean ± ddof=1 std, IQM
    assert "| 5 | 1M | fp32 | 3600 ± 224 | 3600 | 3.59 ± 0.27 (×10³) | – |" in rows["ddpg+smse(T=3)"]
    w = stats.welch(np.array(MSE), np.array(SMSE))
    # by hand: variances of the means 20000 and 10000, se 173.21, df 7.2, t(0.975, 7.2) = 2.3514
    assert w.diff == pytest.approx(1700) and (w.lo, w.hi) == (
        pytest.approx(1292.7, abs=0.1),
        pytest.approx(2107.3, abs=0.1),
    )
    b = stats.bootstrap(np.array(MSE), np.array(SMSE))
    assert w.lo < b.lo and b.hi < w.hi  # the bootstrap is the narrower
    assert (
        f"| 1700 [1293, 2107] | 1700 [{b.lo:.0f}, {b.hi:.0f}] | 1900 → 3600 | 1720 | reproduced | consistent with "
        "the paper | 1900 of 1870 (102%); 3600 of 3590 (100%) |"
    ) in text  # paper: 3590 − 1870
    assert "| Hopper-v4 | ddpg+mse | stage1 | 1500 | 1700 | 1900 | 2100 | 2300 |" in text  # every seed's return
    # Table 1 in the paper's layout: Hopper's row in its units (×10³), asymq beside the paper, "–" without runs
    row = next(line for line in text.split("## Table 1")[1].splitlines() if line.startswith("| Hopper-v4 (×10³) |"))
    assert row.startswith("| Hopper-v4 (×10³) | 1.90 ± 0.32 (paper 1.87 ± 0.33) | – (paper 3.23 ± 0.26) |")
    assert "| 3.60 ± 0.22 [T=3] (paper 3.59 ± 0.27) |" in row
    assert "| Humanoid-v4 (×10³) | – (paper 1.74 ± 0.11) |" in text
    assert "Stage 1 ran on a 2-core VM." in text
    assert "Final return = the last evaluation (10 episodes, deterministic policy) after" in text  # from the configs
    assert (
        "| stage1 | Hopper-v4, DDPG with MSE and with SMSE at T = 3 (paper Table 2), seeds 1-5, 1M steps each | fp32 | 10 | 10 |"
        in text
    )
    assert (
        "| stage1/mse_s1 | 1 | 1500 | 3.0 | 3.0 | 0.0 | 0.0 | 93 | 463 | 5 | fp32 | Xeon, 2 cores | aaaaaaaaaaaa+dirty |"
        in text
    )
    # the last evaluation 1500, the mean over all three 1483.33, the last 10% (after step 2700) the last one
    assert (
        "| Hopper-v4 | ddpg+smse(T=3) − ddpg+mse | 1700 [1293, 2107] | 1700 [1293, 2107] | 1700 [1293, 2107] |" in text
    )
    assert "For every judged comparison the three intervals lie on the same side of 0." in text
    assert "No run lost a stretch." in text
    assert "![curves_Hopper-v4](results/figures/curves_Hopper-v4.png)" in text
    report_main([str(results), "--out", str(tmp_path / "docs" / "results"), "--page", str(page)])
    assert page.read_text() == text  # the bootstrap is seeded: regenerating changes nothing


@pytest.mark.slow
def test_a_cell_short_of_its_planned_seeds_gets_no_verdict_and_pack_sizes_follow_resplits(results, tmp_path):
    """Stage 1 plans 5 seeds per arm: with 3 of them in, the interval is shown but not judged."""
    for seed in (4, 5):
        shutil.rmtree(results / "stage1" / f"smse_s{seed}")
    run = results / "stage1" / "mse_s1"  # trained 600k steps in a pack of 6, then 400k in a pack of 3
    s = json.loads((run / "summary.json").read_text())
    step = s["step"]
    s.update(
        members=3,
        wall_time_s=10.0,
        segments=[{**s["segments"][0], "members": 6}, {**s["segments"][0], "from_step": step * 6 // 10, "members": 3}],
    )
    (run / "summary.json").write_text(json.dumps(s))
    (results / "stage1" / "standing.md").write_text("Where the unfinished runs stood at 05:15 UTC: seeds 4-5.")
    page = tmp_path / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "out"), "--page", str(page)]) == 0
    text = page.read_text()
    assert "| no verdict yet: 3 of 5 seeds finished |" in text
    assert "| Hopper-v4 | ddpg+smse(T=3) | stage1 | 3300 | 3500 | 3600 | – | – |" in text  # the seeds not in yet
    assert "Stage 1 ran on a 2-core VM.\n\nWhere the unfinished runs stood at 05:15 UTC" in text  # below the notes
    row = next(line for line in text.splitlines() if line.startswith("| stage1/mse_s1 |"))
    assert f"| {(6 * 0.6 + 3 * 0.4) * step / 10:.0f} | 6 → 3 |" in row  # member-steps/s weighted by steps


@pytest.mark.slow
def test_a_segment_without_its_pack_size_shows_it_unknown(results, tmp_path):
    """Summaries from before segments recorded "members": that pack size is "?", not the last one's,
    and member-steps/s, which needs every segment's size, is not given."""
    run = results / "stage1" / "mse_s1"
    s = json.loads((run / "summary.json").read_text())
    first = {k: v for k, v in s["segments"][0].items() if k != "members"}
    s.update(members=1, segments=[first, {**first, "from_step": s["step"] // 2, "members": 1}])
    (run / "summary.json").write_text(json.dumps(s))
    page = tmp_path / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "out"), "--page", str(page)]) == 0
    row = next(line for line in page.read_text().splitlines() if line.startswith("| stage1/mse_s1 |"))
    assert "| 93 | – | ? → 1 |" in row


@pytest.mark.slow
def test_a_run_resumed_on_another_cpu_generation_names_both(results, tmp_path):
    """One model name covers CPUs that train at very different speeds ("AMD EPYC": Zen 1 to 5): a run
    that resumed on another lists each machine, with the x86 family/model the recorder notes, and each
    commit, both in the order its segments trained."""
    run = results / "stage1" / "mse_s1"
    s = json.loads((run / "summary.json").read_text())
    epyc = {"host": "vm", "cpu": "AMD EPYC", "cpu_id": "25/17", "cores": 2}
    s["segments"].append({**s["segments"][0], "from_step": s["step"] // 2, "machine": epyc, "commit": "0" * 40})
    (run / "summary.json").write_text(json.dumps(s))
    page = tmp_path / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "out"), "--page", str(page)]) == 0
    row = next(line for line in page.read_text().splitlines() if line.startswith("| stage1/mse_s1 |"))
    assert (
        "| Xeon, 2 cores; AMD EPYC (family/model 25/17), 2 cores | aaaaaaaaaaaa+dirty, 000000000000 |" in row
    )  # training order


@pytest.mark.slow
@pytest.mark.parametrize(
    "lacking, label",
    [
        ((False,), "bf16 (as fp32 products)"),
        ((True, False), "bf16 (as fp32 products in part)"),
        ((None, False), "bf16 (as fp32 products)"),
        ((True,), "bf16"),
        ((None,), "bf16 (bf16 instructions not recorded)"),
    ],
)
def test_a_bf16_run_on_a_cpu_without_bf16_instructions_says_so(results, tmp_path, lacking, label):
    """Where the CPU has no bf16 instructions a bf16 layer multiplies as fp32 (same rounding, another
    kernel): the run table marks a bf16 run with a segment trained so, and the legend says what it
    means. A run whose segments predate that record (None) says so, claiming neither."""
    run = results / "stage1" / "mse_s1"
    s = json.loads((run / "summary.json").read_text())
    s["precision"] = "bf16"
    s["segments"] = [
        {
            **s["segments"][0],
            "from_step": i * s["step"] // len(lacking),
            "machine": {
                "host": "vm",
                "cpu": "AMD EPYC",
                "cores": 2,
                **({} if flag is None else {"bf16_instructions": flag}),
            },
        }
        for i, flag in enumerate(lacking)
    ]
    (run / "summary.json").write_text(json.dumps(s))
    page = tmp_path / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "out"), "--page", str(page)]) == 0
    row = next(line for line in page.read_text().splitlines() if line.startswith("| stage1/mse_s1 |"))
    assert f"| {label} | AMD EPYC, 2 cores |" in row
    assert ("bf16 (as fp32 products): the run trained on a CPU without bf16 instructions" in page.read_text()) == (
        "products" in label
    )


@pytest.mark.slow
@pytest.mark.parametrize("seeds, words, iqm", [(1, "1 seed", "1500 → 3300"), (2, "2 seeds", "1600 → 3400")])
def test_fewer_than_three_seeds_per_arm_give_the_difference_without_an_interval(results, tmp_path, seeds, words, iqm):
    """A bootstrap over one seed redraws that seed every time, and over two it has only three
    resamples per arm: the page gives the difference and no interval for them."""
    for seed in range(seeds + 1, 6):
        for arm in ("mse", "smse"):
            shutil.rmtree(results / "stage1" / f"{arm}_s{seed}")
    page = tmp_path / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "out"), "--page", str(page)]) == 0
    # 3300 - 1500, and (3300 + 3500) / 2 - (1500 + 1700) / 2
    assert (
        f"| 1800 ({words}: no interval) | – | {iqm} | 1720 | no verdict yet: {seeds} of 5 seeds finished |"
        in page.read_text()
    )


@pytest.mark.parametrize(
    "lo, hi, paper, words",
    [
        (100, 900, 1720, "reproduced"),  # the paper's 1720 outside: said in its own column
        (-900, -100, 1720, "not reproduced: the opposite direction"),
        (-100, 900, 1720, "not reproduced: the paper's difference lies outside the interval"),
        (-100, 2000, 1720, "inconclusive at 5 seeds"),
        (1000, 2000, 1720, "reproduced"),
    ],
)
def test_verdicts(lo, hi, paper, words):
    assert verdict(lo, hi, paper, 5) == words


SHORT = "1M of the paper's protocol's 5M steps"


@pytest.mark.parametrize(
    "lo, hi, paper, words",
    [
        (0.1, 0.2, 0.38, f"reproduced at {SHORT}"),  # no effect-size remark
        (-0.9, -0.1, 0.38, f"not reproduced: the opposite direction at {SHORT}"),
        (-0.1, 0.2, 0.38, f"inconclusive at 5 seeds and {SHORT}"),  # 0.38 outside: not judged
    ],
)
def test_a_run_short_of_the_papers_budget_is_judged_by_direction_only(lo, hi, paper, words):
    assert verdict(lo, hi, paper, 5, short_of=SHORT) == words


BF16 = [3250.0, 3450.0, 3600.0, 3700.0, 3950.0]  # mean 3590, std 263.17


@pytest.mark.slow
def test_a_bf16_arm_is_its_own_cell_judged_against_fp32_by_the_parity_rule(results, tmp_path):
    """Stage 1 in bf16 (conf/campaign/stage1_bf16.yaml) sits beside stage 1's fp32 SMSE arm: its
    own row, no comparison against an MSE arm of another precision, and the parity verdict."""
    from test_report import edit_config

    for seed, b in enumerate(BF16, 1):
        run = write_run(
            results / "stage1_bf16" / f"smse_s{seed}",
            algo="ddpg",
            loss="smse",
            env="hopper",
            env_id="Hopper-v4",
            seed=seed,
            final=b,
            T=3.0,
        )
        as_campaign_run(edit_config(run, lambda c: c.__setitem__("precision", "bf16")), "bf16")
    page = tmp_path / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "out"), "--page", str(page)]) == 0
    text = page.read_text()
    assert "| Hopper-v4 | ddpg+smse(T=3) [precision=bf16] | stage1_bf16 | 5 | 1M | bf16 | 3590 ± 263 |" in text
    assert "| Hopper-v4 | ddpg+smse(T=3) | stage1 | 5 | 1M | fp32 | 3600 ± 224 |" in text  # stage 1's cell unchanged
    assert "[precision=bf16] − ddpg+mse" not in text  # no cross-precision MSE cell
    w, e = stats.welch(np.array(SMSE), np.array(BF16)), stats.equivalence(np.array(SMSE), np.array(BF16), 360)
    assert w.diff == pytest.approx(-10) and -360 < e.at90.lo and e.at90.hi < 360  # margin: 10% of fp32's 3600
    assert (
        f"| 3600 ± 224 | 3590 ± 263 | -10 [{w.lo:.0f}, {w.hi:.0f}] | -10 [{e.at90.lo:.0f}, {e.at90.hi:.0f}] | ±360 | "
        "-0.3% | bf16 learns as fp32: equivalent within the margin |"
    ) in text
    # its scope: the row it tested and how its runs computed (the fixture's machine records nothing)
    assert "Hopper-v4 ddpg+smse(T=3) [precision=bf16]: 5 runs on machines whose summaries do not record" in text
    assert "and nothing else" in text
    for seed in (4, 5):
        shutil.rmtree(results / "stage1_bf16" / f"smse_s{seed}")
    report_main([str(results), "--out", str(tmp_path / "out"), "--page", str(page)])
    assert "| no verdict yet: 3 of 5 seeds finished |" in page.read_text().split("## Precision")[1]


@pytest.mark.slow
def test_ddpg_with_an_asymmetric_loss_is_set_against_td3_at_its_precision(results, tmp_path):
    """The paper's headline (DDPG+SMSE comparable with TD3): stage 3's TD3 arm against stage 1's
    DDPG arms of the same precision, judged by the equivalence test at ±10% of TD3's mean."""
    td3 = [2900.0, 3100.0, 3400.0, 3700.0, 3900.0]  # mean 3400: DDPG+SMSE (3600) − TD3 = +200
    for seed, r in enumerate(td3, 1):
        as_campaign_run(
            write_run(
                results / "stage3" / f"td3_s{seed}",
                algo="td3",
                loss="mse",
                env="hopper",
                env_id="Hopper-v4",
                seed=seed,
                final=r,
            )
        )
    page = tmp_path / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "out"), "--page", str(page)]) == 0
    text = page.read_text().split("## One critic against TD3's two")[1].split("\n## ")[0]
    w, e = stats.welch(np.array(td3), np.array(SMSE)), stats.equivalence(np.array(td3), np.array(SMSE), 340)
    assert w.diff == pytest.approx(200) and w.lo < 0 < w.hi and e.at90.hi > 340  # holds 0, yet not equivalent
    assert (
        f"| Hopper-v4 | ddpg+smse(T=3) − td3+mse | 3400 → 3600 | 200 [{w.lo:.0f}, {w.hi:.0f}] | "
        f"200 [{e.at90.lo:.0f}, {e.at90.hi:.0f}] | ±340 | 190 | not shown equivalent: the 90% interval reaches past "
        "the margin, and the 95% interval holds 0 | consistent with the paper |"
    ) in text  # paper: 3590 − 3400
    assert "ddpg+mse − td3" not in text  # only asymmetric DDPG arms


@pytest.mark.slow
def test_a_small_difference_of_large_returns_is_printed_at_the_returns_precision(results, tmp_path):
    """One TD3 seed in: DDPG+SMSE's mean 3600 − 3558.24 is 41.76, printed "42" as returns are."""
    as_campaign_run(
        write_run(
            results / "stage3" / "td3_s1",
            algo="td3",
            loss="mse",
            env="hopper",
            env_id="Hopper-v4",
            seed=1,
            final=3558.24,
        )
    )
    page = tmp_path / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "out"), "--page", str(page)]) == 0
    assert (
        "| 3558 → 3600 | 42 (1 seed: no interval) | – | ±356 | 190 | no verdict: 1 seed |" in page.read_text()
    )  # fp32 TD3: not planned


@pytest.mark.parametrize(
    "fp32, shift, words",
    [
        (SMSE, -800.0, "bf16 does not pass: below fp32: the 95% interval excludes 0"),
        ([2000.0, 2600.0, 3600.0, 4600.0, 5200.0], -400.0, "bf16 does not pass: not shown equivalent to fp32"),
        (
            [2000.0, 2600.0, 3600.0, 4600.0, 5200.0],
            0.0,
            "bf16 does not pass: not shown equivalent to fp32",
        ),  # same mean, wide
        (SMSE, -50.0, "bf16 learns as fp32: equivalent within the margin"),
    ],
)
def test_the_parity_rule_is_an_equivalence_test(fp32, shift, words):
    """The same mean with a wide spread does not pass: an interval that holds 0 is not evidence of parity."""
    import pandas as pd

    from asymq.report.results import precision_checks

    arm = lambda precision, r: {
        "env": "hopper",
        "env_id": "Hopper-v4",
        "algo": "ddpg",
        "loss": "smse",
        "T": 3.0,
        "precision": precision,
        "method": f"smse {precision}",
        "n": 5,
        "returns": r,
        **{f"m_{k}": r for k in ("final", "last10", "auc")},
        "mean": r.mean(),
        "std": r.std(ddof=1),
        "arithmetic": None,
    }
    table = pd.DataFrame([arm("fp32", np.array(fp32)), arm("bf16", np.array(fp32) + shift)])
    (check,) = precision_checks(table, {("hopper", "ddpg", "smse", "fp32"): 5, ("hopper", "ddpg", "smse", "bf16"): 5})
    assert check["verdict"].startswith(words)


@pytest.mark.slow
def test_stage4_at_1m_of_minatars_5m_is_labelled_and_judged_by_direction(results, tmp_path):
    """Stage 4 trains MinAtar Breakout for 1M of Table 4's 5M frames: the row says so, and the paper's
    5M difference (17.53 − 17.15) is not held against a 1M interval."""
    for seed, (a, b) in enumerate(zip([10.0, 11.0, 12.0, 13.0, 14.0], [10.5, 11.0, 12.5, 13.0, 14.5]), 1):
        for loss, final, T in (("mse", a, None), ("smse", b, 20.0)):
            as_campaign_run(
                write_run(
                    results / "stage4" / f"{loss}_s{seed}",
                    algo="dqn",
                    loss=loss,
                    T=T,
                    family="minatar",
                    env="minatar_breakout",
                    env_id="MinAtar/Breakout-v0",
                    seed=seed,
                    final=final,
                    eval_epsilon=0.05,
                )
            )
    page = tmp_path / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "out"), "--page", str(page)]) == 0
    text = page.read_text()
    assert (
        "(10 episodes, deterministic policy; DQN ε-greedy with ε = 0.05)" in text
    )  # DQN's evaluation ε, from its configs
    assert (
        "| MinAtar/Breakout-v0 | dqn+mse | stage4 | 5 | 1M | fp32 | 12.00 ± 1.58 | 12.00 | 17.15 ± 0.94 (at 5M) | – |"
        in text
    )
    row = next(
        line for line in text.splitlines() if line.startswith("| MinAtar/Breakout-v0 | dqn+smse(T=20) − dqn+mse")
    )
    assert "| 0.30 [-2.02, 2.62] | 0.30 [-1.40, 2.10] |" in row  # 12.3 − 12.0, Welch then bootstrap, at one precision
    assert row.endswith(
        "| 12.00 → 12.17 | 0.38 | inconclusive at 5 seeds and 1M of the paper's protocol's 5M steps | "
        "not judged: the paper's is at its own budget | 12.00 of 17.15 at 5M (70%); 12.30 of 17.53 at 5M (70%) |"
    )


@pytest.mark.slow
def test_a_lost_stretch_and_a_metric_that_points_the_other_way_are_on_the_page(results, tmp_path):
    """A resume that recorded how far the run had got lists the stretch it trained twice; SMSE arms
    that end higher but spend most of training lower get a sentence under the whole-curve table."""
    import pandas as pd

    run = results / "stage1" / "mse_s1"
    s = json.loads((run / "summary.json").read_text())
    s["segments"].append({**s["segments"][0], "from_step": 2000, "previous_step": 2600})
    (run / "summary.json").write_text(json.dumps(s))
    for seed, final in enumerate(SMSE, 1):  # 0 until the last evaluation: the mean over all is final / 3
        ev = results / "stage1" / f"smse_s{seed}" / "eval.csv"
        pd.read_csv(ev).assign(return_mean=[0.0, 0.0, final]).to_csv(ev, index=False)
    page = tmp_path / "results.md"
    assert report_main([str(results), "--out", str(tmp_path / "out"), "--page", str(page)]) == 0
    text = page.read_text()
    assert "| stage1/mse_s1 | 2,000 | 2,600 | 0.00 | recorded |" in text.split("## Lost stretches")[1]
    auc = stats.welch(
        np.array(MSE) - 100 / 3 + 50 / 3, np.array(SMSE) / 3
    )  # MSE's evaluations: final − 100, + 50, final
    assert auc.hi < 0 < stats.welch(np.array(MSE), np.array(SMSE)).lo
    assert (
        "- Hopper-v4, ddpg+smse(T=3) − ddpg+mse: the final return's interval lies above 0 (1700 [1293, 2107]), "
        f"but for the mean over all evaluations it lies below 0 ({auc.diff:.0f} [{auc.lo:.0f}, {auc.hi:.0f}])."
    ) in text


def test_a_ddpg_arm_without_a_finished_td3_arm_says_whether_one_is_planned():
    """ "Not set against TD3" tells an arm whose TD3 arm is still training (planned, none finished)
    from one with no TD3 arm of its precision at all."""
    import pandas as pd

    from asymq.report.results import unmatched_ddpg

    arms = [("ant", "Ant-v4", "ddpg+smse(T=20)"), ("hopper", "Hopper-v4", "ddpg+smse(T=3)")]
    table = pd.DataFrame(
        [dict(env=e, env_id=i, algo="ddpg", loss="smse", precision="fp32", method=m) for e, i, m in arms]
    )
    planned = {("ant", "td3", "mse", "fp32"): 5, ("hopper", "td3", "mse", "bf16"): 5}
    assert unmatched_ddpg(table, planned) == (
        "Their TD3 arm still training, so not set against one yet: Ant-v4 ddpg+smse(T=20). "
        "Without a TD3 arm at their precision, so not set against one: Hopper-v4 ddpg+smse(T=3)."
    )
    assert unmatched_ddpg(table.iloc[:0], planned) == ""
