"""A fused multiply-add inside numba kernels, for loops that must give a library's bits.

BLAS's ``dgemm`` and oneDNN's depthwise convolution accumulate with FMA instructions on CPUs
that have them; a compiled loop that repeats their sums exactly (``ops/transform.py``,
``ops/depthwise.py``) needs the same single rounding, which plain ``a * b + c`` does not give
(numba does not contract it without fastmath). ``mambamos.kernels.intrinsic``: a placeholder
where the kernels come compiled ahead of time.
"""

from __future__ import annotations

from mambamos.kernels import intrinsic


@intrinsic
def fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM's ``llvm.fma``), as BLAS's and oneDNN's FMA kernels
    compute it; float64 arguments give float64, float32 ones float32."""
    from numba import types  # only where numba's JIT compiles a kernel that calls it

    kind = types.float32 if all(t == types.float32 for t in (a, b, c)) else types.float64
    signature = kind(kind, kind, kind)

    def codegen(context, builder, sig, args):
        args = [context.cast(builder, value, ty, kind) for value, ty in zip(args, sig.args)]
        return builder.fma(*args)

    return signature, codegen
