"""The sequential selective scan (the reference, as ``mamba_ssm``'s ``selective_scan_ref``)
and the input/output handling that every implementation shares."""

from __future__ import annotations

import torch
import torch.nn.functional as F

from mambamos.ops.gradients import needs_grad


def prepare(u, delta, A, B, C, delta_bias, delta_softplus):
    """Common preprocessing: float32/64 compute, bias + softplus, B and C as (B, G, N, L)."""
    dtype = torch.float64 if u.dtype == torch.float64 else torch.float32
    u, delta, A, B, C = (t.to(dtype) for t in (u, delta, A, B, C))
    if delta_bias is not None:
        delta = delta + delta_bias.to(dtype)[None, :, None]
    if delta_softplus:
        delta = F.softplus(delta)
    dim = u.shape[1]

    def per_channel(m: torch.Tensor) -> torch.Tensor:
        if m.dim() == 3:  # (B, N, L): one group shared by all channels
            return m.unsqueeze(1)
        groups = m.shape[1]
        if dim % groups:
            raise ValueError(f"{groups} groups do not divide {dim} channels")
        return m if groups == 1 else m.repeat_interleave(dim // groups, dim=1)

    return u, delta, A, per_channel(B), per_channel(C)


def finish(y, u, D, z, out_dtype):
    if not needs_grad(y, u, D, z):
        if D is not None:  # inference: in place, no (B, D, L) temporaries
            y.addcmul_(u, D.to(y.dtype)[None, :, None])
        if z is not None:
            y.mul_(F.silu(z.to(y.dtype)))
        return y.to(out_dtype)
    out = y if D is None else y + u * D.to(y.dtype)[None, :, None]
    if z is not None:
        out = out * F.silu(z.to(y.dtype))
    return out.to(out_dtype)


def selective_scan_sequential(
    u,
    delta,
    A,
    B,
    C,
    D=None,
    z=None,
    delta_bias=None,
    delta_softplus=False,
    return_last_state=False,
):
    """The reference: a Python loop over L, exactly as ``selective_scan_ref`` defines it."""
    out_dtype = u.dtype
    u, delta, A, B, C = prepare(u, delta, A, B, C, delta_bias, delta_softplus)
    batch, dim, length = u.shape
    x = u.new_zeros(batch, dim, A.shape[1])
    ys = []
    for t in range(length):
        x = (
            torch.exp(delta[:, :, t, None] * A) * x
            + (delta[:, :, t] * u[:, :, t])[..., None] * B[:, :, :, t]
        )
        ys.append((x * C[:, :, :, t]).sum(-1))
    y = torch.stack(ys, dim=-1) if ys else u.new_zeros(batch, dim, 0)
    out = finish(y, u, D, z, out_dtype)
    return (out, x) if return_last_state else out
