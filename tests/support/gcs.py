"""A ground-station client on the API link of a lockstep simulator: pymavlink-like helpers in simulated time."""

from __future__ import annotations

import math

import numpy as np

from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink
from sim_bridge.lockstep import Lockstep


class Gcs:
    """Talks to ``harness``'s autopilot over the in-memory API link; every wait is in simulated seconds."""

    def __init__(self, harness: Lockstep):
        self.h = harness
        self.link = harness.link
        self.link.mav.srcComponent = 190
        self.mav = self.link.mav  # for message constructors' packing
        self.messages: dict = {}
        self.statustexts: list[str] = []
        self.counts: dict = {}
        self._periodic: list = []  # [period, next, fn]
        self.target = harness.ap.sysid

    # -- time
    def _take(self, msg) -> None:
        t = msg.get_type()
        self.messages[t] = msg
        self.counts[t] = self.counts.get(t, 0) + 1
        if t == "STATUSTEXT":
            self.statustexts.append(msg.text)

    def _run_periodic(self) -> None:
        now = self.h.now()
        for p in self._periodic:
            if now >= p[1] - 1e-9:
                p[1] = now + p[0]
                p[2](self)

    def every(self, period: float, fn) -> None:
        """Call ``fn(gcs)`` every ``period`` simulated seconds while time moves."""
        self._periodic.append([period, self.h.now(), fn])

    def stop_periodic(self) -> None:
        self._periodic.clear()

    def recv(self, type_=None, timeout: float = 5.0, cond=None):
        """The next message (of ``type_``, satisfying ``cond``) within ``timeout`` simulated seconds."""
        end = self.h.now() + timeout
        while self.h.now() < end:
            self._run_periodic()
            msg = self.link.recv(min(0.002, max(end - self.h.now(), 1e-6)))
            if msg is None:
                continue
            self._take(msg)
            if (type_ is None or msg.get_type() == type_) and (cond is None or cond(msg)):
                return msg
        return None

    def pump(self, seconds: float) -> None:
        """Let ``seconds`` of simulated time pass, keeping the newest message of each type."""
        self.recv("__never__", seconds)

    def wait_for(self, pred, timeout: float = 20.0) -> bool:
        end = self.h.now() + timeout
        while self.h.now() < end:
            if pred(self):
                return True
            self.pump(0.02)
        return bool(pred(self))

    def latest(self, type_, timeout: float = 5.0):
        self.pump(0.004)
        return self.messages.get(type_) or self.recv(type_, timeout)

    def saw_text(self, words: str, timeout: float = 5.0) -> bool:
        return self.wait_for(lambda g: any(words in t for t in g.statustexts), timeout)

    # -- sending
    def send(self, msg) -> None:
        self.link.send(msg)

    def command(self, cmd, *params, timeout: float = 3.0):
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        self.send(mavlink.MAVLink_command_long_message(self.target, 1, cmd, 0, *p))
        ack = self.recv("COMMAND_ACK", timeout, lambda a: a.command == cmd)
        assert ack is not None, f"no ack for {cmd}"
        return ack.result

    def attitude(self, q, thrust, mask=7, thrust_body=(0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0)):
        self.send(
            mavlink.MAVLink_set_attitude_target_message(
                0, self.target, 1, mask, list(q), *rates, thrust, tuple(thrust_body)
            )
        )


def q_level(yaw_enu=0.0):
    c, s = math.cos(yaw_enu), math.sin(yaw_enu)
    return list(frames.q_ned_frd_from_R_enu_flu(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])))


class AltitudeHold:
    """A minimal offboard client: level attitude, thrust from a PD loop on altitude, at 100 Hz."""

    def __init__(self, gcs: Gcs, n_z: float, mass: float = 1.0, thrust_max: float | None = None):
        self.g, self.n_z, self.mass = gcs, n_z, mass
        self.z_target = 1.0
        self.q = q_level()
        self.mask = 7
        self.thrust_max = thrust_max  # ArduCopter: thrust as a fraction of the maximum

    def send(self, g: Gcs) -> None:
        lp = g.messages.get("LOCAL_POSITION_NED")
        z, vz = (-lp.z, -lp.vz) if lp is not None else (0.0, 0.0)
        f = self.mass * (9.81 + 3.0 * (self.z_target - z) - 2.5 * vz)
        g.attitude(self.q, float(np.clip(f / (self.thrust_max or self.n_z), 0.0, 1.0)), self.mask)

    def start(self) -> AltitudeHold:
        self.g.every(0.01, self.send)
        return self
