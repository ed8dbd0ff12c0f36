"""MambaMOS (ACM MM 2024) in plain PyTorch: moving-object segmentation that runs on any CPU.

Uses ``mamba_ssm``'s selective-scan kernel when it is installed and a GPU is present.

Modules: ``serialization`` (z-order/Hilbert codes), ``grid`` (voxel sampling), ``sparse``
(neighbour lookup, SubMConv3d), ``pooling``, ``selective_scan`` (chunked scan, reference,
dispatch), ``tcbe``, ``mssm``, ``block``, ``model`` (the U-Net and head), ``presets``
(``paper``, ``cpu``), ``data`` (window -> ``Point``), ``checkpoint`` (ours and official
``model_best.pth``), ``summary``. Importing the package itself does not import torch.
"""

from __future__ import annotations

__version__ = "0.1.0"
