"""The mission protocol and AUTO.MISSION, as PX4 v1.15 answers them (lockstep, simulated time).

Upload (MISSION_COUNT, MISSION_REQUEST_INT per item, MISSION_ACK), download, clear, set current,
refusals (unsupported command or frame, too many items, fence lists), an item lost on the way
(asked for again), and a 4-point mission flown from the ground: the implicit take-off, each
waypoint reached in order (MISSION_ITEM_REACHED, MISSION_CURRENT), its hold time, a speed
change, and the landing at the end.
"""

import math

import numpy as np

from offboard_vtol.link.dialect import mavlink as mv
from sim_bridge.autopilot.mission import MAX_ITEMS
from sim_bridge.earth import geodetic_from_ned
from sim_bridge.lockstep import Lockstep
from tests.sim.test_autopilot import VEH
from tests.support.gcs import Gcs

MISSION = (4 << 16) | (4 << 24)
REL = mv.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def item(g, seq, north, east, alt, command=mv.MAV_CMD_NAV_WAYPOINT, hold=0.0, p2=math.nan, frame=REL):
    lat, lon, _ = geodetic_from_ned(g.h.ap.home, [north, east, 0.0])
    return mv.MAVLink_mission_item_int_message(
        g.target, 1, seq, frame, command, 0, 1, hold, p2, 0.0, math.nan,
        int(round(lat * 1e7)), int(round(lon * 1e7)), alt, 0)  # fmt: skip


def upload(g, items, drop=()):
    """MAVSDK's upload: MISSION_COUNT, then each item the autopilot asks for (``drop``: seqs whose
    first request goes unanswered, as a lost frame); the final MISSION_ACK's type."""
    g.send(mv.MAVLink_mission_count_message(g.target, 1, len(items), 0))
    dropped = set()
    while True:
        m = g.recv(None, 3.0, lambda x: x.get_type() in ("MISSION_REQUEST_INT", "MISSION_ACK"))
        assert m is not None, "the autopilot went quiet"
        if m.get_type() == "MISSION_ACK":
            return m.type
        if m.seq in drop and m.seq not in dropped:
            dropped.add(m.seq)
            continue
        g.send(items[m.seq])


def download(g):
    g.send(mv.MAVLink_mission_request_list_message(g.target, 1, 0))
    n = g.recv("MISSION_COUNT", 2).count
    out = []
    for i in range(n):
        g.send(mv.MAVLink_mission_request_int_message(g.target, 1, i, 0))
        out.append(g.recv("MISSION_ITEM_INT", 2, lambda m, i=i: m.seq == i))
    g.send(mv.MAVLink_mission_ack_message(g.target, 1, 0, 0))
    return out


def square(g):
    return [
        item(g, 0, 0.0, 0.0, 5.0),
        mv.MAVLink_mission_item_int_message(
            g.target, 1, 1, 2, mv.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1.0, 3.0, -1.0, 0.0, 0, 0, 0.0, 0
        ),  # fmt: skip
        item(g, 2, 10.0, 0.0, 5.0, hold=2.0),
        item(g, 3, 10.0, 10.0, 6.0),
        item(g, 4, 0.0, 10.0, 5.0),
        item(g, 5, 0.0, 10.0, 0.0, command=mv.MAV_CMD_NAV_LAND),
    ]


def test_upload_download_clear():
    g = Gcs(Lockstep(VEH))
    items = square(g)
    assert upload(g, items) == mv.MAV_MISSION_ACCEPTED
    got = download(g)
    assert [(m.seq, m.command, m.x, m.y, m.z) for m in got] == [(m.seq, m.command, m.x, m.y, m.z) for m in items]
    g.send(mv.MAVLink_mission_clear_all_message(g.target, 1, 0))
    assert g.recv("MISSION_ACK", 2).type == mv.MAV_MISSION_ACCEPTED
    assert download(g) == []


