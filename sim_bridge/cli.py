"""``vtol-sim``: the bundled simulator.

``vtol-sim run SCENARIO.yaml [--out DIR]`` flies a scenario in process and writes
``timeseries.csv``, ``summary.json`` and ``figures/*.png``.
``vtol-sim serve --vehicle VEHICLE.yaml [--instance N] [--speed-factor K] [--home LAT,LON,ALT]
[--autopilot px4|ardupilot] [--lockstep]`` serves MAVLink 2 over UDP like a PX4 (or ArduCopter) SITL instance.
``vtol-sim hil --vehicle VEHICLE.yaml [--instance N] [--speed-factor K | --lockstep] [--px4 BIN]``
serves the plant to a PX4 SITL process over PX4's simulator interface (TCP 4560+N);
``--print-params`` prints the PX4 airframe of the vehicle.
``vtol-sim campaign CAMPAIGN.yaml [-o DIR] [--scheduler tcp://HOST:PORT | --workers N] [--resume]``
flies many runs of one scenario with its knobs varied on Dask workers into ``runs.parquet``,
``summary.json``, ``replay/`` and ``figures/``.
Exit codes: 0 completed; 1 the run diverged, the scenario was refused by the
trackability check (use ``--force``), or PX4 disconnected; 2 a configuration error.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import time
from pathlib import Path

from offboard_vtol.cli import setup_logging, verbose_parent
from offboard_vtol.cli.signing import add_signing_arguments
from offboard_vtol.config import ConfigError, load_scenario
from offboard_vtol.config.limits import (
    MAX_BUSY_POLL_US,
    MAX_DURATION_S,
    MAX_INSTANCE,
    MAX_RATE_HZ,
    MAX_TIMEOUT_S,
    ranged,
)
from offboard_vtol.law.trackability import analyze

from .runner import run_scenario, write_outputs
from .settings import sim_settings

DURATION = ranged(float, 0.0, MAX_DURATION_S, lo_open=True)  # s
RATE = ranged(float, 0.0, MAX_RATE_HZ, lo_open=True)  # Hz
TIMEOUT = ranged(float, 0.0, MAX_TIMEOUT_S, lo_open=True)  # s
SPEED = ranged(float, 0.0, 1000.0, lo_open=True)  # times real time
INSTANCE = ranged(int, 0, MAX_INSTANCE)
PORT = ranged(int, 1, 65535)
SEED = ranged(int, 0, 2**63 - 1)

log = logging.getLogger("vtol-sim")


def _scenario_files(sc) -> list:
    return [p for p in (sc.source, sc.vehicle.source, sc.gains.source) if p]


def _cmd_reproduce(args) -> int:
    from .reproduce import reproduce

    out = Path(args.out)
    if args.update_docs:
        out = Path("docs") / "reproduction"
        if not out.is_dir():
            print("vtol-sim: --update-docs: run it from the project's checkout (no docs/reproduction here)",
                  file=sys.stderr)  # fmt: skip
            return 2
    print(f"vtol-sim reproduce: Simulations A and B (and B with the measured acceleration) into {out}", flush=True)
    print(reproduce(out))
    return 0


def _cmd_run(args) -> int:
    # Ctrl-C (or SIGTERM) from here on stops the run at the next step boundary (before the
    # first one if it comes while loading): what was flown is written, the MCAP closed, exit 130
    stop = {"signal": 0}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _run(args, stop)
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def _run(args, stop: dict) -> int:
    try:
        sc = load_scenario(args.scenario, check_prop2=False)
        st = sim_settings(
            sc,
            plant=args.plant,
            physics_rate_hz=args.physics_rate,
            controller_rate_hz=args.controller_rate,
            e_v_dot=args.e_v_dot,
            seed=args.seed,
        )
    except ConfigError as e:
        print(f"vtol-sim: {e}", file=sys.stderr)
        return 2
    rep = analyze(sc)
    if not rep.safe and not args.force:
        print(
            f"vtol-sim: {sc.source}: refused by the trackability check: {'; '.join(rep.problems)} "
            f"(see vtol-check {sc.source}; --force to run anyway)",
            file=sys.stderr,
        )
        return 1
    T = sc.duration if args.duration is None else args.duration
    out = Path(args.out) if args.out else Path("out") / sc.name
    print(
        f"vtol-sim run: scenario={sc.name} vehicle={sc.vehicle.name} planner={sc.planner} "
        f"plant={st.plant} physics={st.physics_rate_hz:g}Hz controller={st.controller_rate_hz:g}Hz "
        f"e_v_dot={st.e_v_dot} duration={T:g}s out={out}"
    )
    from offboard_vtol.logs.mcapfile import McapRecorder

    out.mkdir(parents=True, exist_ok=True)
    live = _live(args)
    rec = McapRecorder(
        out / "run.mcap",
        source="vtol-sim run",
        files=_scenario_files(sc),
        extra_metadata={"scenario": sc.name, "plant": st.plant},
        live=live,
    )
    pace = None
    if live is not None:  # held to the wall clock (x --live-speed) so the view shows the flight as flown
        clock: list[float] = []  # the wall clock at t = 0
        k = float(args.live_speed)

        def pace(t: float) -> None:
            now = time.monotonic()
            if not clock or t / k - (now - clock[0]) < -0.25:
                # the first step, or a stall (the kernels compiling on a cold cache): pace from here on,
                # rather than race to catch up, so the live view shows the rest as flown
                clock[:] = [now - t / k]
            ahead = t / k - (now - clock[0])
            if ahead > 0.002:
                time.sleep(ahead)

    try:
        res = run_scenario(
            sc,
            st,
            duration=T,
            progress=not args.no_progress,
            recorder=rec,
            should_stop=lambda: bool(stop["signal"]),
            pace=pace,
        )
    finally:
        rec.close()
        if live is not None:
            live.close()
    summary, written, skipped = write_outputs(sc, res, out, figures=not args.no_figures)  # a signal now waits
    if stop["signal"] and res.status == "completed":
        print(f"vtol-sim: interrupted after the run (signal {stop['signal']}); its files are written", file=sys.stderr)
    written.insert(1, out / "run.mcap")
    for p in written:
        print(f"wrote {p}")
    for name, why in skipped:
        log.warning("figure %s not drawn: %s", name, why)
    if res.status == "interrupted":
        print(f"vtol-sim: {res.reason}", file=sys.stderr)
        return 130
    if res.status != "completed":
        print(f"vtol-sim: run stopped: {res.reason}", file=sys.stderr)
        return 1
    print(
        f"completed {res.t_end:g} s in {res.wall_s:.2f} s wall "
        f"({res.steps} steps, {summary['steps_per_s']:.0f} steps/s); "
        f"max theta_c {summary['max_theta_c_deg']:.3f} deg; rotor clips {res.clip_steps}; "
        f"projection clamps {res.projection_clamps}"
    )
    return 0


def _latlonalt(text: str):
    try:
        lat, lon, alt = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LAT,LON,ALT (degrees, degrees, metres), got {text!r}") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise argparse.ArgumentTypeError(f"latitude/longitude out of range: {text!r}")
    return lat, lon, alt


def _live(args):
    """The ``--live PORT`` view (foxglove-sdk's WebSocket server on loopback), said in one line, or None."""
    port = getattr(args, "live", None)
    if port is None:
        return None
    from offboard_vtol.logs.live import LiveUnavailable, LiveView

    try:
        v = LiveView(port)
    except LiveUnavailable as e:  # not installed, or the port is taken: one line, exit 2
        print(f"vtol-sim: {e}", file=sys.stderr)
        raise SystemExit(2) from None
    print(f"live view: {v.url} (Foxglove: Open connection; layout docs/foxglove-layout.json)", flush=True)
    return v


class _Recorders:
    """The ``--tlog`` and ``--mcap`` files of a serving command, and its ``--live`` view: opened once,
    closed with a line each."""

    def __init__(self, args, source: str, metadata: dict):
        self.args, self.tlog, self.mcap = args, None, None
        if args.tlog:
            from offboard_vtol.logs.tlog import TlogWriter

            self.tlog = TlogWriter(args.tlog)
        self.live = _live(args)
        if args.mcap or self.live is not None:
            from offboard_vtol.logs.mcapfile import McapRecorder

            self.mcap = McapRecorder(
                args.mcap or None, source=source, files=[args.vehicle], extra_metadata=metadata, live=self.live
            )

    @property
    def frame_recorder(self):
        """``recorder(direction, bytes)`` for the links, or None without a tlog."""
        tlog = self.tlog
        return (lambda d, b: tlog.write(b)) if tlog is not None else None

    def close(self, report: bool = True) -> None:
        if self.tlog is not None:
            self.tlog.close()
            if report:
                print(f"wrote {self.args.tlog} ({self.tlog.records} frames)", flush=True)
        if self.mcap is not None:
            self.mcap.close()
            if report and self.args.mcap:
                print(f"wrote {self.args.mcap} ({self.mcap.messages} messages)", flush=True)
        if self.live is not None:
            self.live.close()
            if report:
                print(f"live view: {self.live.messages} messages served on {self.live.url}", flush=True)


def _cmd_serve(args) -> int:
    from offboard_vtol.config import ONBOARD_GAINS, load_gains, load_vehicle

    from .autopilot import PERSONALITIES
    from .net.server import SimServer

    try:
        vehicle = load_vehicle(args.vehicle)
        gains = load_gains(args.onboard_gains or ONBOARD_GAINS)
    except ConfigError as e:
        print(f"vtol-sim: {e}", file=sys.stderr)
        return 2
    from offboard_vtol.cli.signing import SigningKeyError, signing_factory

    try:
        signing = signing_factory(args, f"sim-{args.instance}")
    except SigningKeyError as e:
        print(f"vtol-sim: {e}", file=sys.stderr)
        return 2
    rec = None
    try:
        rec = _Recorders(args, "vtol-sim serve", {"instance": args.instance, "speed_factor": args.speed_factor})
        srv = SimServer(
            vehicle,
            instance=args.instance,
            speed_factor=args.speed_factor,
            home=args.home,
            physics_rate_hz=args.physics_rate,
            control_rate_hz=args.control_rate,
            onboard_gains=gains,
            recorder=rec.frame_recorder,
            mcap=rec.mcap,
            personality=PERSONALITIES[args.autopilot],
            lockstep=args.lockstep,
            lockstep_timeout=args.lockstep_timeout,
            busy_poll_s=args.busy_poll_us * 1e-6,
            ready_after_s=args.ready_after,
            signing=signing,
            api_remote=args.api_remote_port,
            gcs_remote=args.gcs_remote_port,
        )
    except (OSError, ValueError) as e:
        print(f"vtol-sim: cannot start: {e}", file=sys.stderr)
        if rec is not None:
            rec.close(report=False)
        return 2
    srv.install_signal_handlers()
    print(srv.ports_line(), flush=True)
    try:
        srv.run(duration=args.duration)
    finally:
        srv.close()
        rec.close()
    lock = f"; lockstep: {srv.waits} samples waited for, {srv.timeouts} timeouts" if srv.lockstep else ""
    print(f"vtol-sim serve: stopped at t = {srv.ap.t:.3f} s; {srv.ap.counters_text()}{lock}", flush=True)
    return 0


def _cmd_hil(args) -> int:
    from offboard_vtol.config import load_vehicle
    from offboard_vtol.config.schema import read_yaml

    from .hil import HilVehicle, px4_airframe, representable
    from .net.hil_server import HilServer
    from .px4sitl import Px4Sitl, px4_from_env
    from .settings import SimSettings, sim_settings_from

    try:
        vehicle = load_vehicle(args.vehicle)
        settings = SimSettings()
        if args.sim_settings:
            doc = read_yaml(args.sim_settings)
            settings = sim_settings_from(dict(doc.get("sim") or {}) if isinstance(doc, dict) else {}, args.sim_settings)
    except ConfigError as e:
        print(f"vtol-sim: {e}", file=sys.stderr)
        return 2
    problems = representable(vehicle)
    if problems:
        print(f"vtol-sim: {args.vehicle}: PX4 cannot fly this vehicle: {'; '.join(problems)}", file=sys.stderr)
        return 2
    airframe = px4_airframe(vehicle, args.home)
    if args.print_params:
        print(airframe, end="")
        return 0
    px4 = None
    if args.px4:
        found = px4_from_env()
        etc = args.px4_etc or (
            found[1] if found and str(found[0]) == args.px4 else Path(args.px4).resolve().parent.parent / "etc"
        )
        work = Path(args.px4_workdir or Path("out") / f"px4-hil-{args.instance}")
        try:
            px4 = Px4Sitl(args.px4, etc, work, airframe, instance=args.instance, name=f"vtol_{vehicle.name}")
        except FileNotFoundError as e:
            print(f"vtol-sim: {e}", file=sys.stderr)
            return 2
    rec = None
    try:
        core = HilVehicle(vehicle, settings, home=args.home)
        rec = _Recorders(args, "vtol-sim hil", {"instance": args.instance, "lockstep": args.lockstep})
        srv = HilServer(
            core,
            instance=args.instance,
            lockstep=args.lockstep,
            speed_factor=args.speed_factor if args.speed_factor is not None else 1.0,
            max_speed=args.speed_factor if args.lockstep else None,
            step_timeout=args.step_timeout,
            mcap=rec.mcap,
            recorder=rec.frame_recorder,
        )
    except (OSError, ValueError) as e:
        print(f"vtol-sim: cannot start: {e}", file=sys.stderr)
        if rec is not None:
            rec.close(report=False)
        return 2
    srv.install_signal_handlers()
    print(srv.ports_line(vehicle.name), flush=True)
    reason, rc = "", 0
    try:
        if px4 is not None:
            px4.start()
            print(
                f"vtol-sim hil: started PX4 ({px4.binary}, airframe {px4.airframe_id}, log {px4.log_path})", flush=True
            )
        if not srv.accept(timeout=args.connect_timeout):
            reason, rc = (
                ("stopped before PX4 connected", 0)
                if srv.stopped
                else (f"PX4 did not connect within {args.connect_timeout:g} s", 1)
            )
        else:
            reason = srv.run(duration=args.duration)
            rc = 1 if reason.startswith("PX4 disconnected") else 0
    finally:
        srv.close()
        if px4 is not None:
            px4.stop()
        rec.close()
    c = core.counters
    lock = (
        f"lockstep from t = {srv.locked_at_us * 1e-6:.3f} s, {srv.waits} steps waited for, {srv.timeouts} timeouts, "
        f"real-time factor {srv.rtf:.1f}"
        if srv.locked_at_us is not None
        else "PX4 never answered"
        if args.lockstep
        else f"speed x{srv.speed:g}"
    )
    print(
        f"vtol-sim hil: {reason}; t = {core.t:.3f} s, {srv.steps} steps, {core.controls} actuator messages; {lock}; "
        f"rx errors: crc {c['bad_crc']} frame {c['bad_frame']} unknown {c['unknown_msg']} controls {c['bad_controls']}",
        flush=True,
    )
    return rc


def _cmd_campaign(args) -> int:
    from .campaign.report import write_report
    from .campaign.run import run_campaign
    from .campaign.spec import load_campaign

    try:
        c = load_campaign(args.campaign, runs=args.runs)
    except (ConfigError, OSError) as e:
        print(f"vtol-sim: {e}", file=sys.stderr)
        return 2
    if args.chunk:
        import dataclasses

        c = dataclasses.replace(c, chunk=args.chunk)
    out = Path(args.out) if args.out else Path("out") / "campaigns" / c.name
    where = args.scheduler or f"LocalCluster of {args.workers or os.cpu_count()} worker processes"
    print(
        f"vtol-sim campaign: {c.name} scenario={Path(c.scenario_path).name} runs={c.total} "
        f"parameters={len(c.parameters)} duration={c.duration:g}s settle={c.settle:g}s chunk={c.chunk} "
        f"on {where} out={out}"
    )
    try:
        res = run_campaign(c, out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                           progress=not args.no_progress)  # fmt: skip
    except FileExistsError as e:
        print(f"vtol-sim: {e}", file=sys.stderr)
        return 2
    rows = res.table.to_pylist()
    summary, written = write_report(c, out, rows, res, figures=not args.no_figures)
    print(f"wrote {out / 'runs.parquet'} ({len(rows)} runs)")
    for p in written:
        print(f"wrote {p}")
    eff = f", {100 * res.efficiency:.0f} % of the workers' time flying" if res.efficiency else ""
    rate = summary["pass_rate"]
    where_run = f"in {res.wall_s:.1f} s on {res.workers} workers{eff}" if res.flown else "nothing left to fly"
    print(
        f"campaign {res.status}: {len(rows)} of {c.total} runs ({res.flown} now, {res.skipped} resumed) "
        f"{where_run}; passed {summary['passed']}" + (f" ({100 * rate:.1f} %)" if rate is not None else "")
    )
    if res.status == "interrupted":
        print(f"vtol-sim: {res.reason}; --resume flies the rest", file=sys.stderr)
        return 130
    if res.status != "completed":
        print(f"vtol-sim: {res.reason}; --resume flies the rest", file=sys.stderr)
        return 1
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="vtol-sim", description="the bundled hexacopter simulator")
    ap.add_argument("-v", "--verbose", action="store_true", help="debug logging to stderr")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser(
        "run",
        parents=[verbose_parent()],
        help="fly a scenario in process",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    r.add_argument("scenario", metavar="SCENARIO.yaml")
    r.add_argument("-o", "--out", metavar="DIR", help="output directory (default out/<scenario>)")
    r.add_argument("--force", action="store_true", help="run even if the trackability check refuses")
    r.add_argument("--duration", type=DURATION, metavar="S", help="override the scenario's duration [s]")
    r.add_argument("--physics-rate", type=RATE, metavar="HZ", help="RK4 rate (default 1000)")
    r.add_argument("--controller-rate", type=RATE, metavar="HZ", help="controller rate (default 500)")
    r.add_argument("--plant", choices=("full", "ideal"), help="full hexacopter or the design model")
    r.add_argument(
        "--e-v-dot",
        choices=("model", "measured"),
        dest="e_v_dot",
        help="source of e_v_dot in f_d_dot (default: the scenario's)",
    )
    r.add_argument("--seed", type=SEED, help="seed of the noise and gusts")
    r.add_argument("--no-figures", action="store_true", help="no figures folder")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--live", type=ranged(int, 0, 65535), metavar="PORT",
                   help="serve the MCAP's topics live over the Foxglove WebSocket protocol on 127.0.0.1:PORT "
                   "(0: a free port), the run held to the wall clock")  # fmt: skip
    r.add_argument("--live-speed", type=ranged(float, 0.01, 1000.0), default=1.0, metavar="K",
                   help="with --live: K times real time")  # fmt: skip
    r.set_defaults(fn=_cmd_run)
    rp = sub.add_parser(
        "reproduce",
        parents=[verbose_parent()],
        help="the paper's Simulations A and B, and the table of its numbers beside ours",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    rp.add_argument("-o", "--out", metavar="DIR", default="out/reproduction", help="where the runs and table.md go")
    rp.add_argument(
        "--update-docs",
        action="store_true",
        help="write into docs/reproduction of this checkout (the README's table and figures) instead of --out",
    )
    rp.set_defaults(fn=_cmd_reproduce)
    s = sub.add_parser(
        "serve",
        parents=[verbose_parent()],
        help="serve MAVLink like a PX4 SITL instance",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    s.add_argument("--vehicle", required=True, metavar="VEHICLE.yaml", help="the plant (configs/vehicles/*.yaml)")
    s.add_argument(
        "--instance",
        type=INSTANCE,
        default=0,
        metavar="N",
        help="local ports 14580+N (API) and 18570+N (GCS), sysid 1+N",
    )
    s.add_argument("--speed-factor", type=SPEED, default=1.0, metavar="K", help="K times real time")
    s.add_argument(
        "--api-remote-port",
        type=PORT,
        metavar="PORT",
        help="where the API link sends until a client talks (default: PX4's 14540+N, 14549 above N = 9, "
        "which instances above 9 share)",
    )
    s.add_argument(
        "--gcs-remote-port", type=PORT, default=14550, metavar="PORT", help="where the GCS link sends until a GCS talks"
    )
    s.add_argument(
        "--lockstep",
        action="store_true",
        help="while a client streams setpoints, wait after each state sample for the setpoint stamped with its "
        "time (deterministic, as fast as the client); the speed factor paces the rest",
    )
    s.add_argument(
        "--lockstep-timeout",
        type=TIMEOUT,
        default=0.5,
        metavar="S",
        help="wall seconds to wait for a setpoint before running free",
    )
    s.add_argument(
        "--busy-poll-us",
        type=ranged(int, 0, MAX_BUSY_POLL_US),
        default=2000,
        metavar="US",
        help="lockstep: poll for each setpoint without blocking for up to US microseconds before sleeping "
        "(a core spins while it waits; a woken process costs tens of us per message); 0: sleep at once",
    )
    s.add_argument("--home", type=_latlonalt, default=(47.397742, 8.545594, 488.0), metavar="LAT,LON,ALT", help="home")
    s.add_argument(
        "--ready-after",
        type=ranged(float, 0.0, MAX_DURATION_S),
        default=0.0,
        metavar="S",
        help="pre-arm checks fail until S simulated seconds after boot (a real PX4 needs 20-35 s)",
    )
    s.add_argument("--physics-rate", type=RATE, default=1000.0, metavar="HZ", help="RK4 rate")
    s.add_argument("--control-rate", type=RATE, default=500.0, metavar="HZ", help="autopilot loop rate")
    s.add_argument("--onboard-gains", metavar="GAINS.yaml", help="gains of the onboard modes")
    s.add_argument(
        "--autopilot",
        choices=("px4", "ardupilot"),
        default="px4",
        help="the autopilot it speaks like (ArduCopter: GUIDED, mode numbers, streams on request)",
    )
    s.add_argument("--duration", type=DURATION, metavar="S", help="stop after S seconds of simulated time")
    s.add_argument("--tlog", metavar="FILE.tlog", help="record every MAVLink frame sent and received")
    s.add_argument("--mcap", metavar="FILE.mcap", help="record the ground truth at 100 Hz (Foxglove topics)")
    s.add_argument("--live", type=ranged(int, 0, 65535), metavar="PORT",
                   help="serve the --mcap topics live (Foxglove WebSocket protocol) on 127.0.0.1:PORT")  # fmt: skip
    add_signing_arguments(s)
    s.set_defaults(fn=_cmd_serve)
    h = sub.add_parser(
        "hil",
        parents=[verbose_parent()],
        help="serve the plant to PX4 SITL over its simulator interface (TCP 4560+N)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    h.add_argument("--vehicle", required=True, metavar="VEHICLE.yaml", help="the plant PX4 flies")
    h.add_argument("--instance", type=INSTANCE, default=0, metavar="N", help="TCP port 4560+N (PX4 -i N)")
    h.add_argument(
        "--speed-factor",
        type=SPEED,
        metavar="K",
        help="K times real time (default 1); with --lockstep: at most K times real time (default: no limit)",
    )
    h.add_argument(
        "--lockstep",
        action="store_true",
        help="once PX4 answers, wait for its HIL_ACTUATOR_CONTROLS after every HIL_SENSOR "
        "(deterministic, as fast as the CPUs allow)",
    )
    h.add_argument("--step-timeout", type=TIMEOUT, default=1.0, metavar="S", help="lockstep: wall seconds per answer")
    h.add_argument("--home", type=_latlonalt, default=(47.397742, 8.545594, 488.0), metavar="LAT,LON,ALT", help="home")
    h.add_argument(
        "--sim-settings",
        metavar="SCENARIO.yaml",
        help="a file whose sim: section sets the mismatch knobs and sensor noise (mismatch.sensors)",
    )
    h.add_argument("--duration", type=DURATION, metavar="S", help="stop after S seconds of simulated time")
    h.add_argument("--connect-timeout", type=TIMEOUT, metavar="S", help="give up if PX4 has not connected after S s")
    h.add_argument("--mcap", metavar="FILE.mcap", help="record the ground truth and the rotors at 100 Hz")
    h.add_argument("--live", type=ranged(int, 0, 65535), metavar="PORT",
                   help="serve the --mcap topics live (Foxglove WebSocket protocol) on 127.0.0.1:PORT")  # fmt: skip
    h.add_argument("--tlog", metavar="FILE.tlog", help="record every MAVLink frame on the simulator link")
    h.add_argument("--print-params", action="store_true", help="print the vehicle's PX4 airframe file and exit")
    h.add_argument("--px4", metavar="BIN", help="start this PX4 SITL binary with the vehicle's airframe")
    h.add_argument("--px4-etc", metavar="DIR", help="its ROMFS etc/ (default: BIN/../../etc)")
    h.add_argument("--px4-workdir", metavar="DIR", help="PX4's working directory (default out/px4-hil-N)")
    h.set_defaults(fn=_cmd_hil)
    cp = sub.add_parser(
        "campaign",
        parents=[verbose_parent()],
        help="many runs of a scenario with its knobs varied, on Dask workers, into one Parquet table",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    cp.add_argument("campaign", metavar="CAMPAIGN.yaml")
    cp.add_argument("-o", "--out", metavar="DIR", help="output directory (default out/campaigns/<name>)")
    cp.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT", help="an existing Dask scheduler (default: a LocalCluster)"
    )
    cp.add_argument("--workers", type=ranged(int, 1, 4096), metavar="N",
                    help="LocalCluster worker processes (default: one per core)")  # fmt: skip
    cp.add_argument("--runs", type=ranged(int, 1, 1_000_000), metavar="N",
                    help="override the file's runs (draws per grid point)")  # fmt: skip
    cp.add_argument("--chunk", type=ranged(int, 1, 100_000), metavar="N", help="override the file's runs per task")
    cp.add_argument("--resume", action="store_true", help="keep the finished runs in DIR and fly the rest")
    cp.add_argument("--no-figures", action="store_true", help="no figures folder")
    cp.add_argument("--no-progress", action="store_true", help="no progress bar")
    cp.set_defaults(fn=_cmd_campaign)
    args = ap.parse_args(argv)
    setup_logging(args.verbose, logging.INFO)
    try:
        return args.fn(args)
    except KeyboardInterrupt:  # before a command installed its own handling (loading, compiling)
        print("vtol-sim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
