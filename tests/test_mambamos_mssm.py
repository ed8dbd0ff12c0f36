"""MSSM against a literal transcription of the official padding layout (zero tokens before LN)."""

from __future__ import annotations

import torch
import torch.nn.functional as F

from mambamos.blocks.mssm import MotionAwareStateSpaceModel
from mambamos.ops.packing import packing
from mambamos.ops.selective_scan.reference import selective_scan_sequential


def zero_pad(values: torch.Tensor, groups: list[torch.Tensor]) -> torch.Tensor:
    """(N, C) items -> (G, max len, C), each group's items in order, zeros after them."""
    length = max(len(g) for g in groups)
    out = values.new_zeros(len(groups), length, values.shape[1])
    for row, members in enumerate(groups):
        out[row, : len(members)] = values[members]
    return out


def official_mssm(m: MotionAwareStateSpaceModel, x, batch, bt):
    """Zero-pad the raw features per sample and per (sample, scan), then LN, in_proj, ... ."""
    inner = m.d_inner
    samples = [torch.nonzero(batch == b).squeeze(1) for b in batch.unique()]
    scans = [torch.nonzero(bt == g).squeeze(1) for g in bt.unique()]
    multi = m.in_proj(m.norm(zero_pad(x, samples)))  # (B, L, 2 inner)
    x_m, z = multi[..., :inner].transpose(1, 2), multi[..., inner:].transpose(1, 2)
    x_s = (m.norm(zero_pad(x, scans)) @ m.in_proj.weight[:inner].t()).transpose(1, 2)
    mm = m.conv1d(x_m)
    s_groups = F.silu(m.conv1d_single(x_s)).transpose(1, 2)
    s_items = torch.zeros(x.shape[0], inner)
    for row, members in enumerate(scans):
        s_items[members] = s_groups[row, : len(members)]
    s = zero_pad(s_items, samples).transpose(1, 2)
    u = F.silu(torch.sigmoid(mm) * s + mm)
    x_dbl = m.x_proj(u.transpose(1, 2))
    r, n = m.dt_rank, m.d_state
    delta = (x_dbl[..., :r] @ m.dt_proj.weight.t()).transpose(1, 2)
    y = selective_scan_sequential(
        u,
        delta,
        -torch.exp(m.A_log),
        x_dbl[..., r : r + n].transpose(1, 2),
        x_dbl[..., r + n :].transpose(1, 2),
        m.D,
        z,
        delta_bias=m.dt_proj.bias,
        delta_softplus=True,
    )
    out = m.out_proj(y.transpose(1, 2))
    result = torch.zeros(x.shape[0], out.shape[-1])
    for row, members in enumerate(samples):
        result[members] = out[row, : len(members)]
    return result


def test_mssm_matches_the_official_padding_layout():
    torch.manual_seed(0)
    model = MotionAwareStateSpaceModel(8, d_state=4).eval()
    with torch.no_grad():  # a visible LayerNorm bias, so padding tokens are not zero
        model.norm.bias.normal_()
    gen = torch.Generator().manual_seed(1)
    # items in serialized order: sample 0 (23 items) then sample 1 (14), scans interleaved
    batch = torch.cat([torch.zeros(23, dtype=torch.long), torch.ones(14, dtype=torch.long)])
    tn = torch.randint(0, 3, (37,), generator=gen)
    bt = batch * 3 + tn
    x = torch.randn(37, 8, generator=gen)
    _, group = torch.unique(bt, return_inverse=True)
    with torch.no_grad():
        ours = model(x, packing(batch), packing(group))
        expected = official_mssm(model, x, batch, bt)
    assert torch.allclose(ours, expected, atol=1e-5)
