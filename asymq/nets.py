"""Networks with a leading member axis E and an ensemble axis K (docs/design.md#packing).

Every parameter is shaped ``[E, K, ...]`` (actors have K = 1), so a member's weights are
``p[e]`` everywhere and a layer is one batched matmul over the E·K copies. Initialisation
matches ``torch.nn.Linear``'s default (U(±1/√fan_in) for weight and bias), drawn for member e
from its own generator, so a member's initial weights do not depend on its mates.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from asymq.machine import native_bf16

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0  # CleanRL's SAC

# On a CPU without bf16 instructions (an AVX2-only x86), torch's bf16 matmul and convolution are
# scalar loops, some 60x an fp32 product (docs/benchmarks.md#bf16-without-bf16-instructions). There a
# bf16 layer multiplies its bf16 operands as fp32 tensors and rounds the result to bf16. That is the
# arithmetic of a bf16 kernel: a product of two bf16 numbers is exact in fp32, the sums run in fp32
# and the result is rounded once, so only the order of the fp32 sums differs, as it does between
# any two kernels. Backward rounds at the same points too (a cast's gradient is cast back).
BF16_AS_FP32 = native_bf16() is False


def _cast(dtype: torch.dtype, *tensors: Tensor) -> tuple[Tensor, ...]:
    return tuple(t.to(dtype) for t in tensors)


def _in_precision(dtype: torch.dtype, op, *tensors: Tensor) -> Tensor:
    """``op(*tensors)`` at a layer's precision: its operands cast to ``dtype``, its result in ``dtype``."""
    tensors = _cast(dtype, *tensors)
    if dtype is torch.bfloat16 and BF16_AS_FP32 and tensors[0].device.type == "cpu":
        return op(*_cast(torch.float32, *tensors)).to(dtype)
    return op(*tensors)


def _affine(bias: Tensor, x: Tensor, weight: Tensor) -> Tensor:
    """bias + x weight over a batch of matrices: [N, 1, n_out], [N, B, n_in], [N, n_in, n_out]."""
    if weight.shape[-1] == 1:
        # An fp32 matrix-vector product over a batch of one matrix takes another kernel, which
        # sums in another order than batches of two or more; a zero second column makes it a
        # matrix product, which sums alike for any batch, so members stay independent.
        return torch.baddbmm(F.pad(bias, (0, 1)), x, F.pad(weight, (0, 1)))[..., :1]
    return torch.baddbmm(bias, x, weight)


class EnsembleLinear(nn.Module):
    """y = x W + b for E members × K copies: x [E, K, B, n_in] → [E, K, B, n_out].

    ``compute_dtype`` (set by ``set_precision``): the dtype the matmul runs in (inputs, weights
    and bias cast to it; the parameters stay fp32). ``head``: a network's output layer, which
    stays in the parameters' dtype whatever the precision."""

    compute_dtype: torch.dtype | None = None

    def __init__(
        self, members: int, copies: int, n_in: int, n_out: int, gens: list[torch.Generator], head: bool = False
    ) -> None:
        super().__init__()
        self.head = head
        self.weight = nn.Parameter(torch.empty(members, copies, n_in, n_out))
        self.bias = nn.Parameter(torch.empty(members, copies, 1, n_out))
        bound = 1.0 / math.sqrt(n_in)
        with torch.no_grad():
            for e, g in enumerate(gens):
                self.weight[e].uniform_(-bound, bound, generator=g)
                self.bias[e].uniform_(-bound, bound, generator=g)

    def forward(self, x: Tensor, subset: Tensor | None = None) -> Tensor:
        """``subset`` [E, M] (optional) picks M of the K copies per member."""
        weight, bias = self.weight, self.bias
        if subset is not None:
            members = torch.arange(len(subset), device=subset.device)[:, None]
            weight, bias = weight[members, subset], bias[members, subset]
        E, K, n_in, n_out = weight.shape
        B = x.shape[-2]
        y = _in_precision(
            self.compute_dtype or weight.dtype,  # a head after low-precision layers: fp32
            _affine,
            bias.reshape(E * K, 1, n_out),
            x.reshape(E * K, B, n_in),
            weight.reshape(E * K, n_in, n_out),
        )
        return y.reshape(E, K, B, n_out)


PRECISIONS = {"fp32": None, "bf16": torch.bfloat16}


def set_precision(module: nn.Module, precision: str) -> None:
    """``precision=bf16``: every matmul and convolution of ``module`` but the output layers runs
    in bf16 (accumulating in fp32); parameters, and everything outside these layers, stay fp32.
    Output layers (the scalar Q heads, the actors' action, mean and log σ heads, DQN's Q head)
    stay fp32: Q ≈ 300 in bf16 has a resolution near 1, the size of a TD error."""
    dtype = PRECISIONS[precision]
    for m in module.modules():
        if isinstance(m, (EnsembleLinear, EnsembleConv2d)) and not getattr(m, "head", False):
            m.compute_dtype = dtype


