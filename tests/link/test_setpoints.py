"""The setpoint encoders: type masks, the thrust map, and PX4's attitude lead, over attitude grids."""

import itertools

import numpy as np
import pytest

from offboard_vtol.config import load_vehicle
from offboard_vtol.law.geometry import expm_so3, logm_so3
from offboard_vtol.link import frames, setpoints
from offboard_vtol.link.dialect import mavlink
from offboard_vtol.vehicle import RotorGeometry, px4_thrust_scale
from tests.conftest import CONFIGS

VEH = load_vehicle(CONFIGS / "vehicles" / "hexa_tilt20.yaml")
N = px4_thrust_scale(RotorGeometry(VEH.rotors))


def decoded(msg):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=191)
    return mavlink.MAVLink(None).parse_buffer(msg.pack(mav))[0]


@pytest.mark.parametrize("coplanar", [False, True])
def test_px4_masks_never_carry_roll_and_pitch_rates(coplanar):
    """PX4 flies roll/pitch rates sent with an attitude as a second rate setpoint: never sent."""
    w = np.array([0.3, -0.2, 0.1])
    m = decoded(setpoints.px4_attitude(4000, 1, np.eye(3), w, np.array([0.0, 0.0, 9.81]), N, coplanar))
    assert m.type_mask & 3 == 3 and not m.type_mask & 4  # roll, pitch ignored; yaw rate kept
    assert m.body_roll_rate == 0.0 and m.body_pitch_rate == 0.0
    assert m.body_yaw_rate == pytest.approx(frames.frd_from_flu(w)[2])
    assert bool(m.type_mask & 32) is (not coplanar)
    m = decoded(setpoints.px4_attitude(4000, 1, np.eye(3), w, np.array([0.0, 0.0, 9.81]), N, coplanar, rates=False))
    assert m.type_mask & 7 == 7 and m.body_yaw_rate == 0.0
    assert m.time_boot_ms == 4


def test_attitude_lead_makes_a_p_loop_ask_for_omega_p(grid):
    """With R = R_p, PX4's P attitude loop ``rate_sp = K log(R^T R_sent)`` asks exactly for ``omega_p``
    when R_sent is R_p advanced by omega_p / K (roll and pitch; yaw has its own feed-forward)."""
    K = np.array([6.5, 6.5, 1.0])
    lead = np.array([1 / 6.5, 1 / 6.5, 0.0])
    rng = np.random.default_rng(3)
    for R_p in grid[:30]:
        w = rng.normal(scale=0.5, size=3)
        m = decoded(setpoints.px4_attitude(0, 1, R_p, w, np.array([0.0, 0.0, 9.81]), N, False, lead_s=lead))
        R_sent = frames.R_enu_flu_from_q_ned_frd(np.array(m.q, dtype=float))
        rate_sp = K * logm_so3(R_p.T @ R_sent)
        assert np.allclose(rate_sp[:2], w[:2], atol=2e-6)  # float32 quaternion on the wire
        assert abs(rate_sp[2]) < 2e-6
        assert np.allclose(R_sent, R_p @ expm_so3(lead * w), atol=1e-6)


def test_no_lead_sends_R_p(grid):
    for R_p in grid[:10]:
        m = decoded(setpoints.px4_attitude(0, 1, R_p, np.ones(3), np.array([0.0, 0.0, 9.81]), N, False))
        assert np.allclose(frames.R_enu_flu_from_q_ned_frd(np.array(m.q, dtype=float)), R_p, atol=1e-6)


def test_thrust_body_is_the_force_per_axis_scale():
    f = np.array([0.5, -0.3, 9.0])
    m = decoded(setpoints.px4_attitude(0, 1, np.eye(3), np.zeros(3), f, N, False))
    assert np.allclose(np.array(m.thrust_body) * N, frames.frd_from_flu(f), atol=1e-5)


def _px4_attitude_on_floats(t_us, target, R_p, omega_p, f_c, N, coplanar, rates, gain, lead_s):
    """px4_attitude as it was written on numpy and Python floats before its numbers were compiled."""

    def clip(x, lo, hi):
        return min(max(x, lo), hi)

    if lead_s is not None:
        R_p = R_p @ expm_so3(np.asarray(lead_s) * np.asarray(omega_p))
    *q, _, _, yaw_rate, fx, fy, fz = frames.attitude_target_ned_frd(np.ascontiguousarray(R_p), omega_p, f_c)
    yaw_rate = yaw_rate if rates else 0.0
    fx, fy, fz = fx / gain, fy / gain, fz / gain
    Nl = np.asarray(N, dtype=float).tolist()
    mask = 3 if rates else 7
    if coplanar:
        thrust, tb = clip(-fz / Nl[2], 0.0, 1.0), (0.0, 0.0, 0.0)
    else:
        tb = (clip(fx / Nl[0], -1.0, 1.0), clip(fy / Nl[1], -1.0, 1.0), clip(fz / Nl[2], -1.0, 1.0))
        thrust, mask = 0.0, mask | 32
    return mavlink.MAVLink_set_attitude_target_message(
        setpoints.time_boot_ms(t_us), target, 1, mask, q, 0.0, 0.0, yaw_rate, thrust, tb
    )


