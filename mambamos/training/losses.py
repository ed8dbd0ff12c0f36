"""Cross-entropy plus Lovasz-softmax (the official MambaMOS loss, both weighted 1, ignore 0)."""

from __future__ import annotations

import torch
import torch.nn.functional as F

IGNORE = 0


def lovasz_gradient(ground_truth_sorted: torch.Tensor) -> torch.Tensor:
    """Gradient of the Lovasz extension of the Jaccard loss for errors sorted descending."""
    total = ground_truth_sorted.sum()
    intersection = total - ground_truth_sorted.cumsum(0)
    union = total + (1.0 - ground_truth_sorted).cumsum(0)
    jaccard = 1.0 - intersection / union
    if len(jaccard) > 1:
        jaccard[1:] = jaccard[1:] - jaccard[:-1]
    return jaccard


def lovasz_softmax(
    logits: torch.Tensor, target: torch.Tensor, ignore: int = IGNORE
) -> torch.Tensor:
    """Multi-class Lovasz-softmax over the classes present in ``target`` (points with label
    ``ignore`` are left out), averaged over those classes; 0 when nothing is labelled."""
    keep = target != ignore
    probs = torch.softmax(logits[keep].float(), dim=1)
    labels = target[keep]
    losses = []
    for c in torch.unique(labels).tolist():
        foreground = (labels == c).float()
        errors = (foreground - probs[:, c]).abs()
        errors_sorted, order = torch.sort(errors, descending=True)
        losses.append(torch.dot(errors_sorted, lovasz_gradient(foreground[order])))
    if not losses:
        return logits.sum() * 0.0
    return torch.stack(losses).mean()


def mos_loss(
    logits: torch.Tensor, target: torch.Tensor, ignore: int = IGNORE
) -> dict[str, torch.Tensor]:
    """``{"loss", "ce", "lovasz"}`` with loss = ce + lovasz."""
    if bool((target != ignore).any()):
        ce = F.cross_entropy(logits.float(), target, ignore_index=ignore)
    else:
        ce = logits.sum() * 0.0
    lovasz = lovasz_softmax(logits, target, ignore)
    return {"loss": ce + lovasz, "ce": ce, "lovasz": lovasz}
