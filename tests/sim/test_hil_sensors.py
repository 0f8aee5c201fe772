"""HIL_SENSOR, HIL_GPS and HIL_STATE_QUATERNION from the plant's state, over a grid of attitudes."""

import numpy as np
import pytest

from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink
from sim_bridge.earth import MagneticField, geodetic_from_ned, isa
from sim_bridge.hil.sensors import (
    DITHER_BARO,
    DITHER_MAG,
    FIELDS_ACCEL,
    FIELDS_BARO,
    FIELDS_GYRO,
    FIELDS_MAG,
    SensorModel,
)
from sim_bridge.settings import SensorNoise

HOME = (47.397742, 8.545594, 488.0)
G = 9.81


@pytest.fixture(scope="module")
def model():
    return SensorModel(HOME, g=G)


def pack_unpack(msg):
    """Through real MAVLink 2 bytes and back (float32 fields, integer ranges)."""
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    buf = msg.pack(mav)
    out = mavlink.MAVLink(None).parse_buffer(buf)
    assert out and out[0].get_type() == msg.get_type()
    return out[0]


def test_at_rest_the_accelerometer_reads_minus_g_along_body_down_for_every_attitude(model, grid):
    """At rest (a = 0) the specific force is R^T(-g_world): (0, 0, -g) FRD when level, gravity's
    direction in the body otherwise; the gyro reads the body rate in FRD."""
    for R in grid:
        f = model.specific_force_frd(R, np.zeros(3))
        g_frd = frames.R_ned_frd_from_R_enu_flu(R).T @ np.array([0.0, 0.0, G])
        assert np.allclose(f, -g_frd, atol=1e-12)
    assert np.allclose(model.specific_force_frd(np.eye(3), np.zeros(3)), [0.0, 0.0, -G])


def test_free_fall_reads_zero(model, grid):
    for R in grid[:10]:
        assert np.allclose(model.specific_force_frd(R, np.array([0.0, 0.0, -G])), 0.0, atol=1e-12)


def test_hil_sensor_fields(model, grid):
    """Every field in PX4's units and frames: the field rotated into the body, the standard atmosphere."""
    field = MagneticField.at(*HOME)
    for R in grid[:20]:
        w = np.array([0.1, -0.2, 0.3])
        x = np.array([1.0, 2.0, 3.0])
        m = pack_unpack(model.hil_sensor(4000, x, R, w, np.zeros(3)))
        assert m.time_usec == 4000 and m.id == 0
        assert m.fields_updated == FIELDS_ACCEL | FIELDS_GYRO | FIELDS_MAG | FIELDS_BARO == 0b1101111111111
        assert np.allclose([m.xgyro, m.ygyro, m.zgyro], frames.frd_from_flu(w), atol=1e-6)
        b = frames.R_ned_frd_from_R_enu_flu(R).T @ np.array(field.ned)
        assert np.allclose([m.xmag, m.ymag, m.zmag], b, atol=DITHER_MAG + 1e-6)
        p, T = isa(HOME[2] + 3.0)
        assert m.abs_pressure == pytest.approx(p / 100.0, abs=DITHER_BARO + 1e-4)
        assert m.pressure_alt == pytest.approx(HOME[2] + 3.0, abs=1e-3) and m.temperature == pytest.approx(T, abs=1e-4)


def test_noise_free_readings_never_repeat_exactly(model):
    """PX4 declares a sensor stale after 100 equal samples: consecutive float32 readings differ."""
    a = [pack_unpack(model.hil_sensor(4000 * k, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))) for k in (1, 2)]
    assert a[0].xmag != a[1].xmag and a[0].abs_pressure != a[1].abs_pressure


def test_gps_is_the_projection_of_the_true_position(model):
    x_enu, v_enu = np.array([30.0, -40.0, 12.0]), np.array([1.5, -0.5, 0.25])
    m = pack_unpack(model.hil_gps(123456, x_enu, v_enu))
    lat, lon, alt = geodetic_from_ned(HOME, frames.ned_from_enu(x_enu))
    assert (m.lat, m.lon, m.alt) == (round(lat * 1e7), round(lon * 1e7), round(alt * 1000))
    assert (m.vn, m.ve, m.vd) == (-50, 150, -25) and m.fix_type == 3 and m.satellites_visible >= 6
    assert m.cog == round(np.degrees(np.arctan2(1.5, -0.5)) % 360 * 100)


def test_ground_truth_quaternion_round_trips(model, grid):
    for R in grid[:20]:
        m = pack_unpack(model.hil_state_quaternion(8000, np.zeros(3), np.zeros(3), R, np.zeros(3), np.zeros(3)))
        R_back = frames.R_enu_flu_from_q_ned_frd(np.array(m.attitude_quaternion, dtype=float))
        assert np.allclose(R_back, R, atol=1e-6)
        assert m.zacc == pytest.approx(frames.frd_from_flu(R.T @ [0, 0, G])[2] * 1000 / 9.80665, abs=1)


def test_huge_values_still_pack(model):
    """Integer fields saturate instead of breaking the packer (a diverging plant never crashes the link)."""
    v = np.array([1e4, -1e4, 1e4])
    pack_unpack(model.hil_gps(1, np.zeros(3), v))
    pack_unpack(model.hil_state_quaternion(1, np.zeros(3), v, np.eye(3), np.zeros(3), v * 100))


def test_noise_and_bias_are_seeded_and_applied():
    nz = SensorNoise(accel=0.1, gyro=0.01, accel_bias=(0.2, 0.0, 0.0), gyro_bias=(0.0, 0.0, 0.05))
    a = SensorModel(HOME, nz, np.random.default_rng(7), G)
    b = SensorModel(HOME, nz, np.random.default_rng(7), G)
    ms = [a.hil_sensor(4000 * k, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3)) for k in range(400)]
    mb = [b.hil_sensor(4000 * k, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3)) for k in range(400)]
    assert [m.xacc for m in ms] == [m.xacc for m in mb]  # the same seed, the same readings
    xa = np.array([m.xacc for m in ms])
    zg = np.array([m.zgyro for m in ms])
    assert xa.mean() == pytest.approx(0.2, abs=0.03) and xa.std() == pytest.approx(0.1, rel=0.2)
    assert zg.mean() == pytest.approx(0.05, abs=0.003) and zg.std() == pytest.approx(0.01, rel=0.2)
