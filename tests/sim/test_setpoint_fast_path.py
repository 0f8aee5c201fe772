"""``SimInstance.take_setpoint``: the daemon's SET_ATTITUDE_TARGET handled from its datagram in a few
steps leaves the simulated autopilot exactly as parsing and handling its message does.

Two identical vehicles get the same datagrams: one through ``Port.parse`` and ``SimInstance.handle``
(the message's way), the other through ``take_setpoint`` (falling back to the message's way when it
says False). Over every type_mask, good and bad quaternions, thrusts, thrust_body and yaw rates,
other targets, stamps from the future, other modes, MAV_FWDEXTSP off, and frames that are not one
plain good frame, everything the handling touches is compared to the bit: the setpoint, the
counters, the stamp, the port's counts, the parser's, the tlog's frames.
"""

import itertools
import math

import numpy as np
import pytest

from offboard_vtol.config import load_vehicle
from offboard_vtol.law.geometry import expm_so3, rot_z
from offboard_vtol.link import setpoints
from offboard_vtol.link.dialect import MAVLink_set_attitude_target_message as SAT
from offboard_vtol.link.dialect import mavlink
from sim_bridge.autopilot.modes import Mode
from sim_bridge.lockstep import Lockstep
from tests.conftest import CONFIGS

VEH = load_vehicle(CONFIGS / "vehicles" / "hexa_tilt20.yaml")
T_US = 10_000_000
SP_FIELDS = ("kind", "t", "R_p", "omega_p", "omega_p_dot", "f_c", "u", "rates_t", "type_mask", "q_ned_frd",
             "thrust", "competing_rates", "competing_omega", "competing_f_c", "climb_rate")  # fmt: skip


def _vehicle():
    h = Lockstep(VEH)
    c = h.core
    c.ap.commander.mode = Mode.OFFBOARD
    c.ap.t_us = T_US
    c.setpoint_stamp_us = 0  # a setpoint came before (the first one goes the message's way: it re-phases)
    rec = []
    h.api.recorder = lambda direction, buf: rec.append((direction, bytes(buf)))
    return h, rec


def _bits(v):
    if isinstance(v, np.ndarray):
        return (v.dtype.str, v.shape, v.tobytes())
    if isinstance(v, float):
        return ("f", np.float64(v).tobytes())
    return v


def _state(h, rec):
    c, port = h.core, h.api
    sp = c.ap.sp
    return (
        {f: _bits(getattr(sp, f)) for f in SP_FIELDS},
        dict(c.ap.counters),
        c.setpoint_stamp_us,
        port.received,
        port.mav.total_packets_received,
        port.mav.total_bytes_received,
        list(rec),
        c.ap.commander._holding,
    )


class Pair:
    def __init__(self):
        (self.slow, self.slow_rec), (self.fast, self.fast_rec) = _vehicle(), _vehicle()
        self.taken = 0

    def both(self, data: bytes) -> None:
        s = self.slow
        s.core.handle(s.api, s.api.parse(data))
        f = self.fast
        if f.core.take_setpoint(f.api, data):
            self.taken += 1
        else:
            f.core.handle(f.api, f.api.parse(data))
        assert _state(f, self.fast_rec) == _state(s, self.slow_rec)


def _frame(msg, sysid=255, seq=0) -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=191)
    mav.seq = seq
    return bytes(msg.pack(mav))


def _unit(rng):
    q = rng.normal(size=4)
    return (q / np.linalg.norm(q)).astype(np.float32).astype(float)


