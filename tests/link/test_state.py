"""``StateTracker`` on ODOMETRY: the numbers read straight from decode_frame's unpacked payload give
the state that pymavlink's decoded fields give, to the bit, over a grid of attitudes, both velocity
frames, frames it must refuse and non-finite numbers; the lazy message's fields are pymavlink's."""

import math

import numpy as np
import pytest

from offboard_vtol.link import frames
from offboard_vtol.link.dialect import decode_frame, mavlink, odometry_numbers
from offboard_vtol.link.state import StateTracker
from tests.conftest import attitude_grid

NAN21 = [math.nan] * 21


def _frame(t_us, frame_id, child, x, q, v, w) -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    msg = mavlink.MAVLink_odometry_message(t_us, frame_id, child, *x, list(q), *v, *w, NAN21, NAN21, 0, 3, 100)
    return bytes(msg.pack(mav))


def _parser():
    p = mavlink.MAVLink(None)
    p.robust_parsing = True
    return p


def _state(tr: StateTracker) -> list:
    return [(a, math.copysign(1, a)) for a in np.concatenate([tr.x_local, tr.x, tr.v, tr.R.ravel(), tr.omega]).tolist()]


def _cases():
    rng = np.random.default_rng(4)
    for k, R in enumerate(attitude_grid(150, seed=8)):
        q = frames.q_ned_frd_from_R_enu_flu(R) * rng.choice((-1.0, 1.0)) * rng.uniform(0.7, 1.3)
        x, v, w = (rng.normal(size=3) * 10 ** rng.uniform(-2, 3) for _ in range(3))
        if k % 8 == 0:
            x, v, w = np.zeros(3), -np.zeros(3), np.array([0.0, -0.0, 0.0])
        frame_id = (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_FRD, mavlink.MAV_FRAME_GLOBAL)[k % 3]
        child = (mavlink.MAV_FRAME_BODY_FRD, mavlink.MAV_FRAME_LOCAL_NED)[k % 2]
        if k % 11 == 5:
            v = np.array([math.nan, 0.0, 1.0])
        yield 4000 * (k + 1), frame_id, child, x, q, v, w


def test_the_unpacked_numbers_give_the_state_of_pymavlinks_fields_to_the_bit():
    lazy, fields = StateTracker(), StateTracker()
    for tr in (lazy, fields):
        tr.set_origin([1.5, -2.0, 0.25])
    took = expect = 0
    for t_us, frame_id, child, x, q, v, w in _cases():
        expect += frame_id != mavlink.MAV_FRAME_GLOBAL and bool(np.isfinite(v).all())
        data = _frame(t_us, frame_id, child, x, q, v, w)
        fast = decode_frame(_parser(), data)
        slow = _parser().parse_buffer(data)[0]
        assert odometry_numbers(fast) is not None and odometry_numbers(slow) is None
        got, want = lazy.handle(fast, 1.0), fields.handle(slow, 1.0)
        assert got == want
        assert odometry_numbers(fast) is not None  # the tracker read no field
        if got:
            took += 1
            assert lazy.t_us == fields.t_us and lazy.t == fields.t
            assert _state(lazy) == _state(fields)
    assert took == expect and took > 50  # refused: the GLOBAL frames and the NaN velocities


def test_the_lazy_odometrys_fields_are_pymavlinks_and_built_once():
    data = _frame(123456, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD, [1.0, -2.0, 3.0],
                  [0.9, 0.1, -0.2, 0.3], [0.5, -0.5, 0.0], [0.01, 0.02, -0.03])  # fmt: skip
    fast, slow = decode_frame(_parser(), data), _parser().parse_buffer(data)[0]
    assert type(fast) is type(slow) and fast.get_type() == "ODOMETRY"
    assert fast.to_dict() == {**slow.to_dict(), "pose_covariance": fast.pose_covariance,
                              "velocity_covariance": fast.velocity_covariance}  # fmt: skip
    assert repr(fast.pose_covariance) == repr(slow.pose_covariance)  # NaNs: through repr
    assert odometry_numbers(fast) is None and sorted(vars(fast)) == sorted(vars(slow))
    with pytest.raises(AttributeError):
        fast.no_such_field  # noqa: B018
    with pytest.raises(AttributeError):
        slow.no_such_field  # noqa: B018
