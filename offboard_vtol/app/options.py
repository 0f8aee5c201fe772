"""The daemon's options (``offboard-vtol fly``'s command line)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["FlyOptions"]

MAV_COMP_ID_ONBOARD_COMPUTER = 191


@dataclass
class FlyOptions:
    connect: str = "udpin:0.0.0.0:14540"
    baud: int | None = None
    autopilot: str = "auto"  # auto | px4 | ardupilot
    mode: str = "attitude"  # attitude | actuator | position
    rate: float = 250.0  # Hz, telemetry requested = control rate
    log_dir: str | None = None
    force: bool = False
    duration: float | None = None  # s, override the scenario's
    telemetry_timeout: float = 1.0  # s of clock time without a state sample
    heartbeat_timeout: float = 30.0  # s to wait for the autopilot
    ready_timeout: float = 60.0  # s from its heartbeat to its state streams (ArduCopter: ~27 s after boot)
    arm_timeout: float = 60.0  # autopilot s to keep asking while it is not ready to arm (PX4: 20-35 s after boot)
    estimate_hover_thrust: bool = False
    rates_feedforward: bool = True  # send omega_p's yaw rate as PX4's yaw feed-forward (roll/pitch never)
    attitude_lead: bool = True  # PX4: advance R_p by omega_p / MC_{ROLL,PITCH}_P (its missing rate feed-forward)
    hold_gains: str | None = None
    source_system: int = 0  # 0: the autopilot's system id
    source_component: int = MAV_COMP_ID_ONBOARD_COMPUTER
    figures: bool = True
    quiet_link: bool = True  # stop the high-rate streams it does not read while it flies (restored after)
    compensate_latency: bool = False  # predict the state to when the setpoint acts (TIMESYNC; docs/law.md §9.5)
    target_system: int = 0  # 0: the first autopilot heartbeat's system
    target_component: int = 1  # the autopilot's component (MAV_COMP_ID_AUTOPILOT1)
    signing: Any = None  # a link.signing.Signing, or None (unsigned)
    expected_max_error_m: float | None = None  # m, the prediction the verdict judges against (--expect)
    abort_on_degraded: bool = False  # command Hold as soon as a verdict limit is broken in flight
    set_guid_options: bool = False  # ArduPilot: set GUID_OPTIONS bit 3 for the flight, restore it after
    wall_clock: bool = True  # the clock is the wall's (False in the in-process lockstep harness): latency judged
    live_port: int | None = None  # serve the MCAP's topics live (Foxglove WebSocket) on 127.0.0.1:PORT
    busy_poll_us: int = 0  # us, UDP: poll without blocking this long before each wait (lockstep simulators)
    fast_cycle: bool = True  # a state sample's datagram to its setpoint in one compiled call (app/cycle.py)
    imu_tau_s: float = 0.02  # s, e_v_dot: measured: time constant of the residual's low-pass (link/imu.py)
