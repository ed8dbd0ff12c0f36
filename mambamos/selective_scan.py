"""Selective scan (Mamba v1 S6) in plain PyTorch, with dispatch to ``mamba_ssm`` on CUDA.

Shapes follow ``mamba_ssm.ops.selective_scan_interface.selective_scan_fn``: ``u``, ``delta`` and
``z`` are (B, D, L), ``A`` is (D, N), ``B`` and ``C`` are (B, N, L) or (B, G, N, L) with G
groups dividing D, ``D`` and ``delta_bias`` are (D,). The recurrence is
``x_t = exp(delta_t A) x_{t-1} + delta_t B_t u_t``, ``y_t = <C_t, x_t>``, and the output is
``(y + D u) * silu(z)``.

:func:`selective_scan_chunked` splits L into chunks of ``chunk`` tokens. Inside a chunk the state
has the closed form ``x_t = e^{S_t} (x_0 + sum_{s<=t} e^{-S_s} dBu_s)`` with ``S_t`` the cumulative
``delta A`` from the chunk start; across chunks only the (B, D, N) state is carried. ``block``
tokens (a whole number of chunks) are evaluated at once to cut Python overhead. When some chunk's
cumulative decay would overflow ``exp``, the chunk length is halved for that block (length 1 is
the plain recurrence step), so the result is exact and finite for any length and any decay.
Gradients come from autograd over this code; under grad each block is checkpointed (reentrant
checkpointing: the non-reentrant kind kept the block intermediates alive here), so the working
memory is O(B * D * N * block) plus the (B, D, L) inputs and outputs and one (B, D, N) state per
block. Reentrant checkpointing supports ``loss.backward()`` but not ``torch.autograd.grad``;
pass ``use_checkpoint=False`` for the latter.
"""

from __future__ import annotations

import logging

import torch
import torch.nn.functional as F
from torch.utils.checkpoint import checkpoint

log = logging.getLogger(__name__)

# Largest |cumulative delta*A| inside a chunk for which exp(+-S) stays far from overflow.
_EXP_LIMIT = {torch.float64: 600.0, torch.float32: 60.0}


def _prepare(u, delta, A, B, C, delta_bias, delta_softplus):
    """Common preprocessing: float32/64 compute, bias + softplus, groups expanded to (B, D, N, L)."""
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


def _finish(y, u, D, z, out_dtype):
    if not (torch.is_grad_enabled() and any(t is not None and t.requires_grad for t in (y, u, D, z))):
        if D is not None:  # inference: in place, no (B, D, L) temporaries
            y.addcmul_(u, D.to(y.dtype)[None, :, None])
        if z is not None:
            y.mul_(F.silu(z.to(y.dtype)))
        return y.to(out_dtype)
    out = y if D is None else y + u * D.to(y.dtype)[None, :, None]
    if z is not None:
        out = out * F.silu(z.to(y.dtype))
    return out.to(out_dtype)


def selective_scan_sequential(u, delta, A, B, C, D=None, z=None, delta_bias=None,
                              delta_softplus=False, return_last_state=False):
    """The reference: a Python loop over L, exactly as ``selective_scan_ref`` defines it."""
    out_dtype = u.dtype
    u, delta, A, B, C = _prepare(u, delta, A, B, C, delta_bias, delta_softplus)
    batch, dim, length = u.shape
    x = u.new_zeros(batch, dim, A.shape[1])
    ys = []
    for t in range(length):
        x = torch.exp(delta[:, :, t, None] * A) * x + (delta[:, :, t] * u[:, :, t])[..., None] * B[:, :, :, t]
        ys.append((x * C[:, :, :, t]).sum(-1))
    y = torch.stack(ys, dim=-1) if ys else u.new_zeros(batch, dim, 0)
    out = _finish(y, u, D, z, out_dtype)
    return (out, x) if return_last_state else out


