"""The network's operations on serialized point sets: ``serialization`` (z-order / Hilbert codes),
``grid`` (voxel sampling), ``sparse`` (neighbour lookup, SubMConv3d), ``pooling`` (serialized
pooling / unpooling), ``packing`` (token packing for the scans) and ``selective_scan`` (the Mamba
S6 scan: chunked, reference and the ``mamba_ssm`` dispatch)."""
