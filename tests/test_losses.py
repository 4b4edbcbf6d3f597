"""Tier 1: the losses against the paper's equations (docs/design.md#losses)."""

import math

import pytest
import torch

from asymq.losses import L1, L2, MSE, SMSE, SMSEStar, ebr

B = 64


def td_batch(E=1, K=1, scale=3.0, seed=0):
    return torch.randn(E, K, B, generator=torch.Generator().manual_seed(seed), dtype=torch.float64) * scale


def t(*values):
    return torch.tensor(values, dtype=torch.float64)


def smse(T, clip=2.0):
    return SMSE(t(T), t(math.inf if clip is None else clip))


def weights(loss, td):
    """Normalised weights as the loss reports them (via the stats' inputs)."""
    u = loss.weights(td)
    return u / u.sum(-1, keepdim=True)


def test_mse_is_mean_square():
    td = td_batch()
    loss, stats = MSE()(td)
    assert torch.allclose(loss, td.square().mean(-1).sum(-1))
    assert stats["ebr"].item() == pytest.approx(1.0)
    assert math.isinf(stats["T"].item())


def test_smse_tends_to_mse_as_T_grows():
    td = td_batch()
    mse = MSE()(td)[0]
    assert torch.equal(smse(math.inf)(td)[0], mse)  # exactly MSE at T = ∞
    errors = [abs(smse(T, clip=None)(td)[0] - mse).item() for T in (10.0, 100.0, 1e4)]
    assert errors[0] > errors[1] > errors[2] and errors[2] < 1e-3 * mse.item()


def test_smse_gradient_is_exp_weighted_td_eq14():
    """dL/dδ_i ∝ exp(−δ_i/T)·δ_i where the clip is inactive (Eq 14)."""
    td = (td_batch(scale=0.5)).requires_grad_(True)
    T = 5.0
    loss, _ = smse(T, clip=10.0)(td)  # |δ/T| < 0.5 < ln 10: clip inactive
    (grad,) = torch.autograd.grad(loss.sum(), td)
    expected = torch.exp(-td.detach() / T) * td.detach()
    ratio = grad / expected
    assert torch.allclose(ratio, ratio.flatten()[0].expand_as(ratio), rtol=1e-10)
    assert ratio.flatten()[0] > 0
    # and exactly 2 w_i δ_i with w = softmax(−δ/T), the stop-gradient's effect
    w = torch.softmax(-td.detach() / T, -1)
    assert torch.allclose(grad, 2 * w * td.detach())


def test_smse_penalises_over_estimation_more():
    """Negative δ (over-estimation) gets larger weights than positive δ of the same size."""
    td = t(-1.0, 1.0).view(1, 1, 2)
    w = weights(smse(3.0), td)
    assert w[0, 0, 0] > w[0, 0, 1]


@pytest.mark.parametrize("c", [2.0, 3.0, 10.0])
def test_clip_bounds_weight_ratio_by_c_squared(c):
    td = td_batch(scale=100.0)
    w = weights(smse(0.5, clip=c), td)
    assert (w.max() / w.min()).item() <= c * c * (1 + 1e-9)
    assert (w.max() / w.min()).item() == pytest.approx(c * c)  # saturated at this scale


def test_ebr_bounds():
    assert ebr(torch.full((B,), 1.0 / B)).item() == pytest.approx(1.0)
    one_hot = torch.zeros(B, dtype=torch.float64)
    one_hot[3] = 1.0
    assert ebr(one_hot).item() == pytest.approx(1.0 / B)
    w = weights(smse(1.0, clip=None), td_batch())
    assert 1.0 / B <= ebr(w).item() <= 1.0


def test_l1_gradient_adds_the_softmax_term():
    """∂L̂1/∂δ_i − ∂SMSE/∂δ_i = Σ_j δ_j² ∂w_j/∂δ_i."""
    td = td_batch(scale=0.7).requires_grad_(True)
    T, c = 2.0, 2.0
    (g_l1,) = torch.autograd.grad(L1(t(T), t(c))(td)[0].sum(), td)
    (g_smse,) = torch.autograd.grad(smse(T, c)(td)[0].sum(), td)
    flat = td.detach().flatten()
    jac = torch.autograd.functional.jacobian(
        lambda d: torch.softmax(torch.clamp(-d / T, -math.log(c), math.log(c)), -1), flat
    )  # jac[j, i] = ∂w_j/∂δ_i
    expected = (flat.square()[:, None] * jac).sum(0)
    assert torch.allclose((g_l1 - g_smse).flatten(), expected, atol=1e-12)
    # where the clip is active the extra term vanishes for that sample
    big = t(*([0.0] * (B - 1) + [50.0])).view(1, 1, B).requires_grad_(True)
    (g1,) = torch.autograd.grad(L1(t(T), t(c))(big)[0].sum(), big)
    (g2,) = torch.autograd.grad(smse(T, c)(big)[0].sum(), big)
    assert g1[0, 0, -1].item() == pytest.approx(g2[0, 0, -1].item())


