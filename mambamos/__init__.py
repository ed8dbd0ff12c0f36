"""MambaMOS (ACM MM 2024) in plain PyTorch: moving-object segmentation that runs on any CPU.

Uses ``mamba_ssm``'s selective-scan kernel when it is installed and a GPU is present.
"""

from __future__ import annotations

__version__ = "0.1.0"
