"""The simulated autopilot checks values as PX4 does (issue 12): parameters, message intervals,
command parameters and rate setpoints, each abuse refused with the right answer and nothing
stored. Lockstep, simulated time only."""

import math
import struct

import numpy as np
import pytest

from offboard_vtol.link.dialect import mavlink as mv
from sim_bridge.autopilot import ARDUCOPTER
from sim_bridge.autopilot.commands import MAX_TAKEOFF_ABOVE_HOME
from sim_bridge.autopilot.params import encode_param
from sim_bridge.lockstep import Lockstep
from tests.sim.test_autopilot import VEH, AltitudeHold, N, px4
from tests.support.gcs import Gcs, q_level

I32, R32 = mv.MAV_PARAM_TYPE_INT32, mv.MAV_PARAM_TYPE_REAL32


def _set(g, name, value, ptype):
    g.send(mv.MAVLink_param_set_message(g.target, 1, name.encode(), value, ptype))
    got = {}
    g.recv(None, 1.0, lambda m: m.get_type() in ("PARAM_ERROR", "PARAM_VALUE") and m.param_id == name
           and got.setdefault(m.get_type(), m) and False)  # fmt: skip
    return got.get("PARAM_ERROR"), got.get("PARAM_VALUE")


def _bits_as_float(i: int) -> float:
    return struct.unpack("<f", struct.pack("<i", i))[0]


@pytest.mark.parametrize(
    "name,value,ptype,error,stored",
    [
        # an integer sent for a float parameter: PX4 would store the bit pattern (3.6e-43)
        ("COM_OF_LOSS_T", _bits_as_float(256), I32, mv.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, 1.0),
        ("COM_OF_LOSS_T", 61.0, R32, mv.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, 1.0),
        ("COM_OF_LOSS_T", math.nan, R32, mv.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, 1.0),
        ("COM_OF_LOSS_T", 2.5, R32, None, 2.5),
        ("MAV_SYS_ID", encode_param(0, I32), I32, mv.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, 1),
        ("MAV_SYS_ID", encode_param(251, I32), I32, mv.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, 1),
        ("MAV_TYPE", encode_param(99, I32), I32, mv.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, 13),
        ("MAV_TYPE", 13.0, R32, mv.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE, 13),  # a float for an int
        ("MAV_TYPE", encode_param(2, I32), I32, None, 2),
        ("CA_ROTOR0_PX", 1.0, R32, mv.MAV_PARAM_ERROR_READ_ONLY, 0.25),
        ("CA_ROTOR_COUNT", encode_param(4, I32), I32, mv.MAV_PARAM_ERROR_READ_ONLY, 6),
    ],
)
def test_param_set_checks_type_range_and_read_only(name, value, ptype, error, stored):
    g = px4()
    err, val = _set(g, name, value, ptype)
    assert val is not None and val.param_type == (I32 if isinstance(stored, int) else R32)
    got = struct.unpack("<i", struct.pack("<f", val.param_value))[0] if val.param_type == I32 else val.param_value
    assert got == pytest.approx(stored)
    if error is None:
        assert err is None
    else:
        assert err is not None and err.error == error and g.saw_text("param set rejected")


def test_param_set_of_an_unknown_name_is_a_param_error():
    g = px4()
    err, val = _set(g, "NO_SUCH_PARAM", 1.0, R32)
    assert err.error == mv.MAV_PARAM_ERROR_DOES_NOT_EXIST and val is None


def test_ardupilot_takes_any_type_as_its_float():
    """ArduPilot sends every value as a float and ignores PARAM_SET's type, as the real one does."""
    g = Gcs(Lockstep(VEH, personality=ARDUCOPTER))
    err, val = _set(g, "GUID_OPTIONS", 8.0, mv.MAV_PARAM_TYPE_REAL32)
    assert err is None and val.param_value == 8.0


def _interval(g, msg_id, us):
    return g.command(mv.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, us)


@pytest.mark.parametrize(
    "msg_id,us,result",
    [
        (mv.MAVLINK_MSG_ID_ODOMETRY, math.nan, mv.MAV_RESULT_DENIED),
        (mv.MAVLINK_MSG_ID_ODOMETRY, -2.0, mv.MAV_RESULT_DENIED),
        (mv.MAVLINK_MSG_ID_ODOMETRY, 1.0, mv.MAV_RESULT_DENIED),  # below one control period (2000 us)
        (mv.MAVLINK_MSG_ID_ODOMETRY, 2000.0, mv.MAV_RESULT_ACCEPTED),
        (mv.MAVLINK_MSG_ID_ODOMETRY, -1.0, mv.MAV_RESULT_ACCEPTED),  # stop: allowed for a stream
        (mv.MAVLINK_MSG_ID_SYS_STATUS, 5000.0, mv.MAV_RESULT_DENIED),  # status streams: 50 Hz at most
        (mv.MAVLINK_MSG_ID_HEARTBEAT, -1.0, mv.MAV_RESULT_DENIED),
        (mv.MAVLINK_MSG_ID_HEARTBEAT, 5e6, mv.MAV_RESULT_DENIED),
        (mv.MAVLINK_MSG_ID_HEARTBEAT, 0.0, mv.MAV_RESULT_ACCEPTED),
    ],
)
def test_set_message_interval_refuses_what_px4_refuses(msg_id, us, result):
    g = px4()
    assert _interval(g, msg_id, us) == result
    if result == mv.MAV_RESULT_DENIED:
        assert g.saw_text("SET_MESSAGE_INTERVAL")


