"""The poses stage: KISS-ICP odometry, loop closures, the GTSAM pose graph and trajectory tools.

``pipeline.estimate_poses`` runs the chain (``odometry`` -> ``loops`` -> ``graph``);
``output.write_outputs`` writes its files; ``trajectory`` scores a trajectory against another.
"""
