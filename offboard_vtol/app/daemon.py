"""``offboard-vtol fly``: the flight of :mod:`~offboard_vtol.app.flight` on a real link, with files and signals.

The daemon wires the parts that touch the outside world: the MAVLink connection
(:mod:`offboard_vtol.link.connection`, a pymavlink URL), the wall clock, Ctrl-C
(SIGINT: Hold on PX4, Land on ArduPilot, exit 130), and the flight's files in
``--log-dir`` (default ``out/flights/<scenario>-<time>/``): ``flight.tlog`` (every frame
sent and received), ``flight.mcap``, ``timeseries.csv``, ``summary.json``, ``figures/``.
"""

from __future__ import annotations

import logging
import signal
import time
from pathlib import Path

from ..link.connection import open_connection
from ..logs.mcapfile import McapRecorder
from ..logs.record import FlightLogger, write_outputs
from ..logs.tlog import TlogWriter
from .flight import preflight, run
from .options import FlyOptions
from .session import Session
from .status import Abort, ExitStatus

log = logging.getLogger("offboard-vtol")

__all__ = ["Daemon", "FlyOptions", "ExitStatus", "Abort", "MCAP_DT"]

MCAP_DT = 0.02  # s of autopilot time between MCAP samples (50 Hz; the CSV keeps a row per 10 ms).
# Writing MCAP costs about 0.1 ms of CPU a sample, which matters at 20x real time.


class Daemon:
    def __init__(self, sc, opts: FlyOptions):
        self.sc, self.opts = sc, opts
        self.log_dir = (
            Path(opts.log_dir)
            if opts.log_dir
            else (Path("out") / "flights" / f"{sc.name}-{time.strftime('%Y%m%d-%H%M%S')}")
        )
        T = sc.duration if opts.duration is None else float(opts.duration)
        traj = sc.build_trajectory(sc.fly.offset)
        self.logger = FlightLogger(
            traj, sc.vehicle.rotors.count, T, sc.g, mcap_dt=MCAP_DT, defer_mcap=True, defer_rows=True
        )
        self.session = Session(sc, opts, None, time.monotonic, self.logger)
        self.summary: dict | None = None

    def run(self) -> ExitStatus:
        s, o = self.session, self.opts
        try:
            preflight(s)
        except Abort as a:
            print(f"offboard-vtol: {a.reason}")
            return a.status
        self.log_dir.mkdir(parents=True, exist_ok=True)
        tlog_path, mcap_path = self.log_dir / "flight.tlog", self.log_dir / "flight.mcap"
        live = None
        if o.live_port is not None:
            from ..logs.live import LiveUnavailable, LiveView

            try:
                live = LiveView(o.live_port)
            except LiveUnavailable as e:
                print(f"offboard-vtol: {e}")
                return ExitStatus.CONFIG
            print(f"live view: {live.url} (Foxglove: Open connection; layout docs/foxglove-layout.json)", flush=True)
        self.logger.mcap = McapRecorder(
            mcap_path,
            source="offboard-vtol fly",
            files=[p for p in (self.sc.source, self.sc.vehicle.source, self.sc.gains.source) if p],
            extra_metadata={"scenario": self.sc.name, "connect": o.connect, "mode": o.mode, "offset_m": list(s.offset)},
            live=live,
        )
        tlog = TlogWriter(tlog_path)
        s.warm_up()
        old = signal.signal(signal.SIGINT, self._on_sigint)
        wall0 = time.perf_counter()
        try:
            try:
                s.link = open_connection(
                    o.connect,
                    o.baud,
                    source_system=o.source_system or 255,
                    source_component=o.source_component,
                    recorder=tlog.write,
                    signing=o.signing,
                    busy_poll_s=o.busy_poll_us * 1e-6,
                )
            except Exception as e:  # a serial device that is not there, a port in use
                status, reason = ExitStatus.CONFIG, f"cannot open {o.connect}: {type(e).__name__}: {e}"
                print(f"offboard-vtol: {reason}")
            else:
                status, reason = run(s)
        finally:
            signal.signal(signal.SIGINT, old)
            s.write_path()  # the reference path, now that no setpoint waits for it
            self.logger.write_deferred()  # the MCAP writes still waiting for a control cycle
            self.logger.mcap.close()
            if live is not None:
                live.close()
            self._write(status, reason, time.perf_counter() - wall0)
            if s.link is not None:
                s.link.record_received()  # the frames that came in after the last one sent
            tlog.close()
            if s.link is not None:
                s.link.close()
            if s.identified:
                print(f"wrote {mcap_path}")
                print(f"wrote {tlog_path}")
            else:  # no autopilot was heard: nothing to keep (the tlog would hold only our heartbeats)
                for p in (mcap_path, tlog_path):
                    p.unlink(missing_ok=True)
                try:
                    self.log_dir.rmdir()
                except OSError:
                    pass  # not empty: files of the user's own
                print("offboard-vtol: no autopilot was heard: no logs kept")
        if status in (ExitStatus.OK, ExitStatus.DEGRADED):
            word = "complete" if status is ExitStatus.OK else "DEGRADED (exit 6; the reasons are in the summary)"
            figs = f", figures {self.log_dir / 'figures'}" if o.figures else ""
            print(f"offboard-vtol: flight {word}; log {tlog_path}, summary {self.log_dir / 'summary.json'}{figs}")
        return status

    def _on_sigint(self, *_) -> None:
        self.session.interrupted = True

    def _write(self, status: ExitStatus, reason: str, wall_s: float) -> None:
        rec = self.session.record(status, reason, wall_s)
        if rec is None:
            return
        summary, written, _ = write_outputs(self.sc, rec, self.log_dir, figures=self.opts.figures)
        self.summary = summary
        for p in written:
            print(f"wrote {p}")
