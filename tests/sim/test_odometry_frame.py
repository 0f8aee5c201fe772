"""The simulator's ODOMETRY packed straight from the plant's state (``telemetry.StateOdometry``): the
bytes pymavlink packs from the message built field by field, over a grid of attitudes and states
with signed zeros, NaNs, values that round to the largest float32 and some that overflow it (those
go pymavlink's way, which refuses them); its fields, when read, are those a receiver decodes. The
frame written in one compiled call (``telemetry.packed_odometry``) is the same frame, or None where
the message's way is the one (a number no float32 holds, a signing link)."""

import numpy as np
import pytest

from offboard_vtol.config import load_vehicle
from offboard_vtol.link.dialect import mavlink, pack_frame
from sim_bridge.autopilot import telemetry
from sim_bridge.instance import SimInstance
from sim_bridge.plant import S_R, S_V, S_W, S_X
from tests.conftest import CONFIGS, attitude_grid


@pytest.fixture(scope="module")
def ap():
    return SimInstance(load_vehicle(CONFIGS / "vehicles" / "hexa_tilt20.yaml")).ap


def _frames_of(ap) -> tuple[bytes | None, bytes | None, object]:
    """The frame of ODOMETRY as sent and as pymavlink packs it field by field (same sequence number)."""
    fast, slow = (mavlink.MAVLink(None, srcSystem=ap.sysid, srcComponent=1) for _ in range(2))
    fast.seq = slow.seq = 41
    msg = telemetry._odometry(ap)
    return pack_frame(fast, msg), pack_frame(slow, telemetry._odometry_message(ap)), msg


_TIE = 3.4028235677973366e38  # halfway between the largest float32 and the next power of two: rounds to inf


def _states():
    rng = np.random.default_rng(3)
    for k, R in enumerate(attitude_grid(200, seed=9)):
        x, v, w = (rng.normal(size=3) * 10 ** rng.uniform(-4, 4) for _ in range(3))
        if k % 10 == 0:
            x, v, w = np.zeros(3), -np.zeros(3), np.array([-0.0, 0.0, -0.0])
        if k % 10 == 1:
            x, v, w = np.array([np.nan, 1.0, -np.nan]), np.array([np.inf, -np.inf, 0.0]), np.full(3, 1e-45)
        if k % 10 == 2:  # rounds to the largest float32 (struct packs it), and just below
            x = np.array([3.4028235e38, -np.nextafter(_TIE, 0.0), 3.4028234e38])
        yield k, x, v, R, w


def test_odometry_packed_from_the_state_is_pymavlinks_frame_to_the_byte(ap):
    s = ap.sim.s
    for k, x, v, R, w in _states():
        s[S_X : S_X + 3], s[S_V : S_V + 3], s[S_R : S_R + 9], s[S_W : S_W + 3] = x, v, R.ravel(), w
        fast, slow, msg = _frames_of(ap)
        assert isinstance(msg, telemetry.StateOdometry)
        assert fast is not None and fast == slow, k
        for seq, sysid in ((41, ap.sysid), (255, 1), (0, 254)):
            mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
            mav.seq = seq
            framed = telemetry.packed_odometry(ap, mav)
            assert framed == pack_frame(mav, telemetry._odometry_message(ap)), (k, seq)
        # the fields, read from the message, are the frame's decoded ones (NaNs as NaNs, via repr)
        wire = mavlink.MAVLink(None).parse_buffer(slow)[0]
        assert {f: repr(getattr(msg, f)) for f in wire.fieldnames} == {
            f: repr(getattr(wire, f)) for f in wire.fieldnames
        }


@pytest.mark.parametrize("big", [1e39, _TIE, -_TIE])
def test_a_number_no_float32_holds_goes_pymavlinks_way(ap, big):
    s = ap.sim.s
    s[S_X : S_X + 3], s[S_V : S_V + 3], s[S_R : S_R + 9], s[S_W : S_W + 3] = [big, 0, 0], 0, np.eye(3).ravel(), 0
    msg = telemetry._odometry(ap)
    assert not isinstance(msg, telemetry.StateOdometry) and msg.y == big
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    assert telemetry.packed_odometry(ap, mav) is None  # the message's way, which refuses it
    assert pack_frame(mav, msg) is None  # struct refuses it: logged and dropped, as before


def test_a_signing_link_gets_no_compiled_frame(ap):
    from offboard_vtol.link.signing import Signing

    s = ap.sim.s
    s[S_X : S_X + 3], s[S_V : S_V + 3], s[S_R : S_R + 9], s[S_W : S_W + 3] = [1.0, 2.0, 3.0], 0, np.eye(3).ravel(), 0
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    assert telemetry.packed_odometry(ap, mav) is not None
    Signing(bytes(32)).attach(mav)
    assert telemetry.packed_odometry(ap, mav) is None  # signed by pymavlink, through the message
