"""``vtol-sim hil``: the plant served to a PX4 SITL process over PX4's simulator interface (TCP).

PX4's ``simulator_mavlink`` (v1.14/v1.15, started by ``px4-rc.simulator`` as
``simulator_mavlink start -c 4560+N``) is the TCP *client*: it connects to 127.0.0.1:4560+N,
sends a HEARTBEAT and SET_MESSAGE_INTERVAL(HIL_STATE_QUATERNION), and then runs in lockstep:
its clock is the ``time_usec`` of each HIL_SENSOR (id 0), and after the modules of that
instant have run (``px4_lockstep_wait_for_components``) it answers with one
HIL_ACTUATOR_CONTROLS. This server listens on that port, accepts PX4 and loops: send what is
due at ``t`` (:meth:`~sim_bridge.hil.HilVehicle.outputs`, HIL_SENSOR last), take PX4's answer,
integrate one period, again.

- ``lockstep=True``: once PX4 has answered at all (its first HIL_ACTUATOR_CONTROLS, whichever
  sample it answers: a booting PX4 answers disarmed, so the plant has not moved yet), every step
  waits for its answer to the HIL_SENSOR just sent: the HIL_ACTUATOR_CONTROLS stamped with that sample's ``time_usec``
  (PX4 stamps it with its clock, which is that sample's time), ``step_timeout`` wall seconds at
  most (a miss is counted and the step goes on with the last commands). So a run is the same
  whatever the machine's load, and as fast as the two processes allow. Before that (PX4
  booting) it runs at the speed factor.
- ``lockstep=False``: the speed factor paces every step; PX4's answers apply when they come.

PX4 closing the connection (or dying) ends :meth:`HilServer.run` with its reason; SIGINT and
SIGTERM stop it cleanly. Malformed bytes are counted and dropped.
"""

from __future__ import annotations

import errno
import logging
import select
import signal
import socket
import time

from offboard_vtol.link.dialect import drop_reason, mavlink, pack_frame

log = logging.getLogger("vtol-sim")

__all__ = ["HilServer", "hil_port"]


def hil_port(instance: int) -> int:
    """PX4 SITL instance N's simulator port: TCP 4560 + N."""
    return 4560 + instance


