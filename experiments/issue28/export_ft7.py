"""Export a fine-tune's weights (no optimizer) with their provenance.

python experiments/issue28/export_ft7.py RUN/last.pt weights/ft7.pt [RECIPE (default ft7)]
"""

import sys
from pathlib import Path

import torch

from mambamos.checkpoint import load_model, save_checkpoint

src, dst = Path(sys.argv[1]), Path(sys.argv[2])
recipe = sys.argv[3] if len(sys.argv) > 3 else "ft7"
raw = torch.load(src, weights_only=False, map_location="cpu")
save_checkpoint(
    load_model(src),
    dst,
    extra={
        "training": {
            "init": "v4 (the default weights)",
            "recipe": f"examples/train_composite.py --recipe {recipe} (docs/model_card.md)",
            "step": int(raw["step"]),
            "settings": raw.get("settings"),
        }
    },
)
print("exported step", raw["step"], "to", dst)
