"""A layer table of a MambaMOS model: stage, module, width and parameter count."""

from __future__ import annotations

from torch import nn

from mambamos.model import MambaMOS


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


def layer_rows(model: MambaMOS) -> list[tuple[str, str, int]]:
    """(name, description, parameters) for the embedding, every pooling/unpooling, block and head."""
    backbone = model.backbone
    rows = [("backbone.embedding", "TCBE", count_parameters(backbone.embedding))]
    for part in ("enc", "dec"):
        for stage_name, stage in getattr(backbone, part).named_children():
            for name, module in stage.named_children():
                if name == "down":
                    text = (
                        f"SerializedPooling {module.proj.in_features}->{module.proj.out_features}"
                    )
                elif name == "up":
                    text = f"SerializedUnpooling {module.proj[0].in_features}+{module.proj_skip[0].in_features}->{module.proj[0].out_features}"
                else:
                    mamba = module.attn.mamba
                    text = f"Block C={mamba.norm.normalized_shape[0]} d_inner={mamba.d_inner} N={mamba.d_state}"
                rows.append(
                    (f"backbone.{part}.{stage_name}.{name}", text, count_parameters(module))
                )
    head = model.seg_head
    rows.append(
        ("seg_head", f"Linear {head.in_features}->{head.out_features}", count_parameters(head))
    )
    return rows


def summary_text(model: MambaMOS, title: str = "") -> str:
    rows = layer_rows(model)
    width = max(len(r[0]) for r in rows)
    desc = max(len(r[1]) for r in rows)
    lines = [title] if title else []
    lines.append(f"{'layer':<{width}}  {'module':<{desc}}  {'parameters':>12}")
    lines.append("-" * (width + desc + 16))
    lines += [f"{n:<{width}}  {d:<{desc}}  {p:>12,}" for n, d, p in rows]
    lines.append("-" * (width + desc + 16))
    total = count_parameters(model)
    lines.append(f"{'total':<{width}}  {'':<{desc}}  {total:>12,}")
    lines.append(f"parameters: {total:,}")
    return "\n".join(lines)