class MLP(nn.Module):
    """EnsembleLinear layers of ``sizes`` with ReLU between them (and after the last if asked)."""

    def __init__(
        self, members: int, copies: int, sizes: list[int], gens: list[torch.Generator], relu_last: bool = False
    ) -> None:
        super().__init__()
        self.layers = nn.ModuleList(
            EnsembleLinear(members, copies, n_in, n_out, gens) for n_in, n_out in zip(sizes[:-1], sizes[1:])
        )
        self.layers[-1].head = not relu_last  # a trunk (relu_last) has no output layer of its own
        self.relu_last = relu_last

    def forward(self, x: Tensor, subset: Tensor | None = None) -> Tensor:
        for i, layer in enumerate(self.layers):
            x = layer(x, subset)
            if self.relu_last or i < len(self.layers) - 1:
                x = torch.relu(x)
        return x

    def flops(self, batch_size: int) -> int:
        """Multiply-add FLOPs of one forward pass of one copy on ``batch_size`` inputs."""
        return sum(2 * batch_size * layer.weight.shape[2] * layer.weight.shape[3] for layer in self.layers)


class QEnsemble(nn.Module):
    """K critics Q(s, a) per member, one batched ensemble: obs [E, B, o], act [E, B, a] → [E, K, B]
    (or [E, M, B] for a ``subset`` [E, M] of the critics)."""

    def __init__(
        self, members: int, critics: int, obs_dim: int, act_dim: int, hidden: list[int], gens: list[torch.Generator]
    ) -> None:
        super().__init__()
        self.critics = critics
        self.net = MLP(members, critics, [obs_dim + act_dim, *hidden, 1], gens)

    def forward(self, obs: Tensor, act: Tensor, subset: Tensor | None = None) -> Tensor:
        x = torch.cat([obs, act], -1).unsqueeze(1)
        x = x.expand(x.shape[0], self.critics if subset is None else subset.shape[1], *x.shape[2:])
        return self.net(x, subset).squeeze(-1)


class DeterministicActor(nn.Module):
    """π(s) = tanh(MLP(s)) · scale + bias (CleanRL's DDPG/TD3 actor): obs [E, B, o] → [E, B, a]."""

    def __init__(
        self,
        members: int,
        obs_dim: int,
        act_dim: int,
        hidden: list[int],
        scale: Tensor,
        bias: Tensor,
        gens: list[torch.Generator],
    ) -> None:
        super().__init__()
        self.net = MLP(members, 1, [obs_dim, *hidden, act_dim], gens)
        self.register_buffer("scale", scale, persistent=False)
        self.register_buffer("offset", bias, persistent=False)

    def forward(self, obs: Tensor) -> Tensor:
        return torch.tanh(self.net(obs.unsqueeze(1)).squeeze(1)) * self.scale + self.offset


class GaussianActor(nn.Module):
    """CleanRL's SAC actor: a tanh-squashed Gaussian with log σ squashed into [-5, 2]."""

    def __init__(
        self,
        members: int,
        obs_dim: int,
        act_dim: int,
        hidden: list[int],
        scale: Tensor,
        bias: Tensor,
        gens: list[torch.Generator],
    ) -> None:
        super().__init__()
        self.trunk = MLP(members, 1, [obs_dim, *hidden], gens, relu_last=True)
        self.mean = EnsembleLinear(members, 1, hidden[-1], act_dim, gens, head=True)
        self.log_std = EnsembleLinear(members, 1, hidden[-1], act_dim, gens, head=True)
        self.register_buffer("scale", scale, persistent=False)
        self.register_buffer("offset", bias, persistent=False)

    def forward(self, obs: Tensor) -> tuple[Tensor, Tensor]:
        h = self.trunk(obs.unsqueeze(1))
        log_std = torch.tanh(self.log_std(h).squeeze(1))
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)
        return self.mean(h).squeeze(1), log_std

    def sample(self, obs: Tensor, noise: Tensor) -> tuple[Tensor, Tensor]:
        """Reparameterised action and its log-probability [E, B] for standard-normal ``noise``."""
        mean, log_std = self(obs)
        y = torch.tanh(mean + log_std.exp() * noise)
        log_prob = -0.5 * noise.square() - log_std - 0.5 * math.log(2 * math.pi)
        log_prob = log_prob - torch.log(self.scale * (1 - y.square()) + 1e-6)
        return y * self.scale + self.offset, log_prob.sum(-1)

    def deterministic(self, obs: Tensor) -> Tensor:
        return torch.tanh(self(obs)[0]) * self.scale + self.offset


