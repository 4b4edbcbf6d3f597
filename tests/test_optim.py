"""LeanAdam is torch's fused Adam, bit for bit, including a step where a parameter has no gradient
and a resume from its state_dict."""
from __future__ import annotations

import torch

from asymq.optim import LeanAdam


def test_lean_adam_equals_torch_fused_adam_bit_for_bit():
    torch.manual_seed(0)
    shapes = [(3, 17, 8), (3, 1, 8), (3, 8, 1)]
    ours = [torch.nn.Parameter(torch.randn(s)) for s in shapes]
    ref = [torch.nn.Parameter(p.detach().clone()) for p in ours]
    a, b = LeanAdam(ours, lr=3e-4), torch.optim.Adam(ref, lr=3e-4, fused=True)
    for step in range(8):
        grads = [torch.randn(s) * 10 ** (-step) for s in shapes]
        for opt, params in ((a, ours), (b, ref)):
            opt.zero_grad(set_to_none=True)
            for i, (p, g) in enumerate(zip(params, grads)):
                if not (step == 4 and i == 1):  # one step where a parameter gets no gradient
                    p.grad = g.clone()
            opt.step()
        assert all(torch.equal(x, y) for x, y in zip(ours, ref))
        if step == 5:  # a resume: a fresh LeanAdam from the state_dict goes on identically
            a2 = LeanAdam(ours, lr=3e-4)
            a2.load_state_dict(a.state_dict())
            a = a2
    assert all(p.grad is None for p in ours) is False
    a.zero_grad()
    assert all(p.grad is None for p in ours)
