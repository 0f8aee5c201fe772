"""``vtol-sim serve``: the simulated vehicle as a PX4-like (or ArduCopter-like) MAVLink autopilot over UDP.

The loop advances simulated time in control periods: receive and handle every
waiting datagram, step the :class:`~sim_bridge.instance.SimInstance` (autopilot,
RK4, telemetry), and sleep until the wall clock has caught up with
``t_sim / speed_factor``. Every timestamp sent is simulated time, so a client that
follows the autopilot's clock works at any speed factor.

Links (PX4 SITL, ``px4-rc.mavlink``): API ``127.0.0.1:14580+N -> 127.0.0.1:14540+N``
(14549 above N = 9; onboard stream rates), GCS ``127.0.0.1:18570+N -> 127.0.0.1:14550``
(normal rates); system id ``1+N``, component 1. SIGINT/SIGTERM stop the loop cleanly.
"""

from __future__ import annotations

import logging
import select
import signal
import time

from ..instance import SimInstance
from .udp import UdpLink

log = logging.getLogger("vtol-sim")

__all__ = ["SimServer", "api_remote_port"]


def api_remote_port(instance: int) -> int:
    """Where PX4 SITL instance N sends its API link: 14540 + N, 14549 above 9."""
    return 14540 + instance if instance <= 9 else 14549


class SimServer:
    def __init__(self, vehicle, speed_factor: float = 1.0, host: str = "127.0.0.1", recorder=None, mcap=None, **sim):
        """``sim``: the keyword arguments of :class:`~sim_bridge.instance.SimInstance` (instance, personality, ...)."""
        if speed_factor <= 0:
            raise ValueError("speed factor must be > 0")
        self.speed = float(speed_factor)
        self.core = SimInstance(vehicle, wall_epoch=time.time(), **sim)
        self.sim, self.ap = self.core.sim, self.core.ap
        self.instance = instance = self.ap.instance
        personality = self.ap.personality
        pers, sysid = personality, self.core.ap.sysid

        def clock():
            return self.ap.t

        self.api = UdpLink(
            "api",
            (host, 14580 + instance),
            ("127.0.0.1", api_remote_port(instance)),
            sysid,
            1,
            pers.onboard_rates,
            self.ap.counters,
            recorder,
            clock,
        )
        self.gcs = UdpLink(
            "gcs",
            (host, 18570 + instance),
            ("127.0.0.1", 14550),
            sysid,
            1,
            pers.normal_rates,
            self.ap.counters,
            recorder,
            clock,
        )
        self.core.add_port(self.api)
        self.core.add_port(self.gcs)
        self._stop = False
        self._last_counters: dict | None = None
        self.mcap = mcap  # an McapRecorder for the ground truth, or None
        self.core.warm_up()

    @property
    def dt_c(self) -> float:
        return self.core.dt_c

    @property
    def dt_p(self) -> float:
        return self.core.dt_p

    def ports_line(self) -> str:
        return (
            f"vtol-sim serve: instance {self.instance} sysid {self.ap.sysid} vehicle {self.sim.vehicle.name} "
            f"autopilot {self.ap.personality.name}: "
            f"API udp {self.api.local[0]}:{self.api.local[1]} -> {self.api.remote[0]}:{self.api.remote[1]}, "
            f"GCS udp {self.gcs.local[0]}:{self.gcs.local[1]} -> {self.gcs.remote[0]}:{self.gcs.remote[1]}, "
            f"speed x{self.speed:g}, physics {1 / self.dt_p:g} Hz, control {1 / self.dt_c:g} Hz"
        )

    def stop(self, *_):
        self._stop = True

    def install_signal_handlers(self) -> None:
        signal.signal(signal.SIGINT, self.stop)
        signal.signal(signal.SIGTERM, self.stop)

    def poll(self) -> None:
        """Receive and handle every waiting datagram (time does not move)."""
        for link in (self.api, self.gcs):
            for data, addr in link.datagrams():
                msgs = link.parse(data)
                if msgs:
                    link.adopt(addr)  # before handling: the answers go to this peer
                    self.core.handle(link, msgs)

    def step(self) -> None:
        """One control period of simulated time."""
        self.poll()
        self.core.step(self.mcap)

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
