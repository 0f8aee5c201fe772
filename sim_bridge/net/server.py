"""``vtol-sim serve``: the simulated vehicle as a PX4-like (or ArduCopter-like) MAVLink autopilot over UDP.

The loop advances simulated time in control periods: receive and handle every
waiting datagram, step the :class:`~sim_bridge.instance.SimInstance` (autopilot,
RK4, telemetry), and sleep until the wall clock has caught up with
``t_sim / speed_factor``. Every timestamp sent is simulated time, so a client that
follows the autopilot's clock works at any speed factor.

Lockstep (``lockstep=True``, ``vtol-sim serve --lockstep``): while a client streams
setpoints on the API link, the loop does not pace; after each step that sent a state
sample (ODOMETRY, or ATTITUDE_QUATERNION where no ODOMETRY streams; always the last
message of its step), it waits for the setpoint stamped with that sample's time
(SET_ATTITUDE_TARGET ``time_boot_ms``, SET_ACTUATOR_CONTROL_TARGET ``time_usec``)
before the next step, so the setpoint answering the state at ``t`` acts from ``t`` on,
as in :mod:`sim_bridge.lockstep`, whatever the machine's load (and the GCS link's telemetry
goes out only right after the API link's state samples, while the client computes: see
:attr:`SimServer.engaged`). A setpoint that does
not come within ``lockstep_timeout`` wall seconds is counted, and the loop runs free
(paced by the speed factor) until setpoints come again. While it waits, the loop polls its
sockets without blocking for up to ``busy_poll_s`` (``--busy-poll-us``) before it sleeps in
``select``: a process woken from ``select`` on loopback costs tens of microseconds per message
on a virtual machine, a spinning one a few, and a period of lockstep is a strict alternation
of the two processes (``bench/hil.py``).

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
    def __init__(
        self,
        vehicle,
        speed_factor: float = 1.0,
        host: str = "127.0.0.1",
        recorder=None,
        mcap=None,
        lockstep: bool = False,
        lockstep_timeout: float = 0.5,
        busy_poll_s: float = 0.002,
        signing=None,
        api_remote: int | None = None,
        gcs_remote: int = 14550,
        **sim,
    ):
        """``sim``: the keyword arguments of :class:`~sim_bridge.instance.SimInstance` (instance, personality, ...);
        ``signing``: ``make(link_id, counters) -> Signing`` (:func:`offboard_vtol.cli.signing.signing_factory`)
        to sign both links (API link id 0, GCS link id 1), or None; ``api_remote``, ``gcs_remote``:
        the ports the links send to until a peer talks (default PX4's: 14540+N, 14549 above 9; 14550);
        ``busy_poll_s``: lockstep: wall seconds to poll without blocking for each setpoint before
        sleeping in ``select`` (0: sleep at once)."""
        if speed_factor <= 0:
            raise ValueError("speed factor must be > 0")
        if lockstep_timeout <= 0:
            raise ValueError("lockstep timeout must be > 0")
        if not 0.0 <= busy_poll_s <= lockstep_timeout:
            raise ValueError("busy poll must be >= 0 and not longer than the lockstep timeout")
        self.busy_poll_s = float(busy_poll_s)
        self.speed = float(speed_factor)
        self.lockstep = bool(lockstep)
        self.lockstep_timeout = float(lockstep_timeout)
        self._engaged = False
        self._sp_seen_us = -1  # the core's newest setpoint stamp at the last poll
        self.waits = 0  # state samples whose setpoint the loop waited for
        self.timeouts = 0  # ... and did not get in time
        self.core = SimInstance(vehicle, wall_epoch=time.time(), lockstep=self.lockstep, **sim)
        self.sim, self.ap = self.core.sim, self.core.ap
        self.instance = instance = self.ap.instance
        personality = self.ap.personality
        pers, sysid = personality, self.core.ap.sysid

        def clock():
            return self.ap.t

        self.api = UdpLink(
            "api",
            (host, 14580 + instance),
            ("127.0.0.1", api_remote if api_remote is not None else api_remote_port(instance)),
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
            ("127.0.0.1", gcs_remote),
            sysid,
            1,
            pers.normal_rates,
            self.ap.counters,
            recorder,
            clock,
        )
        loss_t = self.ap.params.get("COM_OF_LOSS_T")  # (index, Param) or None (ArduCopter)
        for link in (self.api, self.gcs):
            link.peer_timeout = (lambda: max(3.0, float(loss_t[1].value))) if loss_t is not None else (lambda: 3.0)
        self.signed = signing is not None
        if signing is not None:
            self.api.enable_signing(signing(0, self.ap.counters))
            self.gcs.enable_signing(signing(1, self.ap.counters))
        self.core.add_port(self.api)  # first: the GCS link's telemetry may wait for its state sample
        self.core.add_port(self.gcs)
        self._stop = False
        self._socks = [self.api.sock, self.gcs.sock]
        self._last_counters: dict | None = None
        self.mcap = mcap  # an McapRecorder for the ground truth, or None
        self.core.warm_up()

    @property
    def engaged(self) -> bool:
        """Lockstep: a client streams setpoints and the loop waits for them. While engaged, the GCS
        link's telemetry goes out only at the steps that send the API link's state sample, after it:
        a stream due between two samples waits for the next (one control period at 250 Hz), so the
        GCS link's messages are packed while the client computes its answer, not before the sample."""
        return self._engaged

    @engaged.setter
    def engaged(self, on: bool) -> None:
        self._engaged = on
        self.gcs.with_sample = self.api if on else None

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
            f"speed x{self.speed:g}{' (lockstep while setpoints stream)' if self.lockstep else ''}, "
            f"{'signed' if self.signed else 'unsigned'}, "
            f"physics {1 / self.dt_p:g} Hz, control {1 / self.dt_c:g} Hz"
        )

    def stop(self, *_):
        self._stop = True

    def install_signal_handlers(self) -> None:
        signal.signal(signal.SIGINT, self.stop)
        signal.signal(signal.SIGTERM, self.stop)

    def poll(self, ready=None, until_us: int | None = None) -> None:
        """Receive and handle every waiting datagram (time does not move). ``ready``: the links'
        sockets a ``select`` found readable (default: ask ``select`` without waiting, one system call
        for both links instead of a failing ``recvfrom`` on each). ``until_us`` (lockstep): stop
        reading a link at the datagram that answers the state sample of ``until_us``; what came after
        it waits in the socket for the next poll (the daemon sends its setpoint last in its cycle)."""
        if ready is None:
            try:
                ready, _, _ = select.select(self._socks, [], [], 0.0)
            except InterruptedError:
                ready = self._socks
        for link in (self.api, self.gcs):
            if link.sock not in ready:
                continue
            for data, addr in link.datagrams():
                if self._datagram(link, data, addr, until_us):
                    break
        self._note_setpoints()

    def _datagram(self, link, data: bytes, addr, until_us: int | None) -> bool:
        """One datagram of ``link`` from ``addr`` handled; True when it answered the state sample of
        ``until_us`` (lockstep: read no further)."""
        taken = self.core.take_setpoint(link, data)  # the common one, in a few steps
        if taken:
            link.adopt(addr)
        else:
            msgs = link.parse(data)
            if not msgs:
                return False
            link.adopt(addr)  # before handling: the answers go to this peer
            self.core.handle(link, msgs)
        return until_us is not None and self.core.answered(until_us)

    def _note_setpoints(self) -> None:
        """After datagrams were handled: lockstep engages at a setpoint that came since the last look."""
        if (
            self.lockstep
            and not self.engaged
            and self.core.setpoint_stamp_us >= 0
            and self._sp_seen_us != self.core.setpoint_stamp_us
        ):
            self.engaged = True
            log.info("t = %.3f s: lockstep: setpoints stream, each state sample waits for its answer", self.ap.t)
        self._sp_seen_us = self.core.setpoint_stamp_us

    def step(self, poll: bool = True) -> None:
        """One control period of simulated time; ``poll``: handle the waiting datagrams first (False
        right after :meth:`await_setpoint` polled until the answer came: nothing else is due then)."""
        if poll:
            self.poll()
        self.core.step(self.mcap)

    def await_setpoint(self, t_us: int) -> bool:
        """Lockstep: poll until the setpoint stamped with the state sample of ``t_us`` is in (True),
        or the timeout passes (False: the loop runs free)."""
        self.waits += 1
        deadline = time.monotonic() + self.lockstep_timeout
        socks = [self.api.sock, self.gcs.sock]
        while not self.core.answered(t_us) and not self._stop:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                self.timeouts += 1
                self.engaged = False
                log.info(
                    "t = %.3f s: lockstep: no setpoint for the state of t = %.3f s within %g s: running free",
                    self.ap.t,
                    t_us * 1e-6,
                    self.lockstep_timeout,
                )
                return False
            if self._spin(t_us, min(remaining, self.busy_poll_s)):
                continue  # answered (or stopped)
            try:
                r, _, _ = select.select(socks, [], [], max(0.0, deadline - time.monotonic()))
            except InterruptedError:
                continue
            if r:
                self.poll(r, until_us=t_us)
        return True

    def _spin(self, t_us: int, span_s: float) -> bool:
        """Lockstep's busy poll: read the API socket itself, without blocking, for up to ``span_s`` wall
        seconds, each datagram handled as :meth:`poll` handles it, the GCS socket looked at every 16th
        empty read; True once the state sample of ``t_us`` is answered (or the loop stops). The answer
        is in one system call after it lands, not a ``select`` and then a read."""
        if span_s <= 0.0:
            return False
        api, gcs = self.api, [self.gcs.sock]
        end = time.monotonic() + span_s
        empty = 0
        while not self._stop:
            got = api.read()
            if got is None:
                empty += 1
                if empty % 16 == 0:
                    try:
                        r, _, _ = select.select(gcs, [], [], 0.0)
                    except InterruptedError:
                        r = []
                    if r:
                        self.poll(r)  # a setpoint there answers nothing (the API link's only)
                    if time.monotonic() >= end:
                        return False
                continue
            data, addr = got
            answered = self._datagram(api, data, addr, t_us)
            self._note_setpoints()
            if answered:
                return True
        return True

    def run(self, duration: float | None = None) -> None:
        """Serve until stopped (or ``duration`` seconds of simulated time)."""
        t_start = self.ap.t
        wall0, t0 = time.monotonic(), self.ap.t  # the pacing's origin
        next_report = 10.0
        rephase = False
        socks = [self.api.sock, self.gcs.sock]
        answered = False  # the last step's state sample was answered: the sockets were just polled
        while not self._stop:
            if duration is not None and self.ap.t - t_start >= duration:
                break
            # in lockstep a step within the period (no state sample before it) does not poll: the client
            # waits for the next sample then; what else came is read while that sample awaits its answer
            self.step(poll=not answered and not (self.engaged and self.api.sample_us != self.ap.t_us))
            answered = False
            if self.ap.t >= next_report:
                next_report += 10.0
                self._report()
            if self.engaged and self.api.sample_us == self.ap.t_us:
                answered = self.await_setpoint(self.ap.t_us)
            if self.engaged and (self.api.sample_us != self.ap.t_us or answered):
                rephase = True  # the steps in lockstep ran at the client's pace
                continue
            if rephase:  # running free again: pace from here
                wall0, t0, rephase = time.monotonic(), self.ap.t, False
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
                    self.poll(r)
        self._report(final=True)

    def _report(self, final: bool = False) -> None:
        for link in (self.api, self.gcs):  # the signing timestamps, kept for a restart
            if link.signing is not None:
                link.signing.save()
        c = dict(self.ap.counters)
        if final or c != self._last_counters:
            log.info("t = %.1f s: %s", self.ap.t, self.ap.counters_text())
            self._last_counters = c

    def close(self) -> None:
        self.api.close()
        self.gcs.close()
