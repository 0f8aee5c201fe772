"""How a flight ends: exit statuses, the phases, and the exception that ends a flight early."""

from __future__ import annotations

from enum import Enum, IntEnum

__all__ = ["ExitStatus", "Phase", "Abort"]


class ExitStatus(IntEnum):
    """``offboard-vtol fly``'s exit codes."""

    OK = 0
    REFUSED = 1  # the trackability check or the autopilot's configuration refuses the flight
    CONFIG = 2  # bad configuration or command line
    TELEMETRY_LOST = 3  # no state for --telemetry-timeout: Hold commanded
    LEFT_OFFBOARD = 4  # the autopilot left offboard by itself (failsafe, pilot)
    PHASE_FAILED = 5  # a phase timed out or a command was rejected
    DEGRADED = 6  # flown outside the verdict's limits (fly.verdict): completed, or Hold with --abort-on-degraded
    INTERRUPTED = 130  # Ctrl-C: Hold (PX4) or Land (ArduPilot) commanded


class Phase(Enum):
    CONNECT = "connect"
    PRESTREAM = "stream"
    ARM = "arm"
    OFFBOARD = "offboard"
    TAKEOFF = "takeoff"
    SETTLE = "settle"
    TRAJECTORY = "trajectory"
    HOVER = "hover"
    LAND = "land"
    DONE = "done"


FLYING = (Phase.TAKEOFF, Phase.SETTLE, Phase.TRAJECTORY, Phase.HOVER)
"""The phases in which the daemon is commanding the vehicle in the air."""


class Abort(Exception):
    """Ends the flight with ``status`` and a one-line ``reason``."""

    def __init__(self, status: ExitStatus, reason: str):
        super().__init__(reason)
        self.status, self.reason = status, reason