class EnsembleConv2d(nn.Module):
    """A conv layer's weights for E members; ``forward(x, e)`` convolves member e's input [B, C, H, W].
    Initialised like ``torch.nn.Conv2d`` (U(±1/√fan_in)), member e from its own generator;
    ``compute_dtype`` as for EnsembleLinear. Each member convolves alone, as in its lone run: one
    grouped convolution over all members takes other kernels, which sum in another order (its
    numbers differ from the lone run's in the last bits, forward and backward)."""

    compute_dtype: torch.dtype | None = None

    def __init__(
        self, members: int, c_in: int, c_out: int, kernel: int, stride: int, gens: list[torch.Generator]
    ) -> None:
        super().__init__()
        self.stride = stride
        self.weight = nn.Parameter(torch.empty(members, c_out, c_in, kernel, kernel))
        self.bias = nn.Parameter(torch.empty(members, c_out))
        bound = 1.0 / math.sqrt(c_in * kernel * kernel)
        with torch.no_grad():
            for e, g in enumerate(gens):
                self.weight[e].uniform_(-bound, bound, generator=g)
                self.bias[e].uniform_(-bound, bound, generator=g)

    def forward(self, x: Tensor, member: int) -> Tensor:
        """Member ``member``'s convolution of its own input: [B, C, H, W] → [B, C', H', W']."""
        return _in_precision(
            self.compute_dtype or self.weight.dtype, self._conv, x, self.weight[member], self.bias[member]
        )

    def _conv(self, x: Tensor, weight: Tensor, bias: Tensor) -> Tensor:
        return F.conv2d(x, weight, bias, self.stride)


class QNetwork(nn.Module):
    """Q(s, ·) for discrete actions, per member: obs [E, B, *obs] → [E, 1, B, n_actions].

    ``torso``: ``mlp`` (CleanRL's DQN: 120-84 on CartPole; ``hidden`` sets it), ``minatar`` (the
    MinAtar paper's net: conv 16 3×3 → FC 128, on (10, 10, C) bool frames) or ``nature`` (the
    Nature DQN CNN: 32-8-4, 64-4-2, 64-3-1, FC 512, on (4, 84, 84) uint8 frames). The input is
    multiplied by ``obs_scale`` first (``algo.obs_scale``: 1 feeds Atari's raw 0-255 frames, as
    Tianshou's atari_dqn does; 1/255 is the Nature DQN's and CleanRL's scaling)."""

    def __init__(
        self,
        members: int,
        obs_shape: tuple[int, ...],
        n_actions: int,
        torso: str,
        hidden: list[int],
        gens: list[torch.Generator],
        obs_scale: float = 1.0,
    ) -> None:
        super().__init__()
        self.torso, self.obs_scale = torso, float(obs_scale)
        if torso == "mlp":
            self.convs = nn.ModuleList()
            flat = obs_shape[0]
        elif torso == "minatar":
            h, w, c = obs_shape
            self.convs = nn.ModuleList([EnsembleConv2d(members, c, 16, 3, 1, gens)])
            flat, hidden = 16 * (h - 2) * (w - 2), [128]
        elif torso == "nature":
            c, h, w = obs_shape
            self.convs = nn.ModuleList(
                [
                    EnsembleConv2d(members, c, 32, 8, 4, gens),
                    EnsembleConv2d(members, 32, 64, 4, 2, gens),
                    EnsembleConv2d(members, 64, 64, 3, 1, gens),
                ]
            )
            for k, s in ((8, 4), (4, 2), (3, 1)):
                h, w = (h - k) // s + 1, (w - k) // s + 1
            flat, hidden = 64 * h * w, [512]
        else:
            raise ValueError(f"algo.torso must be mlp, minatar or nature (got {torso}).")
        self.head = MLP(members, 1, [flat, *hidden, n_actions], gens)

    def forward(self, obs: Tensor) -> Tensor:
        x = obs.float()
        if self.torso == "minatar":
            x = x.permute(0, 1, 4, 2, 3)  # HWC → CHW
        if self.obs_scale != 1.0:
            x = x * self.obs_scale
        if self.convs:  # member by member (EnsembleConv2d), then the head for all members at once
            feats = []
            for e in range(x.shape[0]):
                xe = x[e]
                for conv in self.convs:
                    xe = torch.relu(conv(xe, e))
                feats.append(xe.flatten(1))
            x = torch.stack(feats) if len(feats) > 1 else feats[0].unsqueeze(0)  # a lone run: no copy
        return self.head(x.flatten(2).unsqueeze(1))
