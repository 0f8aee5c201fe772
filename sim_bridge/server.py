"""``vtol-sim serve``: the simulator as a PX4-like MAVLink autopilot over UDP.

The loop advances simulated time in control periods: receive and handle every
waiting message, run the autopilot (failsafes, modes, control, allocation),
integrate the plant with RK4, send the telemetry that is due on each link, and
sleep until the wall clock has caught up with ``t_sim / speed_factor``. Every
timestamp sent is simulated time, so a client that follows the autopilot's
clock works at any speed factor.

Links (PX4 SITL, ``px4-rc.mavlink``): API ``127.0.0.1:14580+N -> 127.0.0.1:14540+N``
(onboard stream rates), GCS ``127.0.0.1:18570+N -> 127.0.0.1:14550`` (normal
rates); system id ``1+N``, component 1. SIGINT/SIGTERM stop the loop cleanly.
"""
from __future__ import annotations

import logging
import math

import numpy as np
import select
import signal
import time
from pathlib import Path

from offboard_vtol.config import load_gains

from .autopilot import NORMAL_RATES, ONBOARD_RATES, Autopilot
from .link import UdpLink
from .settings import SimSettings
from .vehicle import Hexacopter

log = logging.getLogger("vtol-sim")

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_ONBOARD_GAINS = ROOT / "configs" / "controllers" / "onboard.yaml"

__all__ = ["SimServer", "DEFAULT_ONBOARD_GAINS", "SIM_STATE_SCHEMA"]

SIM_STATE_SCHEMA = {
    "title": "offboard_vtol.SimState", "type": "object",
    "description": "The simulator's ground truth and the setpoint it applies (ENU/FLU, SI units)",
    "properties": {"t": {"type": "number"}, "mode": {"type": "string"}, "armed": {"type": "boolean"},
                   "landed": {"type": "boolean"}, "velocity": {"type": "array"}, "omega": {"type": "array"},
                   "rotor_speeds": {"type": "array"}, "clip_mask": {"type": "integer"},
                   "setpoint_kind": {"type": "string"}, "setpoint_age": {"type": ["number", "null"]},
                   "setpoint_f_c": {"type": "array"}, "setpoint_omega_p": {"type": "array"}}}


