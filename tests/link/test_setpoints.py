"""The setpoint encoders: type masks, the thrust map, and PX4's attitude lead, over attitude grids."""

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