class HilServer:
    def __init__(
        self,
        core,
        instance: int = 0,
        host: str = "127.0.0.1",
        lockstep: bool = True,
        speed_factor: float = 1.0,
        step_timeout: float = 1.0,
        mcap=None,
        recorder=None,
        max_speed: float | None = None,
    ):
        """``speed_factor`` paces the run without lockstep (and before PX4 answers); ``max_speed``
        caps a lockstep run at that many times real time (None: as fast as PX4 answers)."""
        if speed_factor <= 0:
            raise ValueError("speed factor must be > 0")
        if step_timeout <= 0:
            raise ValueError("step timeout must be > 0")
        if max_speed is not None and max_speed <= 0:
            raise ValueError("speed factor must be > 0")
        self.max_speed = max_speed
        self.core = core
        self.instance = instance
        self.lockstep = lockstep
        self.speed = float(speed_factor)
        self.step_timeout = float(step_timeout)
        self.mcap = mcap
        self.recorder = recorder  # callable(direction, bytes) or None (a tlog)
        self.local = (host, hil_port(instance))
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.listener.bind(self.local)
        self.listener.listen(1)
        self.conn: socket.socket | None = None
        self.peer = None
        self.mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=mavlink.MAV_COMP_ID_USER1)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self._stop = False
        self.steps = 0
        self.locked_at_us: int | None = None  # PX4's first answer: lockstep from here
        self.waits = 0
        self.timeouts = 0
        self.wall_s = 0.0  # wall time of run()
        self._lock_wall0 = 0.0  # wall clock and simulated time when lockstep began
        self._lock_t0_us = 0
        self._wall_end: float | None = None  # the wall clock when run() ended
        self._mcap_next_us = 0

    # ------------------------------------------------------------------ control
    def stop(self, *_):
        self._stop = True

    @property
    def stopped(self) -> bool:
        """A signal (or :meth:`stop`) asked the server to end."""
        return self._stop

    def install_signal_handlers(self) -> None:
        signal.signal(signal.SIGINT, self.stop)
        signal.signal(signal.SIGTERM, self.stop)

    def ports_line(self, vehicle_name: str) -> str:
        mode = f"speed x{self.speed:g}"
        if self.lockstep:
            mode = "lockstep" + (f", at most x{self.max_speed:g}" if self.max_speed else "")
        return (
            f"vtol-sim hil: instance {self.instance} vehicle {vehicle_name}: waiting for PX4 on tcp "
            f"{self.local[0]}:{self.local[1]} ({mode}, sensors {1 / self.core.dt:g} Hz, physics "
            f"{1 / self.core.dt_p:g} Hz)"
        )

    @property
    def rtf(self) -> float:
        """Real-time factor in lockstep: simulated seconds per wall second (0 before)."""
        if self.locked_at_us is None:
            return 0.0
        wall = (self._wall_end if self._wall_end is not None else time.monotonic()) - self._lock_wall0
        return (self.core.t_us - self._lock_t0_us) * 1e-6 / wall if wall > 0 else 0.0

    # ------------------------------------------------------------------ transport
    def accept(self, timeout: float | None = None) -> bool:
        """Wait for PX4 to connect (``timeout`` wall seconds, None: until stopped)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not self._stop:
            wait = 0.2 if deadline is None else max(0.0, min(0.2, deadline - time.monotonic()))
            try:
                r, _, _ = select.select([self.listener], [], [], wait)
            except InterruptedError:
                continue
            if r:
                conn, peer = self.listener.accept()
                conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                conn.setblocking(False)
                self.conn, self.peer = conn, peer
                log.info("PX4 connected from %s:%d", peer[0], peer[1])
                return True
            if deadline is not None and time.monotonic() >= deadline:
                return False
        return False

    def _send(self, msgs) -> None:
        assert self.conn is not None
        chunks = []
        for m in msgs:
            buf = pack_frame(self.mav, m)
            if buf is None:
                continue
            chunks.append(buf)
            if self.recorder is not None:
                self.recorder("tx", buf)
        data = b"".join(chunks)
        view = memoryview(data)
        while view:
            try:
                n = self.conn.send(view)
            except BlockingIOError:
                select.select([], [self.conn], [], 1.0)
                continue
            view = view[n:]

    def _receive(self) -> None:
        """Read and handle everything waiting; raises ConnectionError when PX4 has gone."""
        assert self.conn is not None
        while True:
            try:
                data = self.conn.recv(65536)
            except BlockingIOError:
                return
            except OSError as e:
                if e.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
                    return
                raise ConnectionError(str(e)) from e
            if not data:
                raise ConnectionError("PX4 closed the connection")
            try:
                msgs = self.parser.parse_buffer(data) or []
            except Exception:
                self.core.counters["bad_frame"] += 1
                msgs = []
            replies = []
            for m in msgs:
                why = drop_reason(m)
                if why is not None:
                    self.core.counters[why or "bad_frame"] += 1
                    continue
                if self.recorder is not None:
                    self.recorder("rx", m.get_msgbuf())
                try:
                    replies.extend(self.core.handle(m))
                except Exception:
                    self.core.counters["bad_frame"] += 1
                    log.exception("handling %s failed", m.get_type())
            if replies:
                self._send(replies)

    def _wait_readable(self, timeout: float) -> None:
        assert self.conn is not None
        try:
            select.select([self.conn], [], [], max(0.0, timeout))
        except InterruptedError:
            pass

    # ------------------------------------------------------------------ the loop
    def run(self, duration: float | None = None) -> str:
        """Serve the connected PX4 until stopped, ``duration`` simulated seconds, or PX4 leaves.
        Returns why it ended (one line)."""
        core = self.core
        t_start = core.t_us
        wall_start = time.monotonic()
        wall0, t0_us = wall_start, core.t_us
        next_report_us = core.t_us + 10_000_000
        self._wall_end = None
        try:
            while not self._stop:
                if duration is not None and (core.t_us - t_start) * 1e-6 >= duration:
                    return f"stopped after {duration:g} s of simulated time"
                self._send(core.outputs())
                stamp = core.t_us  # PX4 answers this HIL_SENSOR with HIL_ACTUATOR_CONTROLS stamped the same
                if self.lockstep and self.locked_at_us is not None:
                    self.waits += 1
                    deadline = time.monotonic() + self.step_timeout
                    while core.answered_us < stamp and not self._stop:
                        self._receive()
                        if core.answered_us >= stamp:
                            break
                        left = deadline - time.monotonic()
                        if left <= 0.0:
                            self.timeouts += 1
                            log.warning(
                                "t = %.3f s: no HIL_ACTUATOR_CONTROLS within %g s; going on with the last commands",
                                core.t,
                                self.step_timeout,
                            )
                            break
                        self._wait_readable(left)
                    if self.max_speed is not None:  # capped: never ahead of max_speed x real time
                        ahead = (
                            self._lock_wall0 + (core.t_us - self._lock_t0_us) * 1e-6 / self.max_speed - time.monotonic()
                        )
                        if ahead > 0.0:
                            time.sleep(ahead)
                else:
                    target = wall0 + (core.t_us - t0_us) * 1e-6 / self.speed
                    while not self._stop:
                        self._receive()
                        left = target - time.monotonic()
                        if left <= 0.0:
                            break
                        self._wait_readable(left)
                    if self.lockstep and core.answered_us >= 0 and self.locked_at_us is None:
                        self.locked_at_us = core.t_us
                        self._lock_wall0, self._lock_t0_us = time.monotonic(), core.t_us
                        log.info("t = %.3f s: PX4 answers: lockstep from here", core.t)
                core.step()
                self.steps += 1
                if self.mcap is not None and core.t_us >= self._mcap_next_us:
                    self._mcap_next_us += 10_000  # 100 Hz on average
                    core.record(self.mcap)
                if core.t_us >= next_report_us:
                    next_report_us += 10_000_000
                    s = core.sim
                    log.info(
                        "t = %.1f s: %s, z %.2f m, real-time factor %.1f",
                        core.t,
                        "armed" if core.armed else "disarmed",
                        s.x[2],
                        self.rtf,
                    )
            return "stopped (signal)"
        except ConnectionError as e:
            return f"PX4 disconnected at t = {core.t:.3f} s ({e})"
        finally:
            self._wall_end = time.monotonic()
            self.wall_s = self._wall_end - wall_start

    def close(self) -> None:
        if self.conn is not None:
            try:
                self.conn.close()
            except OSError:
                pass
        self.listener.close()
