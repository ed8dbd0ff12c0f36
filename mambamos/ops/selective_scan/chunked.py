"""The chunked selective scan: closed form inside chunks, state carried across them.

See :mod:`mambamos.ops.selective_scan` for the shapes and the method.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch.utils.checkpoint import checkpoint

from mambamos.ops.gradients import needs_grad
from mambamos.ops.selective_scan.reference import finish, prepare

# Largest |cumulative delta*A| inside a chunk for which exp(+-S) stays far from overflow.
_EXP_LIMIT = {torch.float64: 600.0, torch.float32: 60.0}


def _safe_chunk(delta: torch.Tensor, A: torch.Tensor, size: int) -> int:
    """The largest power-of-two fraction of ``size`` for which no chunk's cumulative decay
    ``sum_t |delta_t| * max_n |A_dn|`` (exact for the worst n when delta >= 0) exceeds the
    exp limit."""
    limit = _EXP_LIMIT[delta.dtype]
    rate = delta.abs() * A.abs().amax(dim=1)[None, :, None]  # (B, D, L), bounds |S| per chunk
    length = rate.shape[-1]
    while size > 1:
        chunks = -(-length // size)
        sums = F.pad(rate, (0, chunks * size - length)).view(*rate.shape[:2], chunks, size).sum(-1)
        if bool(sums.amax() <= limit):
            break
        size //= 2
    return size


def _block_step(u, delta, A, B, C, x0, chunk: int):
    """Scan one block of tokens as K chunks of length T, all chunks at once.

    u, delta: (B, D, L); B, C: (B, G, N, L) with G in {1, D}; x0: (B, D, N). In every chunk
    ``S_t = A * cumsum_{s<=t}(delta_s)`` (A is constant in time, so the cumulative sum runs over
    (B, D, T) only), and from a zero start the state is ``e^{S_t} q_t`` with
    ``q_t = cumsum_s(e^{-S_s} dBu_s)``. The chunk start states are carried sequentially over the
    K chunks (tiny (B, D, N) steps); then ``y_t = sum_n C_t (e^{S_t} q_t + e^{S_t} x_start)``.
    Returns y (B, D, L) and the final state.
    """
    batch, dim, length = u.shape
    size = _safe_chunk(delta.detach(), A.detach(), min(chunk, length))
    chunks = -(-length // size)
    extra = chunks * size - length
    if extra:  # delta = 0 on padding: decay 1 and no input, so the state passes through unchanged
        u, delta = F.pad(u, (0, extra)), F.pad(delta, (0, extra))
        B, C = F.pad(B, (0, extra)), F.pad(C, (0, extra))
    u = u.view(batch, dim, chunks, size)
    delta = delta.view(batch, dim, chunks, size)
    B = B.view(batch, B.shape[1], B.shape[2], chunks, size).permute(
        0, 1, 3, 4, 2
    )  # (B, G, K, T, N)
    C = C.view(batch, C.shape[1], C.shape[2], chunks, size).permute(0, 1, 3, 4, 2)
    S = torch.cumsum(delta, dim=3).unsqueeze(-1) * A[:, None, None, :]  # (B, D, K, T, N)
    dBu = (delta * u).unsqueeze(-1) * B
    grad = needs_grad(u, delta, A, B, C, x0)
    # h: the state from a zero start at the chunk's beginning (one step: dBu, no e^{-S}).
    if grad:
        eS = torch.exp(S)
        h = dBu if size == 1 else eS * torch.cumsum(dBu * torch.exp(-S), dim=3)
    else:  # inference: the same arithmetic in place (dividing by e^{S} needs no backward)
        eS = S.exp_()
        h = dBu if size == 1 else torch.cumsum(dBu.div_(eS), dim=3).mul_(eS)
    decay, end = eS[:, :, :, -1], h[:, :, :, -1]  # (B, D, K, N)
    starts = []
    x = x0
    for k in range(chunks):
        starts.append(x)
        x = decay[:, :, k] * x + end[:, :, k]
    x_start = torch.stack(starts, dim=2).unsqueeze(3)
    if grad:
        y = ((h + eS * x_start) * C).sum(-1)  # (B, D, K, T)
    else:
        y = eS.mul_(x_start).add_(h).mul_(C).sum(-1)
    return y.reshape(batch, dim, chunks * size)[..., :length], x


def selective_scan_chunked(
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
    chunk: int = 64,
    block: int = 2048,
    use_checkpoint: bool | None = None,
):
    """Chunked selective scan; same signature and results as the sequential reference.

    ``chunk`` is the closed-form length (small, for numerical range); ``block`` tokens are
    processed at once (working memory O(B * D * N * block)); the state is carried across blocks.
    """
    if chunk < 1 or block < 1:
        raise ValueError(f"chunk and block must be >= 1, got {chunk}, {block}")
    block = max(block // chunk, 1) * chunk
    out_dtype = u.dtype
    u, delta, A, B, C = prepare(u, delta, A, B, C, delta_bias, delta_softplus)
    batch, dim, length = u.shape
    x = u.new_zeros(batch, dim, A.shape[1])
    grad = needs_grad(u, delta, A, B, C)
    use_checkpoint = grad if use_checkpoint is None else use_checkpoint
    ys = []
    y = None if grad else u.new_empty(batch, dim, length)  # inference: write in place, no concat
    for start in range(0, length, block):
        part = slice(start, start + block)
        args = (u[..., part], delta[..., part], A, B[..., part], C[..., part], x, chunk)
        if use_checkpoint:
            y_part, x = checkpoint(_block_step, *args, use_reentrant=True)
        else:
            y_part, x = _block_step(*args)
        if y is None:
            ys.append(y_part)
        else:
            y[..., part] = y_part
    if y is None:
        y = torch.cat(ys, dim=-1) if ys else u.new_zeros(batch, dim, 0)
    out = finish(y, u, D, z, out_dtype)
    return (out, x) if return_last_state else out
