"""Whether an operation needs its backward: the inference paths (in place, compiled) apply
only where it does not."""

from __future__ import annotations

import torch


def needs_grad(*tensors: torch.Tensor | None) -> bool:
    """Autograd is on and one of ``tensors`` (``None`` skipped) requires a gradient."""
    return torch.is_grad_enabled() and any(t is not None and t.requires_grad for t in tensors)