def test_the_heartbeat_keeps_coming_and_one_microsecond_changes_nothing():
    """The two abuses measured: NaN on the heartbeat stopped it; 1 us on 16 streams multiplied the output."""
    g = px4()
    g.pump(1.0)
    before = dict(g.counts)
    g.pump(2.0)
    rate0 = {k: v - before.get(k, 0) for k, v in g.counts.items()}
    ids = [mv.MAVLINK_MSG_ID_HEARTBEAT] + [getattr(mv, f"MAVLINK_MSG_ID_{n}") for n in ("ATTITUDE", "ODOMETRY",
           "LOCAL_POSITION_NED", "SYS_STATUS", "ATTITUDE_QUATERNION", "EXTENDED_SYS_STATE")]  # fmt: skip
    for mid in ids:
        assert _interval(g, mid, math.nan) == mv.MAV_RESULT_DENIED
        assert _interval(g, mid, 1.0) == mv.MAV_RESULT_DENIED
    before = dict(g.counts)
    g.pump(2.0)
    rate1 = {k: v - before.get(k, 0) for k, v in g.counts.items()}
    assert rate1["HEARTBEAT"] == rate0["HEARTBEAT"] >= 2
    total0 = sum(v for k, v in rate0.items() if k not in ("COMMAND_ACK", "STATUSTEXT"))
    total1 = sum(v for k, v in rate1.items() if k not in ("COMMAND_ACK", "STATUSTEXT"))
    assert total1 == pytest.approx(total0, rel=0.02)


@pytest.mark.parametrize(
    "cmd,params,why",
    [
        (mv.MAV_CMD_NAV_TAKEOFF, [0, 0, 0, 0, 0, 0, 3.4e38], "out of range"),
        (mv.MAV_CMD_NAV_TAKEOFF, [0, 0, 0, 0, 0, 0, 488.0 + MAX_TAKEOFF_ABOVE_HOME + 1], "out of range"),
        (mv.MAV_CMD_NAV_TAKEOFF, [0, 0, 0, 0, 0, 0, math.inf], "infinite"),
        (mv.MAV_CMD_DO_SET_MODE, [1, math.inf, 0], "infinite"),
        (mv.MAV_CMD_NAV_LAND, [0, 0, 0, -math.inf], "infinite"),
    ],
)
def test_commands_with_out_of_range_or_infinite_parameters_are_denied(cmd, params, why):
    g = px4()
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196) == mv.MAV_RESULT_ACCEPTED  # armed: take-off may run
    assert g.command(cmd, *params) == mv.MAV_RESULT_DENIED
    assert g.saw_text(why)
    g.pump(1.0)
    lp = g.latest("LOCAL_POSITION_NED")
    assert abs(lp.z) < 0.05  # it went nowhere


def test_takeoff_with_nan_is_still_the_default_altitude():
    """NaN means "use the default" in MAVLink (MAVSDK's take-off): that stays accepted."""
    g = px4()
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196) == mv.MAV_RESULT_ACCEPTED
    assert g.command(mv.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, math.nan) == mv.MAV_RESULT_ACCEPTED


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("personality", ["px4", "ardupilot"])
def test_rate_setpoints_above_the_vehicle_limit_are_rejected(axis, personality):
    """Rates as the setpoint (the attitude ignored): above MC_*RATE_MAX (PX4) or 720 deg/s
    (ArduCopter), rejected and counted."""
    h = Lockstep(VEH, personality=ARDUCOPTER) if personality == "ardupilot" else Lockstep(VEH)
    g = Gcs(h)
    limit = math.radians(720.0 if personality == "ardupilot" else (220.0, 220.0, 200.0)[axis])
    before = h.ap.counters["bad_setpoint"]
    for value, rejected in ((0.99 * limit, False), (1.01 * limit, True), (1e38, True)):
        rates = [0.0, 0.0, 0.0]
        rates[axis] = value
        n0 = h.ap.counters["bad_setpoint"]
        g.attitude(q_level(), 0.3, mask=mv.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE, rates=tuple(rates))
        g.pump(0.01)
        assert (h.ap.counters["bad_setpoint"] > n0) == rejected, (value, limit)
    assert h.ap.counters["bad_setpoint"] == before + 2
    assert g.saw_text(f"Offboard setpoint rejected: {('roll', 'pitch', 'yaw')[axis]} rate >")


def test_a_yaw_feed_forward_above_the_limit_is_clamped_as_px4_does():
    """With an attitude, the yaw rate is a feed-forward: PX4's rate controller clamps it to
    MC_YAWRATE_MAX; so does the simulated one (accepted, not rejected)."""
    h = Lockstep(VEH)
    g = Gcs(h)
    AltitudeHold(g, N[2]).start()
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    g.pump(1.2)
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == 0
    g.stop_periodic()
    g.attitude(q_level(), 0.5, mask=3, rates=(0.0, 0.0, 1e38))  # roll/pitch rates ignored, yaw used
    g.pump(0.01)
    assert h.ap.counters["bad_setpoint"] == 0
    assert abs(h.ap.sp.omega_p[2]) == pytest.approx(math.radians(200.0))


def test_a_flight_within_the_limits_is_untouched():
    """The checks refuse abuse only: an altitude hold with rates masked flies as before."""
    g = px4()
    AltitudeHold(g, N[2]).start()
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    g.pump(1.2)
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == 0
    g.pump(3.0)
    assert -g.latest("LOCAL_POSITION_NED").z > 0.8 and g.h.ap.counters["bad_setpoint"] == 0
    assert np.isfinite(g.latest("ODOMETRY").x)
