"""The model card stub written beside adapted weights (Markdown, from the adaptation summary)."""

from __future__ import annotations

import json


def _check_row(name: str, check: dict | None) -> str:
    if not check:
        return f"| {name} | - | - | - |"
    return f"| {name} | {check['score']:.2f} | {check['moving_iou']:.2f} | {check['flagged']:.2f} |"


def card_text(weights_name: str, summary: dict) -> str:
    """A short card: where the weights come from, how they were made, whether they were kept."""
    counts = summary["pseudo_labels"]
    verdict = (
        "adapted weights (the held-out check passed)"
        if summary["adopted"]
        else f"the starting weights `{summary['init']}`, unchanged"
    )
    lines = [
        f"# Model card: `{weights_name}` (self-adapted MambaMOS weights)",
        "",
        f"- Holds: **{verdict}**. Why: {summary['reason']}.",
        f"- Source sequence: `{summary['source_sequence']}` ({summary['scans']} scans), no labels used.",
        (
            f"- Started from: `{summary['init']}`; {summary['steps']} fine-tune steps at lr "
            f"{summary['lr']:g} in {summary.get('fine_tune_seconds', 0)} s; "
            f"{summary['seconds']} s in all (pseudo-labels {summary['pseudo_label_seconds']} s) "
            f"on {summary['machine'] or 'this machine'}."
        ),
        (
            f"- Pseudo-labels (points): moving {counts['moving']:,}, static {counts['static']:,}, "
            f"ignored {counts['ignored']:,}; training part: moving "
            f"{summary['pseudo_labels_training']['moving']:,} of {summary['training_frames']} frames."
        ),
        "",
        f"Held-out check on frames {summary['held_out_frames']} (pseudo-labels, not ground truth):",
        "",
        "| weights | mean IoU moving/static (%) | moving IoU (%) | flagged (%) |",
        "|---|---|---|---|",
        _check_row("starting", summary.get("check_before")),
        _check_row("adapted", summary.get("check_after")),
        "",
        "Load with `--weights` (mambamos eval/predict, staticmap build). Everything measured:",
        "",
        "```json",
        json.dumps(summary, indent=2, default=float),
        "```",
        "",
    ]
    return "\n".join(lines)
