"""The measured acceleration from HIGHRES_IMU (link/imu.py): frames, rejection, and the lag
of its filter measured against a plain low-pass of the same time constant."""

import math

import numpy as np
import pytest

from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink
from offboard_vtol.link.imu import MeasuredAcceleration
from tests.conftest import attitude_grid

G = 9.81


def _imu(t_us, f_frd, fields=0x1FFF):
    return mavlink.MAVLink_highres_imu_message(t_us, *f_frd, 0, 0, 0, 0, 0, 0, 1013.0, 0, 0, 20.0, fields, 0)


@pytest.mark.parametrize("R", attitude_grid(16, seed=5))
def test_specific_force_to_world_acceleration_round_trip(R):
    rng = np.random.default_rng(int(abs(R[0, 0]) * 1e6))
    a = rng.normal(scale=3.0, size=3)
    f_frd = frames.frd_from_flu(R.T @ (a + [0.0, 0.0, G]))  # what an accelerometer reads
    m = MeasuredAcceleration(1.0, G, tau_s=0.0)
    assert m.on_imu(_imu(1000, f_frd))
    np.testing.assert_allclose(m.measured(R), a, atol=1e-12)
    # tau = 0: the estimate is the measurement, whatever the model says
    np.testing.assert_allclose(m.estimate(1000, R, [0.3, -2.0, 7.0], [0.1, 0.2, 0.3]), a, atol=1e-12)


def test_hover_reads_zero_acceleration():
    m = MeasuredAcceleration(1.0, G, tau_s=0.0)
    m.on_imu(_imu(10, [0.0, 0.0, -G]))  # FRD z down: the specific force at rest points up
    np.testing.assert_allclose(m.estimate(10, np.eye(3), [0, 0, G], np.zeros(3)), 0.0, atol=1e-12)


def test_rejected_and_stale_samples():
    m = MeasuredAcceleration(1.0, G, max_age_s=0.05)
    assert m.estimate(0, np.eye(3), [0, 0, G], np.zeros(3)) is None  # none yet
    assert not m.on_imu(_imu(100, [math.nan, 0.0, -G])) and m.rejected == 1
    assert not m.on_imu(_imu(100, [0.0, 0.0, -G], fields=0x38)) and m.rejected == 2  # gyro bits only
    assert m.on_imu(_imu(200, [0.0, 0.0, -G]))
    assert not m.on_imu(_imu(150, [1.0, 0.0, -G]))  # reordered: ignored, not counted as bad
    assert m.samples == 1 and m.rejected == 2
    assert m.estimate(200 + 50_000, np.eye(3), [0, 0, G], np.zeros(3)) is not None
    assert m.estimate(200 + 50_001, np.eye(3), [0, 0, G], np.zeros(3)) is None  # older than max_age
    with pytest.raises(ValueError):
        MeasuredAcceleration(1.0, tau_s=-1.0)


def _lag(x, y, dt, max_lag):
    """The delay [s] of y behind x that best aligns them (cross-correlation, whole samples)."""
    x, y = x - x.mean(), y - y.mean()
    best = max(range(max_lag), key=lambda k: float(np.dot(x[: len(x) - k], y[k:])))
    return best * dt


def test_filter_lag_measured_against_a_plain_low_pass():
    """A fast commanded acceleration (2 Hz, 3 m/s^2, the model knows it) on a slow unmodelled one
    (0.1 Hz, 1 m/s^2), 1 m/s^2 of noise, 250 Hz: a plain low-pass with tau = 20 ms lags the
    acceleration by about tau (measured: 20 ms) and misses 0.59 m/s^2 RMS of it; the estimate here
    lags by less than one sample and misses half as much (0.30, the noise its filter lets through):
    the lag falls on the slow residual, not on what the commands do."""
    dt, tau, n = 0.004, 0.02, 5000
    t = np.arange(n) * dt
    a_cmd = 3.0 * np.sin(2 * math.pi * 2.0 * t)
    a_true = a_cmd + 1.0 * np.sin(2 * math.pi * 0.1 * t)
    rng = np.random.default_rng(0)
    meas = a_true + rng.normal(scale=1.0, size=n)
    m = MeasuredAcceleration(1.0, G, tau_s=tau)
    est, plain = np.zeros(n), np.zeros(n)
    lp = meas[0]
    for k in range(n):
        m.on_imu(_imu(int(t[k] * 1e6) + 1, [meas[k], 0.0, -G]))
        est[k] = m.estimate(int(t[k] * 1e6) + 1, np.eye(3), [a_cmd[k], 0.0, G], np.zeros(3))[0]
        lp += dt / (tau + dt) * (meas[k] - lp)
        plain[k] = lp
    s = slice(500, None)
    lag_plain, lag_est = _lag(a_true[s], plain[s], dt, 20), _lag(a_true[s], est[s], dt, 20)
    rms_plain = float(np.sqrt(np.mean((plain[s] - a_true[s]) ** 2)))
    rms_est = float(np.sqrt(np.mean((est[s] - a_true[s]) ** 2)))
    assert lag_plain == pytest.approx(tau, abs=dt)
    assert lag_est < dt
    assert rms_est < 0.6 * rms_plain, (rms_est, rms_plain)
