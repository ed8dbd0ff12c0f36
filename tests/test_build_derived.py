"""Settings derived from the drive: beam spacing, travel between scans (build.derived)."""

import numpy as np
import pytest

from staticmap.integrator import IntegratorConfig
from staticmap.pipeline.derived import (
    DerivedConfig,
    beam_spacing,
    derived_integrator,
    drive_facts,
    given_fields,
)


@pytest.mark.parametrize("beams, spacing", [(16, 2.0), (32, 1.33)])
def test_beam_spacing_of_simulated_sensors(simulated_scans, beams, spacing):
    scan = simulated_scans(2, beams, 512)[0]
    assert beam_spacing(scan.points) == pytest.approx(spacing, abs=0.05)


def test_too_few_points_have_no_spacing():
    assert beam_spacing(np.random.default_rng(0).normal(size=(50, 3)) * 10) is None


def test_the_guard_window_follows_the_travel_between_scans(simulated_scans):
    scans = simulated_scans(2, 32, 512)
    poses = np.repeat(np.eye(4)[None], 5, axis=0)
    poses[:, 0, 3] = np.arange(5) * 2.8  # 2.8 m a scan: nuScenes' keyframes
    facts = drive_facts(scans, poses[: len(scans)], 2)
    assert facts["travel_per_scan_m"] == pytest.approx(2.8)
    low_rate = derived_integrator(
        IntegratorConfig(),
        {"travel_per_scan_m": 2.8, "scan_period_s": 0.5, "beam_spacing_deg": 1.33},
        DerivedConfig(range_share=0.5),
        set(),
    )
    assert low_rate.guard.min_hit_scans == 3 and low_rate.guard.min_span == 0.4
    assert low_rate.ground.range_growth == pytest.approx(0.5 * np.radians(1.33), abs=1e-5)
    fast = derived_integrator(
        IntegratorConfig(), {"travel_per_scan_m": 1.0, "scan_period_s": 0.1}, DerivedConfig(), set()
    )
    assert fast.guard == IntegratorConfig().guard  # 10 Hz at 10 m/s: the defaults
    # the near guard within 1.5 scans' travel: 4.2 m at 2 Hz, inside the crop at 10 Hz
    assert low_rate.mos_min_range == pytest.approx(4.2)
    assert fast.mos_min_range == pytest.approx(1.5)
    inside = derived_integrator(
        IntegratorConfig(),
        {"travel_per_scan_m": 1.0, "scan_period_s": 0.1, "nearest_return_m": 2.5},
        DerivedConfig(),
        set(),
    )
    assert inside.mos_min_range == 0.0  # nothing that near (the crop): no near guard
    assert facts["nearest_return_m"] == pytest.approx(
        min(np.linalg.norm(s.points, axis=1).min() for s in scans), abs=1e-3
    )


def test_settings_the_user_gave_are_kept():
    config = IntegratorConfig.model_validate({"guard": {"min_hit_scans": 4}})
    given = given_fields(config)
    assert "guard.min_hit_scans" in given
    kept = derived_integrator(
        config, {"travel_per_scan_m": 3.0, "scan_period_s": 0.5}, DerivedConfig(), given
    )
    assert kept.guard.min_hit_scans == 4
    near = IntegratorConfig(mos_min_range=0.0)
    assert (
        derived_integrator(
            near, {"travel_per_scan_m": 3.0}, DerivedConfig(), given_fields(near)
        ).mos_min_range
        == 0.0
    )  # off, as the user said
    off = derived_integrator(
        IntegratorConfig(), {"travel_per_scan_m": 3.0}, DerivedConfig(enabled=False), set()
    )
    assert off == IntegratorConfig()


def test_scans_that_agree_on_the_ground_turn_its_protection_off():
    facts = {"ground_spread_m": 0.005}
    off = derived_integrator(IntegratorConfig(), facts, DerivedConfig(), set())
    assert off.ground.margin == 0.0 and off.ground.band == 0.0
    rough = derived_integrator(
        IntegratorConfig(), {"ground_spread_m": 0.03}, DerivedConfig(), set()
    )
    assert rough.ground == IntegratorConfig().ground


def test_the_ground_spread_takes_the_slope_out():
    """Two scans that sample a sloping ground at different places agree on it (terrain is not
    disagreement); a scan 2 cm higher does not."""
    from staticmap.pipeline.derived import _cell_moments, _height_difference

    rng = np.random.default_rng(0)

    def hill(points: np.ndarray, lift: float = 0.0) -> np.ndarray:
        return np.c_[points, 0.2 * points[:, 0] + 0.1 * points[:, 1] + lift]

    # the two scans' beams fall at different places of each 0.5 m cell, more of one scan's
    # on the left: the plain cell means differ by centimetres of slope
    first = rng.uniform(0, 4, (4000, 2))
    second = rng.uniform(0, 4, (4000, 2))
    first[:, 0] = np.floor(first[:, 0] * 2) / 2 + rng.beta(1, 3, 4000) * 0.5
    a, b = _cell_moments(hill(first)), _cell_moments(hill(second))
    cells = sorted(a.keys() & b.keys())
    plain = [a[c][3] / a[c][0] - b[c][3] / b[c][0] for c in cells]
    assert np.median(np.abs(plain)) > 0.01
    same = [_height_difference(a[c], b[c]) for c in cells]
    assert np.abs(same).max() < 1e-9
    lifted = _cell_moments(hill(second, lift=0.02))
    moved = [_height_difference(a[c], lifted[c]) for c in cells]
    assert abs(np.median(moved) + 0.02) < 0.005  # the offset is seen (partly: see the doc)
