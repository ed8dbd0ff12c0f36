"""The inference selective scan on the CPU: the sequential recurrence in one compiled loop.

For each (batch, channel) the (N,) state stays in a small local array while the loop walks a
block of tokens: ``x = dA_t x + delta_t u_t B_t``, ``y_t = <C_t, x>``. The decays
``dA = exp(delta A)`` of the block come from torch's vectorised ``exp`` first (numba has no
vectorised ``exp`` here, and a scalar one per (channel, token, state) cost more than the whole
chunked scan), so a block holds one (B, D, T, N) temporary instead of the chunked scan's
dozen. The bias, softplus, D skip and gate are the reference's own code (``prepare``,
``finish``). The sum runs one step at a time, as in ``selective_scan_sequential``, not in the
chunked closed form: the two agree to float rounding. No autograd: :func:`selective_scan` uses
it only when no gradient is needed and every tensor is on the CPU. Compiled with numba
(``cache=True``: once per install).
"""

from __future__ import annotations

import torch
from numba import njit

from mambamos.ops.selective_scan.reference import finish, prepare


@njit(cache=True, nogil=True)
def _scan_block(decay, delta, u, B, C, start, state, y):
    """Tokens ``start .. start + T`` of every (batch, channel): decay (Bt, Dm, T, N);
    delta, u, y (Bt, Dm, L); B, C (Bt, G, L, N) with G in {1, Dm}; state (Bt, Dm, N), updated."""
    batch, dim, steps, states = decay.shape
    shared = B.shape[1] == 1
    for b in range(batch):
        for d in range(dim):
            g = 0 if shared else d
            x = state[b, d]
            for s in range(steps):
                t = start + s
                du = delta[b, d, t] * u[b, d, t]
                acc = 0.0
                for n in range(states):
                    x[n] = decay[b, d, s, n] * x[n] + du * B[b, g, t, n]
                    acc += x[n] * C[b, g, t, n]
                y[b, d, t] = acc


def selective_scan_compiled(u, delta, A, B, C, D=None, z=None, delta_bias=None,
                            delta_softplus=False, block: int = 4096):
    """Same signature and results (to float rounding) as the sequential reference; CPU tensors
    without gradients only. ``block`` tokens share one exp call (memory O(B * D * N * block))."""
    out_dtype = u.dtype
    u, delta, A, B, C = (t.detach() for t in prepare(u, delta, A, B, C, delta_bias, delta_softplus))
    batch, dim, length = u.shape
    u, delta = u.contiguous(), delta.contiguous()
    B_t, C_t = (m.transpose(2, 3).contiguous() for m in (B, C))  # (B, G, L, N): a token's N adjacent
    state = u.new_zeros(batch, dim, A.shape[1])
    y = u.new_empty(batch, dim, length)
    arrays = [t.numpy() for t in (delta, u, B_t, C_t)]
    for start in range(0, length, block):
        decay = torch.exp(delta[..., start:start + block, None] * A[:, None, :])
        _scan_block(decay.numpy(), *arrays, start, state.numpy(), y.numpy())
    return finish(y, u, D.detach() if D is not None else None,
                  z.detach() if z is not None else None, out_dtype)