def test_a_lost_item_is_asked_for_again():
    g = Gcs(Lockstep(VEH))
    assert upload(g, square(g), drop={0, 3}) == mv.MAV_MISSION_ACCEPTED
    assert len(download(g)) == 6


def test_refusals_keep_the_old_mission():
    g = Gcs(Lockstep(VEH))
    good = square(g)
    assert upload(g, good) == mv.MAV_MISSION_ACCEPTED
    bad = [item(g, 0, 0, 0, 5), item(g, 1, 5, 5, 5, command=mv.MAV_CMD_NAV_VTOL_TAKEOFF)]
    assert upload(g, bad) == mv.MAV_MISSION_UNSUPPORTED
    bad = [item(g, 0, 0, 0, 5, frame=mv.MAV_FRAME_LOCAL_NED)]
    assert upload(g, bad) == mv.MAV_MISSION_UNSUPPORTED_FRAME
    g.send(mv.MAVLink_mission_count_message(g.target, 1, MAX_ITEMS + 1, 0))
    assert g.recv("MISSION_ACK", 2).type == mv.MAV_MISSION_NO_SPACE
    g.send(mv.MAVLink_mission_count_message(g.target, 1, 3, mv.MAV_MISSION_TYPE_FENCE))
    assert g.recv("MISSION_ACK", 2).type == mv.MAV_MISSION_UNSUPPORTED
    assert len(download(g)) == len(good)


def test_mission_mode_needs_a_mission():
    g = Gcs(Lockstep(VEH))
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 4, 4) == mv.MAV_RESULT_TEMPORARILY_REJECTED
    assert g.saw_text("no mission")


def test_a_four_point_mission_flown_from_the_ground():
    g = Gcs(Lockstep(VEH))
    assert upload(g, square(g)) == mv.MAV_MISSION_ACCEPTED
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 4, 4) == 0  # AUTO.MISSION, as MAVSDK's start_mission
    reached, track = [], []
    g.every(0.1, lambda gg: track.append((gg.h.now(), gg.messages.get("LOCAL_POSITION_NED"))))
    while True:
        m = g.recv(None, 90.0, lambda x: x.get_type() in ("MISSION_ITEM_REACHED",) or (
            x.get_type() == "HEARTBEAT" and not x.base_mode & 128 and reached))  # fmt: skip
        assert m is not None, f"reached only {reached}"
        if m.get_type() == "HEARTBEAT":
            break
        reached.append((m.seq, g.h.now(), g.messages["LOCAL_POSITION_NED"]))  # no pump: the next may be due
    # every item in order, the speed change too (reached as the leg after it begins, as PX4 reports it:
    # MAVSDK's is_mission_finished needs the last item of all reached)
    assert [r[0] for r in reached] == [0, 1, 2, 3, 4, 5]
    assert reached[1][1] == reached[0][1]  # the speed change: as soon as item 0 was reached
    reached = [r for r in reached if r[0] != 1]
    for (seq, _, lp), want in zip(reached, [(0, 0, 5), (10, 0, 5), (10, 10, 6), (0, 10, 5), (0, 10, 0)]):
        assert np.linalg.norm(np.array([lp.x, lp.y, -lp.z]) - want) < 0.35, (seq, lp)
    # the hold at item 2: still there 1.8 s after reaching it
    t2 = reached[1][1]
    later = next(lp for t, lp in track if lp is not None and t >= t2 + 1.8)
    assert math.hypot(later.x - 10.0, later.y) < 0.35
    # the speed change (3 m/s) applies after item 1: the leg 2 -> 3 never faster than 3 m/s
    leg = [lp for t, lp in track if lp is not None and reached[1][1] + 2.0 < t < reached[2][1]]
    assert 2.0 < max(math.hypot(lp.vx, lp.vy) for lp in leg) < 3.1
    mc = g.recv("MISSION_CURRENT", 2)
    assert mc.total == 6 and mc.mission_state == 5  # complete
    assert g.latest("EXTENDED_SYS_STATE").landed_state == mv.MAV_LANDED_STATE_ON_GROUND
