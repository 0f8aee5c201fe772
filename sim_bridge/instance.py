"""One simulated vehicle with its autopilot, advanced one control period at a time. No I/O, no clock.

:class:`SimInstance` owns the plant (:class:`~sim_bridge.hexacopter.Hexacopter`, flat
ground at z = 0) and the :class:`~sim_bridge.autopilot.Autopilot`; :meth:`SimInstance.deliver`
hands it the bytes that arrived on a port, :meth:`SimInstance.step` runs one control
period (the autopilot, RK4 over the period, the telemetry that is due on each port).
The UDP server (:mod:`sim_bridge.net.server`) paces it against the wall clock; the
lockstep harness (:mod:`sim_bridge.lockstep`) steps it when the daemon waits.
"""

from __future__ import annotations

import copy
import logging
import math

import numpy as np

from offboard_vtol.config import ONBOARD_GAINS, load_gains
from offboard_vtol.link.dialect import count_frame, takes_plain

from .autopilot import PX4, Autopilot, Personality, Port
from .autopilot.attitude_loop import attitude_to_rotors
from .autopilot.front import DEFAULT_HOME
from .autopilot.offboard import Setpoint, take_px4_attitude_frame
from .autopilot.telemetry import ENCODERS, PACKERS
from .hexacopter import Hexacopter
from .settings import SimSettings

log = logging.getLogger("vtol-sim")

LOCAL_POSITION_STREAMS = frozenset(("LOCAL_POSITION_NED", "ODOMETRY"))

__all__ = ["SimInstance", "SIM_STATE_SCHEMA"]

SIM_STATE_SCHEMA = {
    "title": "offboard_vtol.SimState",
    "type": "object",
    "description": "The simulator's ground truth and the setpoint it applies (ENU/FLU, SI units)",
    "properties": {
        "t": {"type": "number"},
        "mode": {"type": "string"},
        "armed": {"type": "boolean"},
        "landed": {"type": "boolean"},
        "velocity": {"type": "array"},
        "omega": {"type": "array"},
        "rotor_speeds": {"type": "array"},
        "clip_mask": {"type": "integer"},
        "setpoint_kind": {"type": "string"},
        "setpoint_age": {"type": ["number", "null"]},
        "setpoint_f_c": {"type": "array"},
        "setpoint_omega_p": {"type": "array"},
    },
}


_MS_STAMPED = ("SET_ATTITUDE_TARGET", "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT")


