"""kiss-icp's ``register_frame`` step by step, each result checked and mended where it can be.

The same steps as kiss-icp (voxelize, align from the constant-velocity prediction, update the
adaptive threshold, the local map and the motion), with four checks between them: the result's
fit to the previous scan, and a new registration from seeds where that fit says the prediction
failed (``staticmap.poses.seeds``); whether ICP converged (``staticmap.poses.convergence``); a
point-to-plane refinement while a drive starts slowly (``staticmap.poses.start``); and the
scan's fit to the map so far (``staticmap.poses.fit_quality``).
"""

from __future__ import annotations

import numpy as np

from staticmap.poses.convergence import ConvergenceCheck
from staticmap.poses.fit_quality import FitMeter, ScanQuality
from staticmap.poses.odometry_config import OdometryConfig
from staticmap.poses.seeds import (
    SCREEN_ITERATIONS,
    SCREEN_KEEP,
    SEED_MARGIN,
    FitScorer,
    seed_guesses,
)
from staticmap.poses.start import SlowStart


def step_length(previous: np.ndarray, pose: np.ndarray) -> float:
    """Metres between two poses."""
    return float(np.linalg.norm((np.linalg.inv(previous) @ pose)[:3, 3]))


class CheckedRegistration:
    """Registers deskewed, range-masked points into a ``KissICP``'s map (its state is shared)."""

    def __init__(self, kiss, config: OdometryConfig):
        voxel = float(config.voxel_size)
        self.kiss = kiss
        self.scorer = FitScorer(radius=0.5 * voxel)
        self.fits: list[float] = []
        self.convergence = ConvergenceCheck(
            kiss.config.registration.convergence_criterion, config.max_num_threads
        )
        self.meter = FitMeter(voxel, config.quality_scans)
        from kiss_icp.registration import Registration

        self._screen = Registration(
            max_num_iterations=SCREEN_ITERATIONS,
            convergence_criterion=kiss.config.registration.convergence_criterion,
            max_num_threads=config.max_num_threads,
        )
        self.quality = ScanQuality()  # the last registered scan's
        self.start = SlowStart(config.start_refine, config.slow_step, config.start_distance, voxel)

    def register(self, points: np.ndarray) -> tuple[np.ndarray, float, bool, bool]:
        """Identical to kiss-icp's ``register_frame`` but for the checks above. Returns the
        pose, its fit to the previous scan, whether it came from a seed and whether ICP
        converged."""
        kiss = self.kiss
        source, frame_downsample = kiss.voxelize(points)
        sigma = kiss.adaptive_threshold.get_threshold()
        prediction = kiss.last_pose @ kiss.last_delta
        pose = self._align(source, prediction, sigma)
        fit = self.scorer.fit(source, pose)
        reseeded = False
        if self.scorer.ready and self._needs_seeds(fit):
            for start in self._screened(source, seed_guesses(kiss.last_pose, prediction), sigma):
                candidate = self._align(source, start, sigma)
                candidate_fit = self.scorer.fit(source, candidate)
                if candidate_fit > fit + SEED_MARGIN:
                    pose, fit, reseeded = candidate, candidate_fit, True
        converged = True
        if not kiss.local_map.empty():
            converged = self.convergence.converged(source, kiss.local_map, pose, sigma)
            if self.start.wants(step_length(kiss.last_pose, pose)):
                pose = self.start.refine(source, pose, kiss.local_map.point_cloud())
                fit = self.scorer.fit(source, pose)
            self.start.advance(step_length(kiss.last_pose, pose))
        kiss.adaptive_threshold.update_model_deviation(np.linalg.inv(prediction) @ pose)
        kiss.local_map.update(frame_downsample, pose)
        kiss.last_delta = np.linalg.inv(kiss.last_pose) @ pose
        kiss.last_pose = pose
        self.scorer.remember(frame_downsample, pose)
        self.quality = self.meter.measure(source, pose)
        self.meter.remember(frame_downsample, pose)
        if np.isfinite(fit):
            self.fits.append(fit)
        return pose.copy(), fit, reseeded, converged

    def _align(
        self, source: np.ndarray, guess: np.ndarray, sigma: float, registration=None
    ) -> np.ndarray:
        """kiss-icp's alignment from ``guess`` (with ``registration``'s iterations: kiss-icp's
        own by default)."""
        registration = self.kiss.registration if registration is None else registration
        return registration.align_points_to_map(
            points=source,
            voxel_map=self.kiss.local_map,
            initial_guess=guess,
            max_correspondance_distance=3 * sigma,
            kernel=sigma,
        )

    def _screened(self, source: np.ndarray, guesses: list[np.ndarray], sigma: float):
        """The ``SCREEN_KEEP`` best of ``guesses`` after ``SCREEN_ITERATIONS`` ICP iterations
        each, by their fit: only those are registered to convergence (a seed far off runs
        kiss-icp's iterations to their limit, 0.15 s each on a 64-beam scan, 33 seeds)."""
        shortened = []
        for guess in guesses:
            short = self._align(source, guess, sigma, self._screen)
            shortened.append((self.scorer.fit(source, short), len(shortened), short))
        shortened.sort(key=lambda item: (-item[0], item[1]))  # ties: the guesses' order
        return [start for _, _, start in shortened[:SCREEN_KEEP]]

    def _needs_seeds(self, fit: float) -> bool:
        """The first step (no velocity to predict with), or a fit under half the usual one."""
        if len(self.fits) == 0:
            return True
        usual = float(np.median(self.fits[-20:]))
        return fit < 0.5 * usual
