"""MambaMOS (ACM MM 2024) in plain PyTorch: moving-object segmentation that runs on any CPU.

Uses ``mamba_ssm``'s selective-scan kernel when it is installed and a GPU is present.

Layout: ``ops/`` (serialization, grid sampling, sparse conv, pooling, token packing, the
selective scan), ``blocks/`` (TCBE, MSSM, the U-Net block), ``model`` (the U-Net and head),
``point`` (the ``Point`` batch), ``presets`` (``paper``, ``cpu``), ``data`` (window -> ``Point``),
``checkpoint`` (ours and official ``model_best.pth``), ``weights/`` (shipped weights),
``training/`` and ``inference/``. Importing the package itself does not import torch.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__", "load_model", "predict_window", "predict_sequence", "preset"]

# name -> module, imported on first access (PEP 562) so ``import mambamos`` stays torch-free
_LAZY = {
    "load_model": "mambamos.checkpoint",
    "predict_window": "mambamos.inference.predict",
    "predict_sequence": "mambamos.frontend",
    "preset": "mambamos.presets",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'mambamos' has no attribute {name!r}")