class SimInstance:
    """The vehicle of ``vehicle`` (a :class:`~offboard_vtol.config.Vehicle`) on the ground at home, disarmed."""

    def __init__(
        self,
        vehicle,
        personality: Personality = PX4,
        instance: int = 0,
        home=DEFAULT_HOME,
        physics_rate_hz: float = 1000.0,
        control_rate_hz: float = 500.0,
        onboard_gains=None,
        settings: SimSettings | None = None,
        wall_epoch: float = 0.0,
        g: float = 9.81,
        lockstep: bool = False,
        ready_after_s: float = 0.0,
        position_after_s: float = 0.0,
    ):
        """``lockstep``: the first setpoint on the API link restarts every stream's schedule at its
        stamp, so a client that steps the simulator sees the same message sequence from its first
        setpoint on whenever it came (see :meth:`note_setpoints`). ``ready_after_s``: the pre-arm
        checks fail until this simulated time, as a real PX4's do while its estimator converges.
        ``position_after_s``: no local position (LOCAL_POSITION_NED, ODOMETRY) until this simulated
        time, as ArduCopter, whose EKF has no origin for about 27 s after boot."""
        n = int(round(physics_rate_hz / control_rate_hz))
        if n < 1 or abs(n * control_rate_hz - physics_rate_hz) > 1e-6:
            raise ValueError("the control rate must divide the physics rate")
        self.dt_c_us = int(round(1e6 / control_rate_hz))
        if abs(self.dt_c_us - 1e6 / control_rate_hz) > 1e-6:
            raise ValueError(
                f"the control period must be a whole number of microseconds (not at {control_rate_hz:g} Hz)"
            )
        self.dt_c = self.dt_c_us * 1e-6
        self.dt_p = self.dt_c / n
        self.sim = Hexacopter(
            vehicle, settings or SimSettings(physics_rate_hz=physics_rate_hz, controller_rate_hz=control_rate_hz), g=g
        )
        self.sim.park()
        gains = onboard_gains or load_gains(ONBOARD_GAINS)
        self.ap = Autopilot(
            self.sim, gains, instance=instance, home=home, wall_epoch=wall_epoch, personality=personality
        )
        self.ap.min_interval_us = self.dt_c_us  # SET_MESSAGE_INTERVAL: no stream faster than the loop
        self._mcap_next = 0.0
        if ready_after_s < 0:
            raise ValueError("ready_after_s must be >= 0")
        self.ap.commander.ready_at = float(ready_after_s)
        if position_after_s < 0:
            raise ValueError("position_after_s must be >= 0")
        self.position_after_s = float(position_after_s)
        self.lockstep = lockstep
        self.setpoint_stamp_us = -1  # us, the newest setpoint stamp seen on the API link (-1: none yet)

    @property
    def t(self) -> float:
        """Simulated time since boot [s]."""
        return self.ap.t

    def add_port(self, port) -> None:
        self.ap.add_link(port)

    def deliver(self, port, data: bytes) -> int:
        """Parse and handle one datagram that arrived on ``port``; returns the number of valid messages."""
        if self.take_setpoint(port, data):
            return 1
        msgs = port.parse(data)
        self.handle(port, msgs)
        return len(msgs)

    def take_setpoint(self, port, data: bytes) -> bool:
        """The common datagram of an offboard flight, handled without a message object: one plain
        MAVLink 2 SET_ATTITUDE_TARGET on the API link, for us, answering a state already sent,
        that the autopilot takes as it is (``Personality.take_attitude_target_frame``). True when
        taken, with what :meth:`deliver` does for it done (the port's counts and record, the
        setpoint's stamp, the setpoint); False for anything else, with nothing done (then
        :meth:`deliver` it, which judges, applies and counts it as always)."""
        if port.name != "api" or self.setpoint_stamp_us < 0:  # the first setpoint re-phases: deliver's
            return False
        mav = port.mav
        if len(mav.buf) != mav.buf_index or not takes_plain(mav):  # decode_frame's
            return False
        ap = self.ap
        stamp = ap.personality.take_attitude_target_frame(ap, data)  # the frame, target, stamp, setpoint
        if stamp < 0:
            return False
        count_frame(port.mav, len(data))  # Port.parse's
        port.received += 1
        if port.recorder is not None:
            port.recorder("rx", data)
        self.setpoint_stamp_us = max(self.setpoint_stamp_us, stamp)  # note_setpoints'
        ap.commander.setpoint_arrived()  # the SET_ATTITUDE_TARGET handler's
        return True

    def handle(self, port, msgs) -> None:
        """Handle decoded messages that arrived on ``port``."""
        if port.name == "api":
            self.note_setpoints(msgs)
        for msg in msgs:
            try:
                self.ap.handle(msg, port)
            except Exception:  # a message that breaks a handler: log, go on
                self.ap.counters["bad_frame"] += 1
                log.exception("handling %s failed", msg.get_type())

    def note_setpoints(self, msgs) -> None:
        """Keep the newest setpoint stamp (SET_ATTITUDE_TARGET and SET_POSITION_TARGET_* ``time_boot_ms``,
        SET_ACTUATOR_CONTROL_TARGET ``time_usec``, in us) addressed to this vehicle; in lockstep the first
        one re-phases the streams."""
        for m in msgs:
            kind = m.get_type()
            if kind in _MS_STAMPED:
                stamp = int(m.time_boot_ms) * 1000
            elif kind == "SET_ACTUATOR_CONTROL_TARGET":
                stamp = int(m.time_usec)
            else:
                continue
            if m.target_system not in (0, self.ap.sysid) or stamp > self.ap.t_us:
                continue  # not ours, or stamped in our future: not an answer to a state we sent
            if self.setpoint_stamp_us < 0 and self.lockstep:
                for port in self.ap.links:
                    port.streams.rephase(stamp * 1e-6)
            self.setpoint_stamp_us = max(self.setpoint_stamp_us, stamp)

    def answered(self, t_us: int) -> bool:
        """Has a setpoint stamped with the state sample of ``t_us`` (to the millisecond) come in?"""
        return self.setpoint_stamp_us >= t_us // 1000 * 1000

    def step(self, mcap=None) -> None:
        """One control period of simulated time, then the telemetry due on every port."""
        ap = self.ap
        ap.tick(self.dt_c)
        self.sim.advance(self.dt_c, self.dt_p)
        ap.t_us += self.dt_c_us
        if not self.sim.finite():
            log.error("non-finite state at t = %.3f s: resetting the vehicle on the ground", ap.t)
            ap.commander.armed = False
            self.sim.reset((0.0, 0.0, 0.0))
        t = ap.t
        for port in ap.links:
            lead = port.with_sample
            if lead is not None and lead.sample_us != ap.t_us and lead.rates.get(lead.sample_name(), 0.0) > 0.0:
                continue  # its streams wait for the lead's next state sample (the lead comes first), if one streams
            names = port.due(t)
            if not names:
                continue
            sample = port.sample_name()
            if sample in names:  # the state sample goes last: a client answers it with all of the step read
                names.remove(sample)
                names.append(sample)
                port.sample_us = ap.t_us
            for name in names:
                if name in LOCAL_POSITION_STREAMS and t < self.position_after_s:
                    continue  # no estimate of the position yet
                packer = PACKERS.get(name)
                buf = packer(ap, port.mav) if packer is not None else None
                if buf is not None:  # framed straight from the state (the state sample)
                    port.send_packed(buf)
                else:
                    port.send(ap.message(name))
        if mcap is not None and t >= self._mcap_next:
            self._mcap_next += 0.01
            self.record(mcap)

    def record(self, mcap) -> None:
        """The ground truth and the applied setpoint into an :class:`~offboard_vtol.logs.McapRecorder`."""
        ap, s = self.ap, self.sim
        t_ns = int(round(ap.t * 1e9))
        mcap.vehicle(t_ns, s.x, s.R)
        sp = ap.sp
        mcap.write(
            "/sim/state",
            "offboard_vtol.SimState",
            t_ns,
            {
                "t": ap.t,
                "mode": ap.mode_label(),
                "armed": ap.armed,
                "landed": bool(s.on_ground),
                "velocity": [float(a) for a in s.v],
                "omega": [float(a) for a in s.omega],
                "rotor_speeds": [float(a) for a in s.rotor_speeds],
                "clip_mask": int(s.clip_mask),
                "setpoint_kind": sp.kind,
                "setpoint_age": (ap.t - sp.t) if math.isfinite(sp.t) else None,
                "setpoint_f_c": [float(a) for a in sp.f_c],
                "setpoint_omega_p": [float(a) for a in sp.omega_p],
            },
            schema=SIM_STATE_SCHEMA,
        )

    def warm_up(self) -> None:
        """Run every compiled kernel once on scratch copies, so the first commands find them ready."""
        scratch = copy.deepcopy(self.sim)
        scratch.ground = True
        scratch.command_wrench(np.array([0.0, 0.0, 9.81]), np.zeros(3))
        scratch.command_rotors(np.full(scratch.n, 100.0))
        scratch.advance(self.dt_c, self.dt_p)
        scratch.acceleration()
        cmd = self.ap.commander
        cmd.ctrl.evaluate(0.0, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3))
        cmd.ctrl.update(0.0, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3), self.dt_c)
        cmd.ctrl.reset()
        g = scratch.nominal
        z3 = np.zeros(3)
        attitude_to_rotors(
            scratch.s, np.eye(3), z3, z3, z3, cmd.J, cmd.K_R, cmd.K_omega, g.A, g.omega_max,
            scratch.f_c, scratch.tau_c, scratch.w_cmd,
        )  # fmt: skip
        scratch.finite()
        for name in ENCODERS:
            self.ap.message(name)
        scratch_port = Port("warm-up", self.ap.sysid, self.ap.compid, {}, {})
        for packer in PACKERS.values():
            packer(self.ap, scratch_port.mav)
        # take_setpoint's kernel, on a scratch setpoint (it compiles whatever the payload)
        take_px4_attitude_frame(Setpoint(), bytes(12), 1, 1, 0, 0.0, self.ap.newtons_per_unit_frd, 1.0, True)