@pytest.mark.parametrize("mask", range(256))
def test_every_type_mask_with_good_and_bad_numbers(mask):
    rng = np.random.default_rng(mask)
    pair = Pair()
    nan, inf = math.nan, math.inf
    qs = [_unit(rng), _unit(rng) * (1 + 8e-4), _unit(rng) * 1.002, np.array([nan, 0, 0, 1.0]), np.zeros(4)]
    thrusts = [float(np.float32(rng.uniform(0, 1))), 1.2, nan]
    tbs = [tuple(rng.uniform(-1, 1, 3)), (0.2, 1.5, -0.3), (nan, 0.0, 0.0)]
    yaws = [float(rng.normal()), 40.0, nan, inf]
    for k, (q, thrust, tb, yaw) in enumerate(itertools.product(qs, thrusts, tbs, yaws)):
        rates = (float(rng.normal()) if k % 2 else nan, float(rng.normal()), yaw)
        msg = SAT(T_US // 1000 - k % 3, 1, 1, mask, q.tolist(), *rates, thrust, tb)
        pair.both(_frame(msg, seq=k % 256))
    # the daemon's own kind is taken whenever its numbers are good: roll and pitch ignored, the attitude used
    if not mask & 128 and (mask & 1 or mask & 2):
        assert pair.taken > 0


def test_the_daemons_setpoints_are_taken_and_the_same():
    rng = np.random.default_rng(3)
    N = np.array([20.0, 20.0, 60.0])
    pair = Pair()
    for k in range(300):
        R = rot_z(rng.uniform(-3, 3)) @ expm_so3(rng.normal(size=3) * 0.3)
        f = np.array([rng.normal() * 3, rng.normal() * 3, 40 + rng.normal() * 5])
        w = rng.normal(size=3)
        for coplanar in (False, True):
            msg = setpoints.px4_attitude(T_US - 4000 * k, 1, R, w, f, N, coplanar)
            pair.both(_frame(msg, seq=k % 256))
    assert pair.taken == 600


def test_what_is_not_for_us_or_not_now_goes_the_messages_way():
    pair = Pair()
    good = setpoints.px4_attitude(T_US, 1, np.eye(3), np.zeros(3), np.array([0.0, 0.0, 40.0]), [20, 20, 60], False)
    cases = []
    for ts, tc in ((0, 0), (1, 1), (0, 1), (1, 0), (5, 1), (1, 7), (5, 0), (0, 7)):
        m = setpoints.px4_attitude(T_US, ts, np.eye(3), np.zeros(3), np.array([0.0, 0.0, 40.0]), [20, 20, 60], False)
        m.target_component = tc
        cases.append(_frame(m))
    for later_us in (4000, 1000):  # stamped after the state we sent (by a period, by a millisecond): not an answer
        f_c = np.array([0.0, 0.0, 40.0])
        future = setpoints.px4_attitude(T_US + later_us, 1, np.eye(3), np.zeros(3), f_c, [20] * 3, False)
        cases.append(_frame(future))
    data = _frame(good)
    cases.append(data[:-1] + bytes([data[-1] ^ 1]))  # a bad CRC
    cases.append(data[:-3])  # truncated
    cases.append(data + data)  # two frames in one datagram
    cases.append(b"\x00" * 20)
    for d in cases:
        pair.both(d)
    assert pair.taken == 4  # (0, 0), (1, 1), (0, 1) and (1, 0) only
    for h in (pair.slow, pair.fast):  # now another mode, then MAV_FWDEXTSP off: nothing taken
        h.core.ap.commander.mode = Mode.POSCTL
    pair.both(data)
    for h in (pair.slow, pair.fast):
        h.core.ap.commander.mode = Mode.OFFBOARD
        h.core.ap.params.set("MAV_FWDEXTSP", 0)
    pair.both(data)
    assert pair.taken == 4
    for h in (pair.slow, pair.fast):
        h.core.ap.params.set("MAV_FWDEXTSP", 1)
    pair.both(data)
    assert pair.taken == 5


def test_the_first_setpoint_and_the_gcs_link_go_the_messages_way():
    h, _ = _vehicle()
    data = _frame(setpoints.px4_attitude(T_US, 1, np.eye(3), np.zeros(3), np.array([0.0, 0.0, 40.0]), [20] * 3, False))
    assert not h.core.take_setpoint(h.gcs, data)
    h.core.setpoint_stamp_us = -1
    assert not h.core.take_setpoint(h.api, data)
    h.core.setpoint_stamp_us = 0
    assert h.core.take_setpoint(h.api, data)
