"""The in-flight thrust-gain estimate (vehicle/hover_thrust.py)."""

import numpy as np
import pytest

from offboard_vtol.vehicle.hover_thrust import HoverThrustEstimator


def test_converges_and_tracks_a_step():
    """y = G u with 0.5 m/s^2 of noise at 250 Hz: from 1.0 to G = 0.87 within 3 s, then a step
    to 0.80 (a payload) followed within 10 s."""
    rng = np.random.default_rng(1)
    e = HoverThrustEstimator()
    dt, G = 0.004, 0.87
    for k in range(int(20 / dt)):
        if k == int(10 / dt):
            G = 0.80
        u = 9.81 / G * (1 + 0.05 * np.sin(k * dt))  # the hover command the law ends up sending
        e.update(u, G * u + rng.normal(scale=0.5), dt)
        if k == int(3 / dt):
            assert e.G == pytest.approx(0.87, abs=0.01)
    assert e.G == pytest.approx(0.80, abs=0.02) and e.updates > 4000  # its noise: sigma about 0.005


def test_gating_and_skips():
    e = HoverThrustEstimator()
    assert not e.update(10.0, 9.81 * 3, 0.004)  # a 20 m/s^2 outlier: gated out
    assert e.rejected == 1 and e.G == 1.0
    assert not e.update(10.0, 9.0, 0.004, v_z=3.0)  # climbing fast
    assert not e.update(0.5, 0.4, 0.004)  # (nearly) no thrust: nothing to learn
    assert not e.update(float("nan"), 9.8, 0.004) and not e.update(9.8, 9.8, 0.0)
    assert e.updates == 0
    for _ in range(10_000):
        e.update(10.0, 100.0, 0.004)  # whatever comes, G stays within its bounds
    assert e.bounds[0] <= e.G <= e.bounds[1]
