"""MSSM's depthwise 1-D convolutions at CPU inference, token-major, with oneDNN's bits.

MSSM pads its tokens to (B, L, D) and convolved ``x.transpose(1, 2)`` with ``nn.Conv1d(D, D, K,
padding=(K - 1) // 2, groups=D)``: torch copies the transposed view for oneDNN first and the
result is (B, D, L), which MSSM transposed back for everything after it. On a KITTI-360
window's finest level (40k tokens, 16 channels) that call cost 8-9 ms against 1 ms for a
contiguous input, and the batch of 8 single-scan rows was slower still. This loop reads the
(B, L, D) tokens as they are and writes (B, L, D).

The sums are oneDNN's bit for bit: each output starts at the bias and adds the taps in kernel
order with fused multiply-adds, skipping the taps in the zero padding
(``tests/test_mambamos_depthwise.py`` checks it against ``nn.Conv1d`` for lengths 2 to 5000).
A sequence of one token keeps torch's call: torch rounds that one differently.
"""

from __future__ import annotations

import numpy as np
import torch

from mambamos.kernels import kernel
from mambamos.ops.fma import fma


@kernel
def _depthwise_tokens(x, weight, bias, padding, out):
    """out[b, t, d] = bias[d] + sum_k weight[k, d] * x[b, t + k - padding, d] (fma, in k order)."""
    batch, length, dim = x.shape
    taps = weight.shape[0]
    for b in range(batch):
        for t in range(length):
            for d in range(dim):
                out[b, t, d] = bias[d]
            for k in range(taps):
                s = t + k - padding
                if 0 <= s < length:
                    for d in range(dim):
                        out[b, t, d] = fma(weight[k, d], x[b, s, d], out[b, t, d])


def depthwise_conv_tokens(x: torch.Tensor, conv: torch.nn.Conv1d) -> torch.Tensor:
    """``conv(x.transpose(1, 2)).transpose(1, 2)`` for token-major (B, L, D) float32 CPU ``x``
    and a depthwise ``conv`` (groups = channels, stride 1, an odd kernel with the zero padding
    that keeps the length, a bias); (B, L, D). Any other case takes ``conv`` itself."""
    dim = x.shape[2]
    if (
        conv.groups != dim
        or conv.in_channels != dim
        or conv.out_channels != dim
        or conv.bias is None
        or conv.stride != (1,)
        or conv.dilation != (1,)
        or conv.padding_mode != "zeros"
        or conv.padding != ((conv.kernel_size[0] - 1) // 2,)
        or conv.kernel_size[0] % 2 == 0
        or x.shape[1] < 2
        or x.dtype != torch.float32
        or x.device.type != "cpu"
    ):
        return conv(x.transpose(1, 2)).transpose(1, 2)
    weight = conv.weight.detach()[:, 0, :].t().contiguous().numpy()  # (K, D): a tap's row
    out = np.empty(tuple(x.shape), dtype=np.float32)
    _depthwise_tokens(
        x.detach().numpy(), weight, conv.bias.detach().numpy(), int(conv.padding[0]), out
    )
    return torch.from_numpy(out)
