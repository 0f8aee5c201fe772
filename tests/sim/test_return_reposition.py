"""Return mode, DO_REPOSITION and the take-off altitude, as PX4 v1.15 flies them (lockstep, simulated time).

PX4's navigator: MAV_CMD_NAV_TAKEOFF's param7 is AMSL (NaN: MIS_TAKEOFF_ALT above the vehicle; below
it: no climb, "Already higher than takeoff altitude"); MAV_CMD_DO_REPOSITION (MAVSDK's
``goto_location``) flies to a global position and holds there (Hold); Return (AUTO.RTL, RTL_TYPE 0)
climbs to RTL_RETURN_ALT, flies home, descends to RTL_DESCEND_ALT and lands.
"""

import math

import numpy as np

from offboard_vtol.link.dialect import mavlink as mv
from sim_bridge.earth import geodetic_from_ned
from sim_bridge.lockstep import Lockstep
from tests.sim.test_autopilot import HOLD, VEH
from tests.support.gcs import Gcs

RTL = (4 << 16) | (5 << 24)
LAND = (4 << 16) | (6 << 24)
HOME_ALT = 488.0
NAN = math.nan


def set_param(g, name, value):
    g.send(mv.MAVLink_param_set_message(1, 1, name.encode(), value, mv.MAV_PARAM_TYPE_REAL32))
    assert g.recv("PARAM_VALUE", 2, lambda v: v.param_id == name).param_value == value


def height(g):
    return -g.latest("LOCAL_POSITION_NED").z


def airborne(alt_amsl=HOME_ALT + 4.0):
    g = Gcs(Lockstep(VEH))
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert g.command(mv.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, alt_amsl) == 0
    assert g.wait_for(lambda gg: gg.messages["HEARTBEAT"].custom_mode == HOLD and height(gg) > 0.5, 30)
    return g


def test_takeoff_param7_is_amsl():
    g = airborne(HOME_ALT + 4.0)
    assert abs(height(g) - 4.0) < 0.15


def test_takeoff_below_the_vehicle_does_not_climb_and_nan_is_mis_takeoff_alt():
    g = Gcs(Lockstep(VEH))
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert g.command(mv.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 3.0) == 0  # MAVProxy's "takeoff 3"
    assert g.saw_text("Already higher than takeoff altitude")
    g.pump(4.0)
    assert height(g) < 0.1
    set_param(g, "MIS_TAKEOFF_ALT", 3.5)
    assert g.command(mv.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, NAN) == 0  # MAVSDK's takeoff
    assert g.saw_text("Using default takeoff altitude: 3.5 m")
    assert g.wait_for(lambda gg: gg.messages["HEARTBEAT"].custom_mode == HOLD and height(gg) > 3.3, 30)
    assert abs(height(g) - 3.5) < 0.15


def test_reposition_flies_to_the_global_position_and_holds():
    g = airborne()
    lat, lon, _ = geodetic_from_ned(g.h.ap.home, [8.0, -6.0, 0.0])
    # MAVSDK's goto_location: COMMAND_INT, MAV_FRAME_GLOBAL (AMSL), yaw [rad], speed default
    g.send(mv.MAVLink_command_int_message(
        1, 1, mv.MAV_FRAME_GLOBAL, mv.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, math.radians(90),
        int(round(lat * 1e7)), int(round(lon * 1e7)), HOME_ALT + 6.0))  # fmt: skip
    assert g.recv("COMMAND_ACK", 2, lambda a: a.command == mv.MAV_CMD_DO_REPOSITION).result == 0
    g.pump(15.0)
    lp = g.latest("LOCAL_POSITION_NED")
    np.testing.assert_allclose([lp.x, lp.y, -lp.z], [8.0, -6.0, 6.0], atol=0.1)
    assert math.hypot(lp.vx, lp.vy) < 0.05
    assert abs(math.degrees(g.latest("ATTITUDE").yaw) - 90.0) < 2.0
    assert g.latest("HEARTBEAT").custom_mode == HOLD
    # COMMAND_LONG, relative altitude is not a COMMAND_LONG frame: AMSL in param7; NaN lat/lon keeps them
    assert g.command(mv.MAV_CMD_DO_REPOSITION, -1, 1, 0, NAN, NAN, NAN, HOME_ALT + 3.0) == 0
    g.pump(8.0)
    lp = g.latest("LOCAL_POSITION_NED")
    np.testing.assert_allclose([lp.x, lp.y, -lp.z], [8.0, -6.0, 3.0], atol=0.1)


def test_reposition_refused_on_the_ground():
    g = Gcs(Lockstep(VEH))
    assert g.command(mv.MAV_CMD_DO_REPOSITION, -1, 1, 0, NAN, NAN, NAN, HOME_ALT + 3.0) == mv.MAV_RESULT_DENIED
    assert g.saw_text("Reposition denied: not flying")


def test_return_climbs_flies_home_descends_and_lands():
    g = airborne()
    set_param(g, "RTL_RETURN_ALT", 10.0)
    set_param(g, "RTL_DESCEND_ALT", 5.0)
    lat, lon, _ = geodetic_from_ned(g.h.ap.home, [12.0, 5.0, 0.0])
    assert g.command(mv.MAV_CMD_DO_REPOSITION, -1, 1, 0, NAN, lat, lon, HOME_ALT + 4.0) == 0
    g.pump(15.0)
    assert g.command(mv.MAV_CMD_NAV_RETURN_TO_LAUNCH) == 0
    assert g.recv("HEARTBEAT", 2, lambda h: h.custom_mode == RTL) is not None
    track = []
    g.every(0.1, lambda gg: track.append(gg.messages.get("LOCAL_POSITION_NED")))
    assert g.wait_for(lambda gg: not gg.messages["HEARTBEAT"].base_mode & 128, 80)  # landed and disarmed
    pts = np.array([[m.x, m.y, -m.z] for m in track if m is not None])
    assert abs(pts[:, 2].max() - 10.0) < 0.2  # the return altitude
    far = pts[np.hypot(pts[:, 0], pts[:, 1]) > 1.0]
    assert far[:, 2].min() > 3.9  # no descent before home (it started at 4 m)
    assert np.linalg.norm(pts[-1, :2]) < 0.3 and pts[-1, 2] < 0.1  # on the ground at home
    assert g.latest("EXTENDED_SYS_STATE").landed_state == mv.MAV_LANDED_STATE_ON_GROUND


def test_return_by_mode_name():
    g = airborne()
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 4, 5) == 0  # AUTO.RTL
    assert g.recv("HEARTBEAT", 2, lambda h: h.custom_mode == RTL) is not None