def test_l2_weights_are_T_to_minus_sign_td():
    td = t(-2.0, -0.5, 0.0, 1.0, 3.0).view(1, 1, 5)
    T = 1.5
    loss, stats = L2(t(T))(td)
    expected = (T ** -torch.sign(td) * td.square()).mean()
    assert loss.item() == pytest.approx(expected.item())
    u = L2(t(T)).weights(td) * 5
    assert torch.allclose(u.flatten(), t(T, T, 1.0, 1 / T, 1 / T))
    assert stats["w_max"].item() / stats["w_min"].item() == pytest.approx(T * T)


def test_negative_T_mirrors_the_weighting():
    td = td_batch()
    assert torch.allclose(weights(smse(-4.0), td), weights(smse(4.0), -td))
    w = weights(smse(-3.0), t(-1.0, 1.0).view(1, 1, 2))
    assert w[0, 0, 1] > w[0, 0, 0]  # under-estimated (positive δ) weighs more


def star(T=5.0, every=1, m=2.0, low=0.95, high=0.98):
    return SMSEStar(t(T), t(2.0), t(low), t(high), t(m), t(every))


def test_smse_star_raises_T_below_band_and_lowers_it_above():
    spread = td_batch(scale=50.0)  # low EBR at T=5 (weights saturate the clip)
    loss = star()
    _, stats = loss(spread)
    assert stats["ebr"].item() < 0.95
    assert loss.T.item() == pytest.approx(10.0)  # T·m
    flat = torch.zeros(1, 1, B, dtype=torch.float64)  # uniform weights: EBR = 1 > 0.98
    loss = star()
    loss(flat)
    assert loss.T.item() == pytest.approx(2.5)  # T/m
    e = star(T=3.0)(td_batch())[1]["ebr"].item()  # inside the band: T stays
    assert 0.1 < e < 0.99
    banded = star(T=3.0, low=e - 0.01, high=e + 0.01)
    banded(td_batch())
    assert banded.T.item() == pytest.approx(3.0)


def test_smse_star_adjusts_only_every_d_updates_and_per_member():
    loss = SMSEStar(t(5.0, 5.0), t(2.0, 2.0), t(0.95, 0.95), t(0.98, 0.98), t(2.0, 2.0), t(3.0, 3.0))
    td = torch.cat([td_batch(scale=50.0), torch.zeros(1, 1, B, dtype=torch.float64)])
    history = []
    for _ in range(6):
        loss(td)
        history.append(loss.T.tolist())
    assert history == [[5, 5], [5, 5], [10, 2.5], [10, 2.5], [10, 2.5], [20, 1.25]]


def test_members_do_not_mix():
    """Member e's loss with its own T equals a lone loss with that T."""
    td = td_batch(E=3, K=2)
    pop_loss, pop_stats = SMSE(t(3.0, -5.0, 20.0), t(2.0, 3.0, math.inf))(td)
    for e, (T, c) in enumerate([(3.0, 2.0), (-5.0, 3.0), (20.0, None)]):
        lone_loss, lone_stats = smse(T, c)(td[e : e + 1])
        assert torch.allclose(pop_loss[e], lone_loss[0])
        assert torch.allclose(pop_stats["ebr"][e], lone_stats["ebr"][0])
    # each of the K critics gets its own softmax over its own batch
    k_loss, _ = smse(3.0)(td[:1])
    per_critic = sum(smse(3.0)(td[:1, k : k + 1])[0] for k in range(2))
    assert torch.allclose(k_loss, per_critic)


@pytest.mark.parametrize(
    "cls, params, words",
    [
        (SMSE, dict(T=0.0, clip=2.0), "loss.T must be nonzero"),
        (SMSE, dict(T=3.0, clip=1.0), "loss.clip must be > 1"),
        (L1, dict(T=0.0, clip=2.0), "loss.T must be nonzero"),
        (L2, dict(T=0.0), "loss.T must be > 0"),
        (L2, dict(T=-1.5), "loss.T must be > 0"),
        (
            SMSEStar,
            dict(T=3.0, clip=2.0, ebr_low=0.98, ebr_high=0.95, multiplier=1.1, every=2),
            "ebr_low must be below",
        ),
        (
            SMSEStar,
            dict(T=3.0, clip=2.0, ebr_low=0.95, ebr_high=0.98, multiplier=1.0, every=2),
            "multiplier must be > 1",
        ),
        (SMSEStar, dict(T=0.0, clip=2.0, ebr_low=0.95, ebr_high=0.98, multiplier=1.1, every=2), "nonzero"),
    ],
)
def test_bad_parameters_name_the_fix(cls, params, words):
    with pytest.raises(ValueError, match=words):
        cls.check(**params)


def test_good_parameters_pass():
    SMSE.check(T=-3.0, clip=None)
    L2.check(T=0.5)
    SMSEStar.check(T=3.0, clip=2.0, ebr_low=0.95, ebr_high=0.98, multiplier=1.01, every=2)
