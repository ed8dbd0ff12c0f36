"""Training windows with no shortcut: what carries no motion information is randomized.

The official augmentations (``mambamos.training.augment``) move the whole merged cloud. A network trained
with them alone on a simulator learns what moving things *look like* there (shapes, places, clean
surfaces) and flags real facades, hedges and parked cars. These transforms act on the window scan
by scan, before merging, so that appearance stops predicting the label and only the temporal cue
(points of the current scan where older scans saw nothing, and the reverse) does:

- ``frozen``: every scan is the current scan (nothing can move): all labelled at rest;
- ``single``: the older scans are dropped: no temporal evidence, all labelled at rest;
- object freeze: a moving instance's older points are replaced by copies of its current points:
  the same shape, standing still, labelled at rest;
- motion injection: a random chunk of static structure (a piece of hedge, facade, a parked car)
  is moved between scans and labelled moving: any shape can move;
- porous regions: static points re-drawn along their rays in every scan (vegetation, glass);
- occluded regions: static structure that only the current scan, or only older scans, see;
- pose noise, rolling-shutter sweep distortion, intensity and sensor-height changes.

Window frame selection (keyframe strides, short windows at a sequence start) lives in
``mambamos.training.dataset``; this module works on a :class:`Window` already in the current frame.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from mambamos.labels import MOS_MOVABLE, MOS_MOVING
from mambamos.training import window_motion as motion
from mambamos.training.window import Window


@dataclass
class WindowAugmentConfig:
    """Probabilities (per window, unless named per object) and strengths of the transforms."""

    frozen: float = 0.08  # the current scan repeated F times
    frozen_noise: float = 0.5  # share of frozen windows whose copies get fresh range noise/dropout
    freeze_object: float = 0.25  # per moving instance: shown standing still instead
    inject_motion: float = 0.5  # a window gets 1-3 moved chunks of static structure
    inject_speed: tuple[float, float] = (0.4, 14.0)  # m/s; a third of the draws below 2 m/s
    porous: float = 0.5  # a window gets 2-8 regions of static points re-drawn per scan
    occlude: float = 0.4  # a window gets 1-4 static regions that only some of its scans see
    pose_noise: float = 0.5  # older scans get a few cm / a few tenths of a degree of pose error
    pose_sigma: tuple[float, float] = (0.03, 0.2)  # metres, degrees
    sweep_distortion: float = (
        0.3  # raw (not deskewed) sweeps: points shifted by the in-sweep motion
    )
    intensity: float = 0.3  # scaled, shuffled or zeroed
    height: float = 0.3  # the sensor mounted higher or lower (all z shifted)
    stride: float = 0.25  # keyframe windows: every s-th scan (s = 5 is 2 Hz at 10 Hz)
    strides: tuple[int, ...] = (2, 3, 5)
    single: float = 0.06  # the current scan alone: no temporal evidence, all at rest
    short: float = 0.06  # windows of 2..F-1 scans, as at a sequence start


def at_rest(classes: np.ndarray) -> np.ndarray:
    """Classes of a window without temporal evidence: moving becomes movable at rest."""
    return np.where(classes == MOS_MOVING, MOS_MOVABLE, classes)


def frozen_window(window: Window, rng: np.random.Generator, noisy: bool) -> Window:
    """Every scan a copy of the current one, all at rest (copies re-noised when ``noisy``)."""
    current = window.scan(0)
    origin = window.origins[0]

    def copy(i: int, _arrays):
        xyz, inten, classes, semantic, instance = current
        if noisy and i > 0:
            keep = rng.random(len(xyz)) >= rng.uniform(0.0, 0.1)
            rays = xyz[keep] - origin
            ranges = np.linalg.norm(rays, axis=1, keepdims=True)
            noise = rng.normal(0.0, rng.uniform(0.005, 0.03), (len(rays), 1))
            xyz = (origin + rays * (1.0 + noise / np.maximum(ranges, 1e-6))).astype(np.float32)
            inten, classes, semantic, instance = (
                inten[keep],
                classes[keep],
                semantic[keep],
                instance[keep],
            )
        return xyz, inten, at_rest(classes), semantic, instance

    frozen = window.map(copy)
    return replace(frozen, origins=np.repeat(window.origins[:1], len(window), axis=0))


def freeze_objects(window: Window, rng: np.random.Generator, probability: float) -> Window:
    """Moving instances (each with ``probability``) shown standing where the current scan sees them."""
    current_moving = window.classes[0] == MOS_MOVING
    instances = [k for k in np.unique(window.instance[0][current_moving]) if k != 0]
    chosen = [k for k in instances if rng.random() < probability]
    if not chosen:
        return window
    in_current = np.isin(window.instance[0], chosen) & current_moving
    template = tuple(a[in_current] for a in window.scan(0))

    def replace_scan(i: int, arrays):
        chosen_here = np.isin(arrays[4], chosen) & (arrays[2] == MOS_MOVING)
        if i == 0:
            out = list(arrays)
            out[2] = np.where(chosen_here, MOS_MOVABLE, arrays[2])
            return tuple(out)
        keep = ~chosen_here
        sampled = rng.random(len(template[0])) < rng.uniform(
            0.6, 1.0
        )  # another scan samples it differently
        jitter = rng.normal(0.0, 0.01, (int(sampled.sum()), 3)).astype(np.float32)
        copies = [t[sampled] for t in template]
        copies[0] = copies[0] + jitter
        copies[2] = np.full(len(copies[2]), MOS_MOVABLE)
        return tuple(np.concatenate([a[keep], c]) for a, c in zip(arrays, copies))

    return window.map(replace_scan)


def augment_window(window: Window, rng: np.random.Generator, config: WindowAugmentConfig) -> Window:
    """All transforms, each drawn with its probability; returns a new window."""

    if len(window) > 1 and rng.random() < config.frozen:
        window = frozen_window(window, rng, noisy=rng.random() < config.frozen_noise)
    elif len(window) > 1:
        window = freeze_objects(window, rng, config.freeze_object)
        if rng.random() < config.inject_motion:
            window = motion.inject_motion(window, rng, config.inject_speed)
    if rng.random() < config.occlude:
        window = motion.occlude_regions(window, rng)
    if rng.random() < config.porous:
        window = motion.porous_regions(window, rng)
    if rng.random() < config.pose_noise:
        window = motion.pose_noise(window, rng, config.pose_sigma)
    if rng.random() < config.sweep_distortion:
        window = motion.sweep_distortion(window, rng)
    if rng.random() < config.intensity:
        window = motion.intensity_change(window, rng)
    if rng.random() < config.height:
        window = motion.height_change(window, rng)
    return window


def window_offsets(
    rng: np.random.Generator, num_scans: int, config: WindowAugmentConfig
) -> list[int]:
    """How far back each scan of a training window lies (0 first): consecutive, strided or short."""
    stride = int(rng.choice(config.strides)) if rng.random() < config.stride else 1
    draw = rng.random()
    if draw < config.single or num_scans == 1:
        count = 1
    elif draw < config.single + config.short and num_scans > 2:
        count = int(rng.integers(2, num_scans))
    else:
        count = num_scans
    return [i * stride for i in range(count)]
