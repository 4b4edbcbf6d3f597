"""LeanAdam is torch's fused Adam and LeanRMSprop torch's centred foreach RMSprop, bit for bit,
including a step where a parameter has no gradient, a resume from its state_dict and a parameter
group added after the lean path started."""

from __future__ import annotations

import pytest
import torch

from asymq.optim import LeanAdam, LeanRMSprop


PAIRS = {
    "adam": (lambda ps: LeanAdam(ps, lr=3e-4), lambda ps: torch.optim.Adam(ps, lr=3e-4, fused=True)),
    "rmsprop": (
        lambda ps: LeanRMSprop(ps, lr=2.5e-4, alpha=0.95, eps=0.01),  # MinAtar DQN's settings
        lambda ps: torch.optim.RMSprop(ps, lr=2.5e-4, alpha=0.95, eps=0.01, centered=True, foreach=True),
    ),
}


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_lean_optimizer_equals_torchs_bit_for_bit(name):
    lean, torchs = PAIRS[name]
    torch.manual_seed(0)
    shapes = [(3, 17, 8), (3, 1, 8), (3, 8, 1)]
    ours = [torch.nn.Parameter(torch.randn(s)) for s in shapes]
    ref = [torch.nn.Parameter(p.detach().clone()) for p in ours]
    a, b = lean(ours), torchs(ref)
    for step in range(8):
        grads = [torch.randn(s) * 10 ** (-step) for s in shapes]
        for opt, params in ((a, ours), (b, ref)):
            opt.zero_grad(set_to_none=True)
            for i, (p, g) in enumerate(zip(params, grads)):
                if not (step == 4 and i == 1):  # one step where a parameter gets no gradient
                    p.grad = g.clone()
            opt.step()
        assert all(torch.equal(x, y) for x, y in zip(ours, ref))
        if step == 5:  # a resume: a fresh lean optimizer from the state_dict goes on identically
            a2 = lean(ours)
            a2.load_state_dict(a.state_dict())
            a = a2
    assert a._lists is not None  # the steps above ran the lean path, not torch's
    assert a.state_dict()["state"].keys() == b.state_dict()["state"].keys()
    for key, st in a.state_dict()["state"].items():
        assert all(torch.equal(v, b.state_dict()["state"][key][k]) for k, v in st.items())
    assert all(p.grad is None for p in ours) is False
    a.zero_grad()
    assert all(p.grad is None for p in ours)


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_a_group_added_later_is_stepped(name):
    lean, torchs = PAIRS[name]
    torch.manual_seed(1)
    ours, ref = [torch.nn.Parameter(torch.randn(4, 3))], []
    ref.append(torch.nn.Parameter(ours[0].detach().clone()))
    a, b = lean(ours), torchs(ref)
    for step in range(6):
        if step == 3:  # the lean path has run; now a second group joins both optimizers
            ours.append(torch.nn.Parameter(torch.randn(5)))
            ref.append(torch.nn.Parameter(ours[-1].detach().clone()))
            added = ours[-1].detach().clone()
            assert a._lists is not None  # the lean path ran
            a.add_param_group({"params": [ours[-1]]})
            assert a._lists is None  # torch's own step from here on
            b.add_param_group({"params": [ref[-1]]})
        grads = [torch.randn(p.shape) for p in ours]
        for opt, params in ((a, ours), (b, ref)):
            for p, g in zip(params, grads):
                p.grad = g.clone()
            opt.step()
        assert all(torch.equal(x, y) for x, y in zip(ours, ref))
    assert not torch.equal(ours[-1], added)  # the added group was stepped
