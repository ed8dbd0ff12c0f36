"""Did kiss-icp's registration converge? One more ICP iteration from its result says.

kiss-icp iterates until a step is under its convergence criterion or gives up after
``max_num_iterations`` and returns the last pose either way, with no word of which. Here one
more iteration (same map, threshold and kernel) is run from the returned pose: a pose ICP
settled at barely moves; one it left on the way moves by more than ``CONVERGED_FACTOR``
times kiss-icp's criterion (a 6-vector norm: metres and radians).
"""

from __future__ import annotations

import numpy as np

CONVERGED_FACTOR = 10.0


class ConvergenceCheck:
    """One-iteration kiss-icp registration, to test a result for convergence."""

    def __init__(self, criterion: float, max_num_threads: int = 0):
        from kiss_icp.registration import Registration

        self.criterion = criterion
        self._one_step = Registration(
            max_num_iterations=1, convergence_criterion=0.0, max_num_threads=max_num_threads
        )

    def step(self, source: np.ndarray, local_map, pose: np.ndarray, sigma: float) -> float:
        """Norm of the step one more iteration takes from ``pose`` (translation + rotation)."""
        moved = self._one_step.align_points_to_map(
            points=source,
            voxel_map=local_map,
            initial_guess=pose,
            max_correspondance_distance=3 * sigma,
            kernel=sigma,
        )
        delta = np.linalg.inv(pose) @ moved
        angle = np.arccos(np.clip((np.trace(delta[:3, :3]) - 1.0) / 2.0, -1.0, 1.0))
        return float(np.hypot(np.linalg.norm(delta[:3, 3]), angle))

    def converged(self, source: np.ndarray, local_map, pose: np.ndarray, sigma: float) -> bool:
        return self.step(source, local_map, pose, sigma) < CONVERGED_FACTOR * self.criterion
