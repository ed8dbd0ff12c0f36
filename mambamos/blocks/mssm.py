"""MSSM, the motion-aware state space model (``mssm.py`` of the official code), and its block wrapper.

Multi-scan branch: ``[x_m, z] = in_proj(LN(x))``, ``m = conv1d(x_m)`` (depthwise, k=5, padding 2:
non-causal), ``w = sigmoid(m)``. Single-scan branch ("reversed aggregation"): the same x half of
``in_proj`` over each (batch, scan) group, ``s = SiLU(conv1d_single(.))``, put back in the multi
layout. Then ``u = SiLU(w * s + m)`` goes through one forward selective scan gated by ``SiLU(z)``
with the D skip, and ``out_proj``. Padding tokens are zeros before the LayerNorm, as officially,
so they enter the convolutions as ``in_proj(LN.bias)``.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from mambamos.ops.gradients import needs_grad
from mambamos.ops.packing import Packing, packing
from mambamos.ops.selective_scan import scan_backend, selective_scan
from mambamos.point import Point


class MotionAwareStateSpaceModel(nn.Module):
    def __init__(
        self,
        channels: int,
        d_state: int = 16,
        d_conv: int = 5,
        expand: int = 2,
        dt_min: float = 1e-3,
        dt_max: float = 0.1,
        dt_init_floor: float = 1e-4,
        scan_backend: str = "auto",
        scan_chunk: int = 64,
    ):
        super().__init__()
        inner = expand * channels
        self.d_inner, self.d_state = inner, d_state
        self.dt_rank = math.ceil(channels / 16)
        self.scan_backend, self.scan_chunk = scan_backend, scan_chunk
        # A_log and D are registered first so that they precede the submodules in state_dict().
        a = torch.arange(1, d_state + 1, dtype=torch.float32).repeat(inner, 1)
        self.A_log = nn.Parameter(torch.log(a))
        self.D = nn.Parameter(torch.ones(inner))
        self.norm = nn.LayerNorm(channels)
        self.in_proj = nn.Linear(channels, 2 * inner, bias=False)
        self.conv1d = nn.Conv1d(inner, inner, d_conv, padding=(d_conv - 1) // 2, groups=inner)
        self.conv1d_single = nn.Conv1d(
            inner, inner, d_conv, padding=(d_conv - 1) // 2, groups=inner
        )
        self.x_proj = nn.Linear(inner, self.dt_rank + 2 * d_state, bias=False)
        self.dt_proj = nn.Linear(self.dt_rank, inner, bias=True)
        self.out_proj = nn.Linear(inner, channels, bias=False)
        self._init_dt(dt_min, dt_max, dt_init_floor)

    def _init_dt(self, dt_min: float, dt_max: float, floor: float) -> None:
        """Mamba v1: dt_proj weight ~ U(+-rank^-0.5), bias = softplus^-1(dt), dt log-uniform."""
        std = self.dt_rank**-0.5
        nn.init.uniform_(self.dt_proj.weight, -std, std)
        dt = torch.exp(
            torch.rand(self.d_inner) * (math.log(dt_max) - math.log(dt_min)) + math.log(dt_min)
        )
        dt = dt.clamp(min=floor)
        with torch.no_grad():
            self.dt_proj.bias.copy_(dt + torch.log(-torch.expm1(-dt)))

    def forward(self, x: torch.Tensor, multi: Packing, single: Packing) -> torch.Tensor:
        """``x`` (N, C) in serialized order -> (N, C) in the same order."""
        inner = self.d_inner
        xz = self.in_proj(self.norm(x))
        pad = self.in_proj(self.norm.bias)  # LN of a zero padding token is its bias
        a = -torch.exp(self.A_log.float())
        if scan_backend(xz, self.scan_backend, (a,)) == "compiled" and not needs_grad(
            xz
        ):  # CPU inference
            return self._forward_tokens(xz, pad, a, multi, single)
        x_multi = multi.pad(xz[:, :inner], pad[:inner]).transpose(1, 2)
        z = multi.pad(xz[:, inner:], pad[inner:]).transpose(1, 2)
        x_single = single.pad(xz[:, :inner], pad[:inner]).transpose(1, 2)

        m = self.conv1d(x_multi)
        weight = torch.sigmoid(m)
        s = F.silu(self.conv1d_single(x_single))
        s = multi.pad(single.unpad(s.transpose(1, 2))).transpose(1, 2)
        u = F.silu(weight * s + m)

        x_dbl = self.x_proj(u.transpose(1, 2))  # (B, L, rank + 2N)
        rank, n = self.dt_rank, self.d_state
        delta = (x_dbl[..., :rank] @ self.dt_proj.weight.t()).transpose(1, 2)
        b = x_dbl[..., rank : rank + n].transpose(1, 2).contiguous()
        c = x_dbl[..., rank + n :].transpose(1, 2).contiguous()
        y = selective_scan(
            u.contiguous(),
            delta.contiguous(),
            a,
            b,
            c,
            self.D.float(),
            z.contiguous(),
            delta_bias=self.dt_proj.bias.float(),
            delta_softplus=True,
            backend=self.scan_backend,
            chunk=self.scan_chunk,
        )
        return multi.unpad(self.out_proj(y.transpose(1, 2)))

    def _forward_tokens(
        self, xz: torch.Tensor, pad: torch.Tensor, a: torch.Tensor, multi: Packing, single: Packing
    ) -> torch.Tensor:
        """``forward`` at CPU inference, every tensor token-major (B, L, D): the depthwise
        convolutions read the padded tokens as they are (:mod:`mambamos.ops.depthwise`, oneDNN's
        sums), so nothing is transposed into (B, D, L) and back; the same values as ``forward``."""
        from mambamos.ops.depthwise import depthwise_conv_tokens  # imports numba

        inner = self.d_inner
        x_multi = multi.pad(xz[:, :inner], pad[:inner])
        z = multi.pad(xz[:, inner:], pad[inner:])
        m = depthwise_conv_tokens(x_multi, self.conv1d)
        s = F.silu(
            depthwise_conv_tokens(single.pad(xz[:, :inner], pad[:inner]), self.conv1d_single)
        )
        u = F.silu(torch.sigmoid(m) * multi.pad(single.unpad(s)) + m)
        x_dbl = self.x_proj(u)
        return multi.unpad(
            self.out_proj(self._scan_tokens(u.transpose(1, 2), x_dbl, a, z.transpose(1, 2)))
        )

    def _scan_tokens(
        self, u: torch.Tensor, x_dbl: torch.Tensor, a: torch.Tensor, z: torch.Tensor
    ) -> torch.Tensor:
        """The same scan in (B, L, D) token-major layout (:func:`selective_scan_tokens`): no
        operand is transposed into (B, D, L) and back. ``u`` and ``z`` are (B, D, L) views."""
        from mambamos.ops.selective_scan.compiled import selective_scan_tokens  # imports numba

        rank, n = self.dt_rank, self.d_state
        delta = F.softplus(x_dbl[..., :rank] @ self.dt_proj.weight.t() + self.dt_proj.bias.float())
        return selective_scan_tokens(
            u.transpose(1, 2),
            delta,
            a,
            x_dbl[..., rank : rank + n],
            x_dbl[..., rank + n :],
            self.D.float(),
            F.silu(z.transpose(1, 2)),
        )


class MotionAwareStateSpaceModelBlock(nn.Module):
    """Serializes the points in one order, packs per sample and per (sample, scan), runs MSSM."""

    def __init__(self, channels: int, **mssm_options):
        super().__init__()
        self.mamba = MotionAwareStateSpaceModel(channels, **mssm_options)

    def forward(self, feat: torch.Tensor, point: Point, order_index: int) -> torch.Tensor:
        order = point.serialized_order[order_index]
        multi = packing(point.batch[order])
        bt = point.bt[order]
        # unique(bt, return_inverse=True)'s inverse without sorting: ids are small and dense
        group = (torch.cumsum(torch.bincount(bt) > 0, 0) - 1).index_select(0, bt)
        single = packing(group)
        # index_select copies rows (advanced indexing goes element by element): the same values
        out = self.mamba(feat.index_select(0, order), multi, single)
        return out.index_select(0, point.serialized_inverse[order_index])
