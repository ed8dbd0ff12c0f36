"""Window context: which scans of its window a sample holds, added to every point's embedding.

TCBE sees a point's scan index and its neighbours along the z-order; the MSSM blocks see
neighbourhoods along the serializations. None of them is told whether the window holds any
older scan at all. Without that, a lone scan (the first window of a sequence, or a window whose
older scans were dropped) looks voxel by voxel like the leading edge of a mover: every voxel has
tn = 0 and no older neighbour, and the shipped weights flagged 25-38 % of such scans (issue 10).
``WindowContext`` adds to every point a learned vector of its sample's scan presence (slot i is
1 when the sample holds a voxel of scan i). The weight starts at zero, so the embedding adds
exact zeros until it is trained: weights trained without it give bit-identical outputs.
"""

from __future__ import annotations

import torch
from torch import nn


def scan_presence(tn: torch.Tensor, batch: torch.Tensor, num_scans: int) -> torch.Tensor:
    """(B, F) float: 1 where sample b holds a voxel of scan i. Scan indices beyond F - 1 count
    as the oldest slot (windows longer than the model's are accepted at inference)."""
    samples = int(batch.max()) + 1 if batch.numel() else 0
    presence = torch.zeros(samples, num_scans, dtype=torch.float32, device=tn.device)
    presence[batch, tn.clamp(0, num_scans - 1)] = 1.0
    return presence


class WindowContext(nn.Module):
    """``weight`` (C, F): presence of the F scans -> a C-channel offset for every point; with
    ``absence``, the scans missing from the window instead (a full window gets exact zeros)."""

    def __init__(self, num_scans: int, channels: int, absence: bool = False):
        super().__init__()
        self.num_scans = num_scans
        self.absence = absence
        # Zero-initialised: checkpoints that lack it load with it and predict exactly as before.
        self.weight = nn.Parameter(torch.zeros(channels, num_scans))

    def forward(self, tn: torch.Tensor, batch: torch.Tensor) -> torch.Tensor:
        presence = scan_presence(tn, batch, self.num_scans).to(self.weight.dtype)
        slots = 1.0 - presence if self.absence else presence
        return (slots @ self.weight.T).index_select(0, batch)
