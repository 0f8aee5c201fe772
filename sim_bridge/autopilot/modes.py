"""The flight modes the simulated autopilot flies, by behaviour (each personality names and encodes them)."""

from __future__ import annotations

from enum import Enum

__all__ = ["Mode", "ONBOARD_MODES"]


class Mode(Enum):
    """What the vehicle does; PX4 and ArduCopter names in the comments."""

    HOLD = "hold"  # hold the position where the mode began (PX4 AUTO.LOITER, ArduCopter LOITER)
    POSCTL = "position"  # the same without sticks (PX4 POSCTL, ArduCopter POSHOLD)
    TAKEOFF = "takeoff"  # climb to the take-off altitude, then HOLD (PX4 AUTO.TAKEOFF)
    LAND = "land"  # descend at the land speed; disarm on the ground (PX4 AUTO.LAND, ArduCopter LAND)
    MISSION = "mission"  # fly the uploaded mission (PX4 AUTO.MISSION, ArduCopter AUTO)
    RTL = "return"  # climb to the return altitude, fly home, descend, land (PX4 AUTO.RTL, ArduCopter RTL)
    OFFBOARD = "offboard"  # external setpoints (PX4 OFFBOARD, ArduCopter GUIDED)
    STABILIZE = "stabilize"  # ArduCopter's boot mode; with no RC here it holds like HOLD


ONBOARD_MODES = (Mode.HOLD, Mode.POSCTL, Mode.TAKEOFF, Mode.LAND, Mode.RTL, Mode.MISSION, Mode.STABILIZE)
"""Modes flown by the autopilot's own controller."""
