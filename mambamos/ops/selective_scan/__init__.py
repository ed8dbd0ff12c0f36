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

At inference on the CPU (no gradient needed, every tensor on the CPU), ``"auto"`` picks
:func:`~mambamos.ops.selective_scan.compiled.selective_scan_compiled`: the sequential recurrence
compiled with numba, about 2.5x faster than the chunked scan on the ``cpu`` preset's KITTI-360
windows and equal to the reference to float rounding.
"""

from __future__ import annotations

import logging

import torch

from mambamos.ops.gradients import needs_grad
from mambamos.ops.selective_scan.chunked import selective_scan_chunked
from mambamos.ops.selective_scan.reference import selective_scan_sequential

__all__ = [
    "mamba_ssm_kernel",
    "scan_backend",
    "selective_scan",
    "selective_scan_chunked",
    "selective_scan_sequential",
]

log = logging.getLogger(__name__)


def mamba_ssm_kernel():
    """``mamba_ssm``'s ``selective_scan_fn`` when it imports, else None."""
    try:
        from mamba_ssm.ops.selective_scan_interface import selective_scan_fn
    except (ImportError, OSError) as error:  # missing package or a broken CUDA extension
        log.debug("mamba_ssm selective scan unavailable: %s", error)
        return None
    return selective_scan_fn


def scan_backend(u: torch.Tensor, backend: str = "auto", others=()) -> str:
    """Which implementation :func:`selective_scan` will use for ``u`` and the ``others``."""
    if backend not in ("auto", "chunked", "sequential", "mamba_ssm", "compiled"):
        raise ValueError(f"unknown selective-scan backend {backend!r}")
    if backend != "auto":
        return backend
    if u.is_cuda and mamba_ssm_kernel() is not None:
        return "mamba_ssm"
    tensors = [u, *others]
    if all(t is None or t.device.type == "cpu" for t in tensors) and not needs_grad(*tensors):
        return "compiled"
    return "chunked"


def selective_scan(
    u,
    delta,
    A,
    B,
    C,
    D=None,
    z=None,
    delta_bias=None,
    delta_softplus=False,
    backend: str = "auto",
    chunk: int = 64,
    block: int = 2048,
):
    """Selective scan with run-time dispatch: ``mamba_ssm`` on CUDA when installed, the compiled
    recurrence at inference on the CPU, else chunked.

    The ``mamba_ssm`` path is selected at run time but has not been checked on a GPU here.
    """
    chosen = scan_backend(u, backend, (delta, A, B, C, D, z, delta_bias))
    if chosen == "mamba_ssm":
        kernel = mamba_ssm_kernel()
        if kernel is None:
            raise RuntimeError("backend 'mamba_ssm' requested but mamba_ssm does not import")
        return kernel(
            u.contiguous(),
            delta.contiguous(),
            A.contiguous(),
            B.contiguous(),
            C.contiguous(),
            D,
            z,
            delta_bias,
            delta_softplus,
        )
    if chosen == "compiled":
        if needs_grad(u, delta, A, B, C, D, z, delta_bias):
            raise RuntimeError("backend 'compiled' has no backward; use 'chunked' under autograd")
        from mambamos.ops.selective_scan.compiled import selective_scan_compiled  # imports numba

        return selective_scan_compiled(u, delta, A, B, C, D, z, delta_bias, delta_softplus)
    if chosen == "sequential":
        return selective_scan_sequential(u, delta, A, B, C, D, z, delta_bias, delta_softplus)
    return selective_scan_chunked(
        u, delta, A, B, C, D, z, delta_bias, delta_softplus, chunk=chunk, block=block
    )
