"""The build: sequence -> poses -> labeler -> voxel-map integrator -> outputs.

``build.build_static_map`` runs it; ``config.BuildConfig`` is its settings file;
``inputs`` resolves the frames and the pose source; ``outputs`` and ``report`` write its files.
"""
