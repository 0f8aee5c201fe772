"""The mission protocol (upload, download, clear, set current) and the mission as legs to fly.

What PX4's ``MavlinkMissionManager`` does on the wire, for ``mission_type`` 0 (the mission):
MISSION_COUNT starts an upload, answered with MISSION_REQUEST_INT for each item in turn (asked
again after :data:`RETRY_S` without it, given up after :data:`RETRIES`), and MISSION_ACK when the
last one came (the new mission replaces the old only then, and only if every item is one we
fly); MISSION_REQUEST_LIST answers with MISSION_COUNT and each MISSION_REQUEST(_INT) with the
item; MISSION_CLEAR_ALL empties it; MISSION_SET_CURRENT or MAV_CMD_DO_SET_MISSION_CURRENT moves
the current item. Geofence and rally lists (types 1 and 2) are refused (MAV_MISSION_UNSUPPORTED)
but for an empty one. Bounded: :data:`MAX_ITEMS` items.

:func:`legs` turns the mission from its current item into the legs the commander flies in
AUTO.MISSION (take-off, waypoints with their hold time, speed changes, land, return).

Pure: the messages, the autopilot's time and home in; the messages to send out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink

from ..earth import ned_from_geodetic

__all__ = ["Item", "MissionStore", "Leg", "legs", "MAX_ITEMS", "NAV_COMMANDS"]

MAX_ITEMS = 500
RETRY_S = 0.25  # s before an item is asked for again
RETRIES = 20
WAYPOINT, LOITER_UNLIM, LOITER_TIME, RTL, LAND, TAKEOFF = 16, 17, 19, 20, 21, 22
CHANGE_SPEED = 178
NAV_COMMANDS = (WAYPOINT, LOITER_UNLIM, LOITER_TIME, RTL, LAND, TAKEOFF)
SUPPORTED = (*NAV_COMMANDS, CHANGE_SPEED)
GLOBAL_FRAMES = (0, 3, 5, 6)  # GLOBAL, GLOBAL_RELATIVE_ALT and their _INT forms
RELATIVE_FRAMES = (3, 6)


@dataclass(frozen=True)
class Item:
    """One mission item as MISSION_ITEM_INT carries it (lat/lon in degrees here)."""

    seq: int
    frame: int
    command: int
    autocontinue: int
    params: tuple  # param1..param4
    lat: float  # deg
    lon: float  # deg
    alt: float  # m (AMSL or above home, by frame)

    def message(self, target_system: int, target_component: int, as_int: bool = True, current: int = 0):
        x, y = (int(round(self.lat * 1e7)), int(round(self.lon * 1e7))) if as_int else (self.lat, self.lon)
        cls = mavlink.MAVLink_mission_item_int_message if as_int else mavlink.MAVLink_mission_item_message
        return cls(target_system, target_component, self.seq, self.frame, self.command, current,
                   self.autocontinue, *self.params, x, y, self.alt, 0)  # fmt: skip


def _item(msg) -> Item:
    as_int = msg.get_type() == "MISSION_ITEM_INT"
    lat, lon = (msg.x * 1e-7, msg.y * 1e-7) if as_int else (float(msg.x), float(msg.y))
    return Item(msg.seq, msg.frame, msg.command, msg.autocontinue,
                (msg.param1, msg.param2, msg.param3, msg.param4), lat, lon, float(msg.z))  # fmt: skip


def check(item: Item) -> int:
    """MAV_MISSION_RESULT of one item: ACCEPTED, or why not (PX4's ``parse_mavlink_mission_item``)."""
    if item.command not in SUPPORTED:
        return mavlink.MAV_MISSION_UNSUPPORTED
    if item.command in NAV_COMMANDS and item.frame not in GLOBAL_FRAMES:
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    if not all(math.isfinite(v) or math.isnan(v) for v in item.params) or math.isinf(item.alt):
        return mavlink.MAV_MISSION_INVALID
    if item.command in (WAYPOINT, LOITER_UNLIM, LOITER_TIME) and not (abs(item.lat) <= 90 and abs(item.lon) <= 180):
        return mavlink.MAV_MISSION_INVALID_PARAM5_X
    return mavlink.MAV_MISSION_ACCEPTED


class MissionStore:
    """The vehicle's mission and the transfers in progress (one upload, one download at a time)."""

    def __init__(self):
        self.items: list[Item] = []
        self.current = 0
        self.reached = -1  # the last item reached (MISSION_ITEM_REACHED)
        self.changed = False  # a new mission or current item: the commander re-plans
        self._up: dict | None = None  # upload: count, next, partner, items, asked_at, tries
        self.counters = {"uploads": 0, "upload_errors": 0}

    # ------------------------------------------------------------------ messages in
    def on_count(self, msg, t: float, src: tuple[int, int]) -> list:
        mt = getattr(msg, "mission_type", 0)
        if mt != 0:
            result = mavlink.MAV_MISSION_ACCEPTED if msg.count == 0 else mavlink.MAV_MISSION_UNSUPPORTED
            return [mavlink.MAVLink_mission_ack_message(*src, result, mt)]
        if msg.count > MAX_ITEMS:
            return [mavlink.MAVLink_mission_ack_message(*src, mavlink.MAV_MISSION_NO_SPACE, 0)]
        if msg.count == 0:
            self._replace([])
            return [mavlink.MAVLink_mission_ack_message(*src, mavlink.MAV_MISSION_ACCEPTED, 0)]
        self._up = {"count": msg.count, "next": 0, "src": src, "items": [], "asked": t, "tries": 0}
        return [mavlink.MAVLink_mission_request_int_message(*src, 0, 0)]

    def on_item(self, msg, t: float, src: tuple[int, int]) -> list:
        up = self._up
        if up is None or src != up["src"] or getattr(msg, "mission_type", 0) != 0:
            return []
        if msg.seq != up["next"]:
            return []  # a repeat or out of order: the right one is asked for again on time
        it = _item(msg)
        result = check(it)
        if result != mavlink.MAV_MISSION_ACCEPTED:
            self._up = None
            self.counters["upload_errors"] += 1
            return [mavlink.MAVLink_mission_ack_message(*src, result, 0)]
        up["items"].append(it)
        up["next"] += 1
        up["asked"], up["tries"] = t, 0
        if up["next"] < up["count"]:
            return [mavlink.MAVLink_mission_request_int_message(*src, up["next"], 0)]
        self._up = None
        self._replace(up["items"])
        self.counters["uploads"] += 1
        return [mavlink.MAVLink_mission_ack_message(*src, mavlink.MAV_MISSION_ACCEPTED, 0)]

    def on_request_list(self, msg, src: tuple[int, int]) -> list:
        mt = getattr(msg, "mission_type", 0)
        return [mavlink.MAVLink_mission_count_message(*src, len(self.items) if mt == 0 else 0, mt)]

    def on_request(self, msg, src: tuple[int, int]) -> list:
        mt = getattr(msg, "mission_type", 0)
        if mt != 0 or not 0 <= msg.seq < len(self.items):
            return [mavlink.MAVLink_mission_ack_message(*src, mavlink.MAV_MISSION_INVALID_SEQUENCE, mt)]
        as_int = msg.get_type() == "MISSION_REQUEST_INT"
        return [self.items[msg.seq].message(*src, as_int=as_int, current=int(msg.seq == self.current))]

    def on_clear(self, msg, src: tuple[int, int]) -> list:
        mt = getattr(msg, "mission_type", 0)
        if mt == 0:
            self._replace([])
        return [mavlink.MAVLink_mission_ack_message(*src, mavlink.MAV_MISSION_ACCEPTED, mt)]

    def set_current(self, seq: int) -> bool:
        if not 0 <= seq < max(len(self.items), 1):
            return False
        self.current, self.changed = seq, True
        return True

    # ------------------------------------------------------------------ time
    def tick(self, t: float) -> list:
        """Ask again for an upload's item that has not come; give the upload up after RETRIES."""
        up = self._up
        if up is None or t - up["asked"] < RETRY_S:
            return []
        up["tries"] += 1
        up["asked"] = t
        if up["tries"] > RETRIES:
            self._up = None
            self.counters["upload_errors"] += 1
            return [mavlink.MAVLink_mission_ack_message(*up["src"], mavlink.MAV_MISSION_OPERATION_CANCELLED, 0)]
        return [mavlink.MAVLink_mission_request_int_message(*up["src"], up["next"], 0)]

    def _replace(self, items: list) -> None:
        self.items, self.current, self.reached, self.changed = list(items), 0, -1, True

    def current_message(self, mode_is_mission: bool):
        """MISSION_CURRENT: the current item, the count, the state (1 none, 2 not started, 3 active, 5 complete)."""
        n = len(self.items)
        state = 1 if n == 0 else (5 if self.reached == n - 1 else (3 if mode_is_mission else 2))
        return mavlink.MAVLink_mission_current_message(min(self.current, max(n - 1, 0)), n, state, int(mode_is_mission))


@dataclass(frozen=True)
class Leg:
    """One leg of AUTO.MISSION: fly to ``target`` [m, world ENU] at ``speed`` [m/s], stay ``hold_s``;
    ``seq`` the item reached at its end (None: none); ``action`` after it: "" | land | rtl | loiter;
    ``passes``: the items without a position (DO_CHANGE_SPEED) reached as the leg begins, as PX4
    reports every item it passes."""

    target: np.ndarray
    speed: float
    seq: int | None = None
    hold_s: float = 0.0
    action: str = ""
    passes: tuple = ()


def legs(items: list, start: int, here_enu, home, cruise: float, up: float, down: float, takeoff_alt: float) -> list:
    """The legs of the mission from item ``start``, the vehicle at ``here_enu`` (world ENU, home the
    origin; ``home`` = (lat, lon, alt AMSL)). On the ground the first leg climbs (to the first
    position's altitude, at least ``takeoff_alt`` above home), as PX4 inserts a take-off."""
    out: list[Leg] = []
    pos = np.asarray(here_enu, dtype=float).copy()
    speed = cruise

    def target(it: Item) -> np.ndarray:
        alt = it.alt + home[2] if it.frame in RELATIVE_FRAMES else it.alt
        if not math.isfinite(alt):
            alt = home[2] + pos[2]
        if (it.lat == 0.0 and it.lon == 0.0) or not (math.isfinite(it.lat) and math.isfinite(it.lon)):
            return np.array([pos[0], pos[1], alt - home[2]])  # "here" (take-off, land, ...)
        return frames.enu_from_ned(ned_from_geodetic(home, it.lat, it.lon, alt))

    passed: list[int] = []  # DO items since the last leg

    def leg(target, spd, seq=None, hold=0.0, action=""):
        out.append(Leg(target, spd, seq, hold, action, tuple(passed)))
        passed.clear()

    for it in items[start:]:
        if it.command == CHANGE_SPEED:
            if math.isfinite(it.params[1]) and it.params[1] > 0:
                speed = float(it.params[1])
            passed.append(it.seq)
            continue
        if it.command == RTL:
            leg(pos.copy(), speed, it.seq, 0.0, "rtl")
            break
        b = target(it)
        if it.command == TAKEOFF:
            b = np.array([pos[0], pos[1], max(b[2], pos[2])])
            leg(b, up, it.seq)
        elif it.command == LAND:
            leg(np.array([b[0], b[1], pos[2]]), speed)
            leg(np.array([b[0], b[1], -1.0]), down, it.seq, 0.0, "land")  # through the ground
            break
        else:
            if not out and pos[2] < 0.3:  # on the ground: climb first
                out.append(Leg(np.array([pos[0], pos[1], max(b[2], takeoff_alt)]), up))
            hold = float(it.params[0]) if it.command in (WAYPOINT, LOITER_TIME) and math.isfinite(it.params[0]) else 0.0
            action = "loiter" if it.command == LOITER_UNLIM else ""
            leg(b, speed, it.seq, max(hold, 0.0), action)
            if action:
                break
        pos = out[-1].target.copy()
    if passed and out:  # DO items after the last position: reached once it is
        leg(pos.copy(), speed)
    return out
