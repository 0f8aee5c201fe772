"""The pure core of ``vtol-sim hil``: the plant PX4 flies, stepped by PX4's lockstep. No I/O, no clock.

One step of :class:`HilVehicle` is one IMU period of PX4's simulator interface (4 ms, 250 Hz,
``IMU_INTEG_RATE``): :meth:`HilVehicle.outputs` gives what is due at ``t_us`` (HIL_GPS at
10 Hz, HIL_STATE_QUATERNION at the interval PX4 asked for, then HIL_SENSOR, always last, the
message PX4's clock follows); PX4 answers with HIL_ACTUATOR_CONTROLS, which
:meth:`HilVehicle.handle` turns into rotor commands (``controls[i]`` = relative thrust of rotor
``i`` when armed, :mod:`.airframe`); :meth:`HilVehicle.step` integrates the period with the
commands held (RK4 at the physics rate, rotor lag, drag, damping, the mismatch knobs, a flat
ground at z = 0, as in ``vtol-sim serve``).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from offboard_vtol.link.dialect import mavlink

from ..autopilot.front import DEFAULT_HOME
from ..hexacopter import Hexacopter
from ..settings import SimSettings
from .sensors import SensorModel

log = logging.getLogger("vtol-sim")

__all__ = ["HilVehicle", "HIL_COUNTERS"]

HIL_COUNTERS = ("bad_frame", "bad_crc", "unknown_msg", "bad_controls", "ignored")
MSG_HIL_STATE_QUATERNION = 115


class HilVehicle:
    """The vehicle of ``vehicle`` on the ground at ``home``, rotors still, clock at zero."""

    def __init__(
        self,
        vehicle,
        settings: SimSettings | None = None,
        home=DEFAULT_HOME,
        sensor_rate_hz: float = 250.0,
        gps_rate_hz: float = 10.0,
        g: float = 9.81,
    ):
        self.settings = settings or SimSettings()
        self.dt_us = int(round(1e6 / sensor_rate_hz))
        if abs(self.dt_us - 1e6 / sensor_rate_hz) > 1e-6:
            raise ValueError(f"the sensor period must be a whole number of microseconds (not at {sensor_rate_hz:g} Hz)")
        self.dt = self.dt_us * 1e-6
        n_sub = max(1, int(round(self.settings.physics_rate_hz * self.dt)))
        self.dt_p = self.dt / n_sub
        self.sim = Hexacopter(vehicle, self.settings, g=g)
        self.sim.park()
        self.n = self.sim.n
        self.home = tuple(float(h) for h in home)
        self.sensors = SensorModel(self.home, self.settings.mismatch.sensors, self.sim.rng, g)
        self.gps_dt_us = int(round(1e6 / gps_rate_hz))
        self.t_us = self.dt_us  # the first HIL_SENSOR is stamped one period after boot
        self.u = np.zeros(self.n)  # relative rotor thrusts from PX4
        self.armed = False
        self.gt_interval_us = 0  # HIL_STATE_QUATERNION interval PX4 asked for (0: not sent)
        self._gt_next_us = 0
        self._gps_next_us = 0
        self.controls = 0  # HIL_ACTUATOR_CONTROLS applied
        self.answered_us = -1  # the newest HIL_ACTUATOR_CONTROLS stamp: PX4 stamps its answer with its clock,
        # which in lockstep is the time_usec of the HIL_SENSOR it answers
        self.counters = dict.fromkeys(HIL_COUNTERS, 0)
        self._v_prev: np.ndarray | None = None
        self._omega_max = self.sim.nominal.omega_max

    @property
    def t(self) -> float:
        return self.t_us * 1e-6

    # ------------------------------------------------------------------ in
    def handle(self, msg) -> list:
        """One message from PX4; returns the replies (COMMAND_ACK)."""
        kind = msg.get_type()
        if kind == "HIL_ACTUATOR_CONTROLS":
            self.apply_controls(msg.controls, msg.mode)
            self.answered_us = max(self.answered_us, int(msg.time_usec))
            return []
        if kind == "HEARTBEAT":  # PX4's one heartbeat at the start: nothing to do
            return []
        if kind == "COMMAND_LONG" and msg.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = mavlink.MAV_RESULT_UNSUPPORTED
            if int(msg.param1) == MSG_HIL_STATE_QUATERNION:
                self.gt_interval_us = max(0, int(msg.param2))
                self._gt_next_us = self.t_us
                result = mavlink.MAV_RESULT_ACCEPTED
            return [
                mavlink.MAVLink_command_ack_message(
                    msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
                )
            ]
        self.counters["ignored"] += 1
        return []

    def apply_controls(self, controls, mode: int = 0) -> None:
        """HIL_ACTUATOR_CONTROLS: ``controls[i]`` in ``[0, 1]`` is rotor ``i``'s relative thrust."""
        self.armed = bool(mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        u = np.asarray(controls[: self.n], dtype=float)
        bad = ~np.isfinite(u)
        if bad.any():
            self.counters["bad_controls"] += 1
            u = np.where(bad, 0.0, u)
        self.u[:] = np.clip(u, 0.0, 1.0) if self.armed else 0.0
        self.sim.command_rotors(self._omega_max * np.sqrt(self.u))  # T_i = CT u_i
        self.controls += 1

    # ------------------------------------------------------------------ out
    def outputs(self) -> list:
        """What PX4 reads at ``t_us``: HIL_GPS and HIL_STATE_QUATERNION when due, HIL_SENSOR last."""
        s, t_us = self.sim, self.t_us
        # the accelerometer measures the velocity change over the period it integrates (PX4 uses
        # delta velocities), which also holds the ground's impulse at touchdown
        a = (s.v - self._v_prev) / self.dt if self._v_prev is not None else s.acceleration()
        out = []
        if t_us >= self._gps_next_us:
            self._gps_next_us = t_us + self.gps_dt_us
            out.append(self.sensors.hil_gps(t_us, s.x, s.v))
        if self.gt_interval_us > 0 and t_us >= self._gt_next_us:
            self._gt_next_us = max(self._gt_next_us + self.gt_interval_us, t_us + 1)
            out.append(self.sensors.hil_state_quaternion(t_us, s.x, s.v, s.R, s.omega, a))
        out.append(self.sensors.hil_sensor(t_us, s.x, s.R, s.omega, a))
        return out

    # ------------------------------------------------------------------ time
    def step(self) -> None:
        """One sensor period with the last rotor commands held."""
        self._v_prev = self.sim.v.copy()
        self.sim.advance(self.dt, self.dt_p)
        self.t_us += self.dt_us
        if not self.sim.finite():
            log.error("non-finite state at t = %.3f s: resetting the vehicle on the ground", self.t)
            self.sim.park()

    # ------------------------------------------------------------------ views
    def force_flu(self) -> np.ndarray:
        """The rotors' force on the body now [N, FLU] (true geometry, true rotor speeds)."""
        s = self.sim
        return s.vehicle.rotors.k_f * ((s.rotor_speeds**2) @ s.u)

    def record(self, mcap) -> None:
        """Ground truth and the rotors into an :class:`~offboard_vtol.logs.McapRecorder`."""
        s = self.sim
        t_ns = self.t_us * 1000
        mcap.vehicle(t_ns, s.x, s.R)
        f = self.force_flu()
        cone = math.degrees(math.atan2(math.hypot(f[0], f[1]), f[2]))  # theta_c of the produced force
        mcap.write(
            "/hil/state",
            "offboard_vtol.HilState",
            t_ns,
            {
                "t": self.t,
                "armed": self.armed,
                "landed": bool(s.on_ground),
                "position": [float(a) for a in s.x],
                "velocity": [float(a) for a in s.v],
                "omega": [float(a) for a in s.omega],
                "controls": [float(a) for a in self.u],
                "rotor_speeds": [float(a) for a in s.rotor_speeds],
                "force_flu": [float(a) for a in f],
                "force_cone_deg": cone,
            },
            schema=HIL_STATE_SCHEMA,
        )


HIL_STATE_SCHEMA = {
    "title": "offboard_vtol.HilState",
    "type": "object",
    "description": "vtol-sim hil: the plant's ground truth, PX4's rotor commands and the force they make (ENU/FLU, SI)",
    "properties": {
        "t": {"type": "number"},
        "armed": {"type": "boolean"},
        "landed": {"type": "boolean"},
        "position": {"type": "array"},
        "velocity": {"type": "array"},
        "omega": {"type": "array"},
        "controls": {"type": "array"},
        "rotor_speeds": {"type": "array"},
        "force_flu": {"type": "array"},
        "force_cone_deg": {"type": "number"},
    },
}
