"""The submanifold 3x3x3 convolution at inference on the CPU, in one compiled loop.

The torch form (``sparse.SubMConv3d``) runs, per kernel offset, a gather of the input rows, a
matmul and an ``index_add``: 26 rounds over (pairs, C) temporaries per convolution. Here each
output voxel walks its row of the (N, 27) neighbour table and accumulates
``feat[neighbour] @ weight[k]`` in a local (out,) vector (the loop over output channels is
contiguous, so LLVM vectorises it), with no temporaries: about 2x faster than the torch form
on a KITTI-360 window's finest level (70k voxels, 12 neighbours each). (Gathering blocks of
rows into a dense (rows, 27 C) matrix for one BLAS call was 15x slower through numba.) The sum runs over the offsets in
kernel order per voxel, not offset by offset over all voxels: it agrees with the torch form to
float rounding. Compiled with numba (``cache=True``: once per install).
"""

from __future__ import annotations

import numpy as np
import torch
from numba import njit


# Reassociation and FMA let LLVM vectorise the channel loops; NaN and inf keep their meaning.
@njit(cache=True, nogil=True, fastmath={"reassoc", "contract", "nsz"})
def _conv(feat, table, weight, bias, out):
    """feat (N, C); table (N, 27) neighbour rows, -1 where none; weight (27, C, O); bias (O,);
    out (N, O)."""
    voxels, offsets = table.shape
    channels, outputs = weight.shape[1], weight.shape[2]
    acc = np.empty(outputs, dtype=out.dtype)
    for i in range(voxels):
        for o in range(outputs):
            acc[o] = bias[o]
        for k in range(offsets):
            j = table[i, k]
            if j < 0:
                continue
            for c in range(channels):
                f = feat[j, c]
                for o in range(outputs):
                    acc[o] += f * weight[k, c, o]
        for o in range(outputs):
            out[i, o] = acc[o]


def submconv_compiled(feat: torch.Tensor, table: torch.Tensor, weight: torch.Tensor,
                      bias: torch.Tensor | None) -> torch.Tensor:
    """``SubMConv3d``'s output for CPU tensors without gradients: ``weight`` (out, 3, 3, 3, in)
    as the module stores it, ``table`` (N, 27) int64 from ``sparse.neighbour_table``."""
    outputs, channels = weight.shape[0], weight.shape[-1]
    kernels = weight.detach().reshape(outputs, 27, channels).permute(1, 2, 0).contiguous()  # (27, in, out)
    feat = feat.detach().contiguous()
    bias = torch.zeros(outputs, dtype=feat.dtype) if bias is None else bias.detach().to(feat.dtype)
    out = feat.new_empty(feat.shape[0], outputs)
    _conv(feat.numpy(), table.numpy(), kernels.to(feat.dtype).numpy(), bias.contiguous().numpy(), out.numpy())
    return out