class SimServer:
    def __init__(self, vehicle, instance: int = 0, speed_factor: float = 1.0, home=(47.397742, 8.545594, 488.0),
                 physics_rate_hz: float = 1000.0, control_rate_hz: float = 500.0, onboard_gains=None,
                 settings: SimSettings | None = None, host: str = "127.0.0.1", recorder=None, mcap=None):
        if speed_factor <= 0:
            raise ValueError("speed factor must be > 0")
        n = int(round(physics_rate_hz / control_rate_hz))
        if n < 1 or abs(n * control_rate_hz - physics_rate_hz) > 1e-6:
            raise ValueError("the control rate must divide the physics rate")
        self.instance = instance
        self.speed = float(speed_factor)
        self.dt_c = 1.0 / control_rate_hz
        self.dt_p = 1.0 / physics_rate_hz
        self.sim = Hexacopter(vehicle, settings or SimSettings(physics_rate_hz=physics_rate_hz,
                                                               controller_rate_hz=control_rate_hz))
        self.sim.ground = True
        self.sim.reset((0.0, 0.0, 0.0), psi=0.0)
        gains = onboard_gains or load_gains(DEFAULT_ONBOARD_GAINS)
        self.ap = Autopilot(self.sim, gains, instance=instance, home=home)
        sysid = self.ap.sysid
        self.api = UdpLink("api", (host, 14580 + instance), ("127.0.0.1", 14540 + instance if instance <= 9 else 14549),
                           sysid, 1, ONBOARD_RATES, self.ap.counters, recorder, lambda: self.ap.t)
        self.gcs = UdpLink("gcs", (host, 18570 + instance), ("127.0.0.1", 14550), sysid, 1, NORMAL_RATES,
                           self.ap.counters, recorder, lambda: self.ap.t)
        self.ap.add_link(self.api)
        self.ap.add_link(self.gcs)
        self._stop = False
        self._last_counters = None
        self.mcap = mcap                   # an McapRecorder for the ground truth, or None
        self._mcap_next = 0.0
        self._warm_up()

    def _warm_up(self) -> None:
        """Run every compiled kernel once on a scratch copy, so the first commands find them ready."""
        import copy

        from offboard_vtol.attitude import torque

        scratch = copy.deepcopy(self.sim)
        scratch.ground = True
        scratch.command_wrench(np.array([0.0, 0.0, 9.81]), np.zeros(3))
        scratch.command_rotors(np.full(scratch.n, 100.0))
        scratch.advance(self.dt_c, self.dt_p)
        scratch.acceleration()
        ap = self.ap
        ap.ctrl.evaluate(0.0, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3))
        ap.ctrl.update(0.0, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3), self.dt_c)
        ap.ctrl.reset()
        torque(np.eye(3), np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), ap.J, ap.K_R, ap.K_omega)
        for name in ap.links[0].rates:
            ap.message(name)

    def ports_line(self) -> str:
        return (f"vtol-sim serve: instance {self.instance} sysid {self.ap.sysid} vehicle {self.sim.vehicle.name}: "
                f"API udp {self.api.local[0]}:{self.api.local[1]} -> {self.api.remote[0]}:{self.api.remote[1]}, "
                f"GCS udp {self.gcs.local[0]}:{self.gcs.local[1]} -> {self.gcs.remote[0]}:{self.gcs.remote[1]}, "
                f"speed x{self.speed:g}, physics {1 / self.dt_p:g} Hz, control {1 / self.dt_c:g} Hz")

    def stop(self, *_):
        self._stop = True

    def install_signal_handlers(self) -> None:
        signal.signal(signal.SIGINT, self.stop)
        signal.signal(signal.SIGTERM, self.stop)

    def poll(self) -> None:
        """Receive and handle every waiting message (time does not move)."""
        ap = self.ap
        for link in (self.api, self.gcs):
            for msg in link.receive():
                try:
                    ap.handle(msg, link)
                except Exception:                        # a message that breaks a handler: log, go on
                    ap.counters["bad_frame"] += 1
                    log.exception("handling %s failed", msg.get_type())

    def step(self) -> None:
        """One control period of simulated time."""
        ap = self.ap
        self.poll()
        ap.tick(self.dt_c)
        self.sim.advance(self.dt_c, self.dt_p)
        ap.t += self.dt_c
        for link in (self.api, self.gcs):
            for name in link.due(ap.t):
                link.send(ap.message(name))
        if self.mcap is not None and ap.t >= self._mcap_next:
            self._mcap_next += 0.01
            self._record(ap)

    def _record(self, ap) -> None:
        t_ns = int(round(ap.t * 1e9))
        s = self.sim
        self.mcap.vehicle(t_ns, s.x, s.R)
        sp = ap.sp
        self.mcap.write("/sim/state", "offboard_vtol.SimState", t_ns, {
            "t": ap.t, "mode": ap.mode.label, "armed": ap.armed, "landed": bool(s.on_ground),
            "velocity": [float(a) for a in s.v], "omega": [float(a) for a in s.omega],
            "rotor_speeds": [float(a) for a in s.rotor_speeds], "clip_mask": int(s.clip_mask),
            "setpoint_kind": sp.kind, "setpoint_age": (ap.t - sp.t) if math.isfinite(sp.t) else None,
            "setpoint_f_c": [float(a) for a in sp.f_c], "setpoint_omega_p": [float(a) for a in sp.omega_p]},
            schema=SIM_STATE_SCHEMA)

    def run(self, duration: float | None = None) -> None:
        """Serve until stopped (or ``duration`` seconds of simulated time)."""
        wall0 = time.monotonic()
        t0 = self.ap.t
        next_report = 10.0
        socks = [self.api.sock, self.gcs.sock]
        while not self._stop:
            if duration is not None and self.ap.t - t0 >= duration:
                break
            self.step()
            if not math.isfinite(self.sim.s.sum()):
                log.error("non-finite state at t = %.3f s: resetting the vehicle on the ground", self.ap.t)
                self.ap.armed = False
                self.sim.reset((0.0, 0.0, 0.0))
            if self.ap.t >= next_report:
                next_report += 10.0
                self._report()
            # pace: wall time follows t_sim / speed; wake early for incoming packets
            target = wall0 + (self.ap.t - t0) / self.speed
            while True:
                now = time.monotonic()
                if now >= target or self._stop:
                    break
                try:
                    r, _, _ = select.select(socks, [], [], target - now)
                except InterruptedError:
                    continue
                if r:
                    self.poll()
        self._report(final=True)

    def _report(self, final: bool = False) -> None:
        c = dict(self.ap.counters)
        if final or c != self._last_counters:
            log.info("t = %.1f s: %s", self.ap.t, self.ap.counters_text())
            self._last_counters = c

    def close(self) -> None:
        self.api.close()
        self.gcs.close()