def _block_step(u, delta, A, B, C, x0, chunk: int):
    """Scan one block of tokens as K chunks of length T, all chunks at once.

    u, delta: (B, D, L); B, C: (B, G, N, L) with G in {1, D}; x0: (B, D, N). Inside every chunk
    the state from a zero start is ``h_t = e^{S_t} cumsum_s(e^{-S_s} dBu_s)``; the chunk start
    states are then carried sequentially over the K chunks (tiny (B, D, N) steps) and added as
    ``e^{S_t} x_start``. Returns y (B, D, L) and the final state.
    """
    batch, dim, length = u.shape
    size = min(chunk, length)
    chunks = -(-length // size)
    extra = chunks * size - length
    if extra:  # delta = 0 on padding: decay 1 and no input, so the state passes through unchanged
        u, delta = F.pad(u, (0, extra)), F.pad(delta, (0, extra))
        B, C = F.pad(B, (0, extra)), F.pad(C, (0, extra))
    u = u.view(batch, dim, chunks, size)
    delta = delta.view(batch, dim, chunks, size)
    B = B.view(batch, B.shape[1], B.shape[2], chunks, size).permute(0, 1, 3, 4, 2)  # (B, G, K, T, N)
    C = C.view(batch, C.shape[1], C.shape[2], chunks, size).permute(0, 1, 3, 4, 2)
    S = torch.cumsum(delta.unsqueeze(-1) * A[:, None, None, :], dim=3)  # (B, D, K, T, N)
    if size > 1 and bool(S[:, :, :, -1].abs().amax() > _EXP_LIMIT[u.dtype]):
        # Some chunk decays too much for exp(+-S): halve the chunk length (length 1 is exact).
        return _block_step(_unchunk(u, length), _unchunk(delta, length), A,
                           _unchunk_bc(B, length), _unchunk_bc(C, length), x0, size // 2)
    eS = torch.exp(S)
    dBu = (delta * u).unsqueeze(-1) * B
    grad = torch.is_grad_enabled() and any(t.requires_grad for t in (u, delta, A, B, C, x0))
    if size == 1:
        h_local = dBu  # state from a zero start after one step
    elif grad:
        h_local = eS * torch.cumsum(dBu * torch.exp(-S), dim=3)
    else:  # inference: same arithmetic, in place (e^{-S} as 1 / e^{S} is safe without backward)
        h_local = torch.cumsum(dBu.mul_(torch.reciprocal(eS)), dim=3).mul_(eS)
    decay, end = eS[:, :, :, -1], h_local[:, :, :, -1]  # (B, D, K, N)
    starts = []
    x = x0
    for k in range(chunks):
        starts.append(x)
        x = decay[:, :, k] * x + end[:, :, k]
    x_start = torch.stack(starts, dim=2).unsqueeze(3)
    if grad:
        y = ((h_local + eS * x_start) * C).sum(-1)  # (B, D, K, T)
    else:
        y = eS.mul_(x_start).add_(h_local).mul_(C).sum(-1)
    return y.reshape(batch, dim, chunks * size)[..., :length], x


def _unchunk(t, length):
    return t.reshape(t.shape[0], t.shape[1], -1)[..., :length]


def _unchunk_bc(t, length):  # (B, G, K, T, N) -> (B, G, N, L)
    return t.permute(0, 1, 4, 2, 3).reshape(t.shape[0], t.shape[1], t.shape[4], -1)[..., :length]


def selective_scan_chunked(u, delta, A, B, C, D=None, z=None, delta_bias=None,
                           delta_softplus=False, return_last_state=False, chunk: int = 64,
                           block: int = 2048, use_checkpoint: bool | None = None):
    """Chunked selective scan; same signature and results as the sequential reference.

    ``chunk`` is the closed-form length (small, for numerical range); ``block`` tokens are
    processed at once (working memory O(B * D * N * block)); the state is carried across blocks.
    """
    if chunk < 1 or block < 1:
        raise ValueError(f"chunk and block must be >= 1, got {chunk}, {block}")
    block = max(block // chunk, 1) * chunk
    out_dtype = u.dtype
    u, delta, A, B, C = _prepare(u, delta, A, B, C, delta_bias, delta_softplus)
    batch, dim, length = u.shape
    x = u.new_zeros(batch, dim, A.shape[1])
    grad = torch.is_grad_enabled() and any(t.requires_grad for t in (u, delta, A, B, C))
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
    out = _finish(y, u, D, z, out_dtype)
    return (out, x) if return_last_state else out


def mamba_ssm_kernel():
    """``mamba_ssm``'s ``selective_scan_fn`` when it imports, else None."""
    try:
        from mamba_ssm.ops.selective_scan_interface import selective_scan_fn
    except (ImportError, OSError) as error:  # missing package or a broken CUDA extension
        log.debug("mamba_ssm selective scan unavailable: %s", error)
        return None
    return selective_scan_fn


def scan_backend(u: torch.Tensor, backend: str = "auto") -> str:
    """Which implementation :func:`selective_scan` will use for this tensor."""
    if backend not in ("auto", "chunked", "sequential", "mamba_ssm"):
        raise ValueError(f"unknown selective-scan backend {backend!r}")
    if backend != "auto":
        return backend
    if u.is_cuda and mamba_ssm_kernel() is not None:
        return "mamba_ssm"
    return "chunked"


def selective_scan(u, delta, A, B, C, D=None, z=None, delta_bias=None, delta_softplus=False,
                   backend: str = "auto", chunk: int = 64, block: int = 2048):
    """Selective scan with run-time dispatch: ``mamba_ssm`` on CUDA when installed, else chunked.

    The ``mamba_ssm`` path is selected at run time but has not been checked on a GPU here.
    """
    chosen = scan_backend(u, backend)
    if chosen == "mamba_ssm":
        kernel = mamba_ssm_kernel()
        if kernel is None:
            raise RuntimeError("backend 'mamba_ssm' requested but mamba_ssm does not import")
        return kernel(u.contiguous(), delta.contiguous(), A.contiguous(), B.contiguous(),
                      C.contiguous(), D, z, delta_bias, delta_softplus)
    if chosen == "sequential":
        return selective_scan_sequential(u, delta, A, B, C, D, z, delta_bias, delta_softplus)
    return selective_scan_chunked(u, delta, A, B, C, D, z, delta_bias, delta_softplus,
                                  chunk=chunk, block=block)
