"""The inference selective scan on the CPU: the sequential recurrence in one compiled loop.

The loop walks the tokens of a block and, for each, every channel's (N,) state (kept in a
(B, D, N) array that stays in the L1 cache): ``x = dA_t x + delta_t u_t B_t``,
``y_t = (<C_t, x> + D u_t) * gate_t``. The decays ``dA = exp(delta A)`` of the block come from
torch's vectorised ``exp`` first (numba has no vectorised ``exp`` here, and a scalar one per
(channel, token, state) cost more than the whole chunked scan), so a block holds one
(B, T, D, N) temporary instead of the chunked scan's dozen. Tensors are read token-major,
(B, L, D), as MSSM's projections produce them, with whatever strides they have: MSSM calls
:func:`selective_scan_tokens` and no operand is transposed or copied. The sum runs one step
at a time, as in ``selective_scan_sequential``, not in the chunked closed form: the two agree
to float rounding. No autograd: used only when no gradient is needed and every tensor is on
the CPU. Compiled with numba (``cache=True``: once per install).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from mambamos.kernels import kernel
from mambamos.ops.selective_scan.reference import prepare


@kernel
def _scan_block(decay, delta, u, B, C, D, gate, start, state, y):
    """Tokens ``start .. start + T``: decay (Bt, T, Dm, N); delta, u, gate, y (Bt, L, Dm)
    (gate with L = 0: no gate); B, C (Bt, L, G, N), G in {1, Dm}; D (Dm,); state (Bt, Dm, N)."""
    batch, steps, dim, states = decay.shape
    shared = B.shape[2] == 1
    gated = gate.shape[1] > 0
    for b in range(batch):
        for s in range(steps):
            t = start + s
            for d in range(dim):
                g = 0 if shared else d
                ut = u[b, t, d]
                du = delta[b, t, d] * ut
                acc = 0.0
                for n in range(states):
                    x = decay[b, s, d, n] * state[b, d, n] + du * B[b, t, g, n]
                    state[b, d, n] = x
                    acc += x * C[b, t, g, n]
                out = acc + D[d] * ut
                if gated:
                    out *= gate[b, t, d]
                y[b, t, d] = out


def selective_scan_tokens(u, delta, A, B, C, D=None, gate=None, block: int = 2048):
    """Token-major scan: ``u``, ``delta`` (softplus and bias already applied), ``gate`` (the
    ``silu(z)`` factor or None) (B, L, D); ``B``, ``C`` (B, L, N) or (B, L, G, N) with G in
    {1, D}; ``A`` (D, N); ``D`` (D,) or None. Returns y (B, L, D) contiguous, ``u``'s dtype.
    ``block`` tokens share one ``exp`` call (memory O(B * D * N * block))."""
    batch, length, dim = u.shape
    dtype = u.dtype
    B = B.unsqueeze(2) if B.dim() == 3 else B
    C = C.unsqueeze(2) if C.dim() == 3 else C
    state = u.new_zeros(batch, dim, A.shape[1])
    y = u.new_empty(batch, length, dim)
    skip = torch.zeros(dim, dtype=dtype) if D is None else D.to(dtype)
    gate = u.new_empty(batch, 0, dim) if gate is None else gate
    arrays = [t.detach().numpy() for t in (delta, u, B, C, skip, gate)]
    for start in range(0, length, block):
        decay = torch.mul(delta[:, start : start + block, :, None], A).exp_()
        _scan_block(decay.numpy(), *arrays, start, state.numpy(), y.numpy())
    return y


def selective_scan_compiled(
    u, delta, A, B, C, D=None, z=None, delta_bias=None, delta_softplus=False, block: int = 2048
):
    """Same signature and results (to float rounding) as the sequential reference, channel-major
    (B, D, L); CPU tensors without gradients only."""
    out_dtype = u.dtype
    u, delta, A, B, C = (t.detach() for t in prepare(u, delta, A, B, C, delta_bias, delta_softplus))
    gate = None if z is None else F.silu(z.detach().to(u.dtype)).transpose(1, 2)
    y = selective_scan_tokens(
        u.transpose(1, 2),
        delta.transpose(1, 2),
        A,
        B.permute(0, 3, 1, 2),
        C.permute(0, 3, 1, 2),
        None if D is None else D.detach(),
        gate,
        block,
    )
    return y.transpose(1, 2).to(out_dtype)