def test_px4_attitude_numbers_are_those_of_numpy_and_python_floats_to_the_bit(grid):
    """The compiled numbers of px4_attitude: every field of the message bit for bit (NaN and signed
    zeros through repr) as the numpy/float version gives them, over an attitude grid, with and
    without the lead, coplanar and tilted, with and without the yaw rate, thrust gains around 1,
    forces that saturate both ways and non-finite ones."""
    rng = np.random.default_rng(31)
    lead = np.array([1 / 6.5, 1 / 6.5, 0.0])
    forces = [np.array([0.0, 0.0, 9.81]), np.array([-0.0, 0.0, 0.0]), np.array([40.0, -40.0, 300.0]),
              np.array([np.nan, 1.0, 10.0]), np.array([1.0, np.inf, -np.inf])]  # fmt: skip
    for k, R_p in enumerate(grid):
        w = rng.normal(size=3) * 10 ** rng.uniform(-3, 1)
        f = forces[k % len(forces)] if k % 3 == 0 else rng.normal(size=3) * 15.0
        gain = rng.uniform(0.8, 1.25)
        for coplanar in (False, True):
            for rates in (True, False):
                for lead_s in (None, lead):
                    got = setpoints.px4_attitude(k * 4000, 1, R_p, w, f, N, coplanar, rates, gain, lead_s)
                    want = _px4_attitude_on_floats(k * 4000, 1, R_p, w, f, N, coplanar, rates, gain, lead_s)
                    assert {a: repr(getattr(got, a)) for a in want.fieldnames} == {
                        a: repr(getattr(want, a)) for a in want.fieldnames
                    }


def _mav(seq: int = 0, sysid: int = 7):
    m = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=191)
    m.seq = seq
    return m


def test_px4_attitude_packed_sends_the_bytes_of_px4_attitudes_message(grid):
    """The daemon's packed setpoint: its frame (payload and frame compiled) is, byte for byte, the one
    pymavlink packs of px4_attitude's message
    (every sequence number's place, NaN, infinities, signed zeros, saturated thrusts, with and without
    the lead and the yaw rate, coplanar and tilted), and its message is px4_attitude's, field by field."""
    rng = np.random.default_rng(7)
    lead = np.array([1 / 6.5, 1 / 6.5, 0.0])
    forces = [np.array([0.0, 0.0, 9.81]), np.array([-0.0, 0.0, 0.0]), np.array([40.0, -40.0, 300.0]),
              np.array([np.nan, 1.0, 10.0]), np.array([1.0, np.inf, -np.inf])]  # fmt: skip
    rates_seen = set()
    for k, R_p in enumerate(grid):
        w = rng.normal(size=3) * 10 ** rng.uniform(-3, 1)
        if k % 7 == 0:
            w[2] = [np.nan, np.inf, -0.0, 1e30][k % 4]
        f = forces[k % len(forces)] if k % 3 == 0 else rng.normal(size=3) * 15.0
        gain = rng.uniform(0.8, 1.25)
        for coplanar, rates, lead_s in itertools.product((False, True), (True, False), (None, lead)):
            args = (k * 4000 + 123, 1 + k % 250, R_p, w, f, N, coplanar, rates, gain, lead_s)
            want = setpoints.px4_attitude(*args)
            got = setpoints.px4_attitude_packed(*args)
            assert got.payload is not None
            seq = (k * 8) % 256
            assert got.pack(_mav(seq)) == bytes(want.pack(_mav(seq)))
            fields = want.fieldnames
            for m in (got.message(), got):  # the message, and the fields read off the packed one
                assert {a: repr(getattr(m, a)) for a in fields} == {a: repr(getattr(want, a)) for a in fields}
            rates_seen.add(repr(want.body_yaw_rate))
    assert "nan" in rates_seen and {"inf", "-inf"} & rates_seen  # the non-finite yaw rates were sent


def test_px4_attitude_packed_beyond_float32_and_other_encoders_go_pymavlinks_way():
    w = np.array([0.0, 0.0, 1e39])  # a yaw rate no float32 holds: pymavlink refuses to pack it
    got = setpoints.px4_attitude_packed(0, 1, np.eye(3), w, np.array([0.0, 0.0, 9.81]), N, False)
    assert got.payload is None
    with pytest.raises(OverflowError):
        setpoints.px4_attitude(0, 1, np.eye(3), w, np.array([0.0, 0.0, 9.81]), N, False).pack(_mav())
    with pytest.raises(OverflowError):
        got.pack(_mav())
    ok = setpoints.px4_attitude_packed(0, 1, np.eye(3), np.zeros(3), np.array([0.0, 0.0, 9.81]), N, False)
    want = setpoints.px4_attitude(0, 1, np.eye(3), np.zeros(3), np.array([0.0, 0.0, 9.81]), N, False)
    assert ok.pack(_mav(), force_mavlink1=True) == bytes(want.pack(_mav(), force_mavlink1=True))  # MAVLink 1
    assert ok.get_type() == "SET_ATTITUDE_TARGET"
    with pytest.raises(AttributeError):
        ok.no_such_field  # noqa: B018
