"""The token-major depthwise convolution gives ``nn.Conv1d``'s outputs bit for bit."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from mambamos.ops.depthwise import depthwise_conv_tokens


@pytest.mark.parametrize(
    "shape",
    [(1, 4000, 16), (8, 600, 16), (8, 200, 32), (3, 7, 48), (2, 3, 96), (2, 2, 8), (2, 1, 8)],
)
@pytest.mark.parametrize("kernel", [5, 3])
def test_depthwise_tokens_equal_conv1d(shape, kernel):
    torch.manual_seed(sum(shape) + kernel)
    batch, length, dim = shape
    conv = nn.Conv1d(dim, dim, kernel, padding=(kernel - 1) // 2, groups=dim)
    x = torch.randn(batch, length, dim) * 3
    x[:, : length // 3] = 0.0  # padding-like rows
    with torch.inference_mode():
        reference = conv(x.transpose(1, 2)).transpose(1, 2)
        got = depthwise_conv_tokens(x, conv)
    assert got.shape == reference.shape and got.dtype == torch.float32
    assert torch.equal(got, reference)


def test_depthwise_tokens_strided_input_and_fallback():
    torch.manual_seed(0)
    conv = nn.Conv1d(16, 16, 5, padding=2, groups=16)
    wide = torch.randn(2, 300, 32)
    x = wide[:, :, :16]  # a column slice, as MSSM's x half of in_proj
    with torch.inference_mode():
        assert torch.equal(depthwise_conv_tokens(x, conv), conv(x.transpose(1, 2)).transpose(1, 2))
        for other in (nn.Conv1d(16, 16, 5, padding=2), nn.Conv1d(16, 16, 4, padding=1, groups=16)):
            # not depthwise, an even kernel: torch's own call
            assert torch.equal(
                depthwise_conv_tokens(x, other), other(x.transpose(1, 2)).transpose(1, 2)
            )
