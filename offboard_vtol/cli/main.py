"""``offboard-vtol``: the offboard daemon.

``offboard-vtol fly SCENARIO.yaml --connect URL [--autopilot auto|px4|ardupilot]
[--mode attitude|actuator] [--rate HZ] [--log-dir DIR] [--force]``

Exit codes: 0 the flight completed (landed, disarmed); 1 refused (trackability
check, autopilot configuration); 2 configuration or command-line error;
3 telemetry lost; 4 the autopilot left offboard by itself; 5 a phase timed out or
a command was rejected; 130 interrupted (Ctrl-C: Hold on PX4, Land on ArduPilot).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys

from ..config import ConfigError, load_scenario
from ..config.limits import MAX_BUSY_POLL_US, MAX_DURATION_S, MAX_TIMEOUT_S, ranged
from ..link.urls import UrlError, normalize_url
from . import setup_logging, verbose_parent
from .signing import SigningKeyError, add_signing_arguments, signing_factory

TIMEOUT = ranged(float, 0.0, MAX_TIMEOUT_S, lo_open=True)  # s

log = logging.getLogger("offboard-vtol")


def expected_error(path) -> float:
    """The predicted max |e_x| after 5 s in a summary.json of `vtol-sim run` (or of an earlier flight)."""
    try:
        with open(path, "rb") as f:
            data = json.loads(f.read(1 << 20))
        v = data["max_ex_after_5s_m"]
    except OSError as e:
        raise ConfigError(path, "<file>", str(path), f"cannot read: {e.strerror or e}") from None
    except (ValueError, TypeError, KeyError):
        raise ConfigError(path, "max_ex_after_5s_m", None, "not a summary.json with the max error after 5 s") from None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0.0 < float(v) < 1e6):
        raise ConfigError(path, "max_ex_after_5s_m", v, "expected a positive number of metres")
    return float(v)


def _cmd_fly(args) -> int:
    from ..app.daemon import Daemon, FlyOptions

    try:
        normalize_url(args.connect, args.baud)
        sc = load_scenario(args.scenario, check_prop2=False)
        make_signing = signing_factory(args, "daemon")
        expected = expected_error(args.expect) if args.expect else None
    except (ConfigError, UrlError, SigningKeyError) as e:
        print(f"offboard-vtol: {e}", file=sys.stderr)
        return 2
    opts = FlyOptions(
        connect=args.connect,
        baud=args.baud,
        autopilot=args.autopilot,
        mode=args.mode,
        rate=args.rate,
        log_dir=args.log_dir,
        force=args.force,
        duration=args.duration,
        telemetry_timeout=args.telemetry_timeout,
        heartbeat_timeout=args.heartbeat_timeout,
        arm_timeout=args.arm_timeout,
        ready_timeout=args.ready_timeout,
        estimate_hover_thrust=args.estimate_hover_thrust,
        rates_feedforward=not args.no_rates_feedforward,
        attitude_lead=not args.no_attitude_lead,
        hold_gains=args.hold_gains,
        source_system=args.source_system,
        figures=not args.no_figures,
        live_port=args.live,
        quiet_link=not args.keep_streams,
        imu_tau_s=args.imu_filter,
        compensate_latency=args.compensate_latency,
        target_system=args.target_system,
        expected_max_error_m=expected,
        abort_on_degraded=args.abort_on_degraded,
        set_guid_options=args.set_guid_options,
        target_component=args.target_component,
        busy_poll_us=args.busy_poll_us,
        fast_cycle=not args.no_fast_cycle,
    )
    if make_signing is not None:
        opts.signing = make_signing(0, {})
    try:
        return int(Daemon(sc, opts).run())
    except ConfigError as e:
        print(f"offboard-vtol: {e}", file=sys.stderr)
        return 2


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="offboard-vtol", description="the offboard daemon of offboard-vtol")
    ap.add_argument("-v", "--verbose", action="store_true", help="debug logging to stderr")
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser(
        "fly",
        parents=[verbose_parent()],
        help="fly a scenario over MAVLink",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    f.add_argument("scenario", metavar="SCENARIO.yaml")
    f.add_argument(
        "--connect",
        required=True,
        metavar="URL",
        help="udpin:0.0.0.0:14540, udpin://:14540, tcp:HOST:PORT, serial:///dev/ttyACM0:57600, ...",
    )
    f.add_argument("--baud", type=ranged(int, 1, 10_000_000), help="serial baud rate")
    f.add_argument(
        "--autopilot",
        choices=("auto", "px4", "ardupilot"),
        default="auto",
        help="the autopilot's adapter (auto: from HEARTBEAT.autopilot)",
    )
    f.add_argument(
        "--mode",
        choices=("attitude", "actuator", "position"),
        default="attitude",
        help="SET_ATTITUDE_TARGET (q, rates, thrust), SET_ACTUATOR_CONTROL_TARGET (the whole law), or "
        "position: the trajectory as SET_POSITION_TARGET_LOCAL_NED (position, velocity, acceleration, yaw) "
        "for the autopilot's own position controller, the baseline to compare the law with (take-off, "
        "hover and landing still by the law)",
    )
    f.add_argument(
        "--rate",
        type=ranged(float, 0.0, 2000.0, lo_open=True),
        default=250.0,
        metavar="HZ",
        help="telemetry and setpoint rate",
    )
    f.add_argument("--log-dir", metavar="DIR", help="default out/flights/<scenario>-<time>")
    f.add_argument("--force", action="store_true", help="fly a scenario the trackability check refuses")
    f.add_argument(
        "--duration",
        type=ranged(float, 0.0, MAX_DURATION_S, lo_open=True),
        metavar="S",
        help="fly only the first S seconds of the trajectory",
    )
    f.add_argument(
        "--telemetry-timeout",
        type=TIMEOUT,
        default=1.0,
        metavar="S",
        help="abort (Hold) when no state arrives for S wall seconds",
    )
    f.add_argument(
        "--busy-poll-us",
        type=ranged(int, 0, MAX_BUSY_POLL_US),
        default=0,
        metavar="US",
        help="UDP: poll for the next message without blocking for up to US microseconds before sleeping: a core "
        "spins, a lockstep simulator (vtol-sim serve --lockstep) gets its answer sooner; 0: sleep at once",
    )
    f.add_argument(
        "--no-fast-cycle",
        action="store_true",
        help="decode every datagram into a message and handle it (for diagnosis): without it, a PX4 state sample "
        "answered by an attitude setpoint is read, controlled and packed in one compiled call, the same numbers",
    )
    f.add_argument("--heartbeat-timeout", type=TIMEOUT, default=30.0, metavar="S", help="wall seconds")
    f.add_argument(
        "--ready-timeout",
        type=TIMEOUT,
        default=60.0,
        metavar="S",
        help="seconds from the heartbeat to the autopilot's state streams (its estimate: GPS fix, EKF origin); "
        "what is missing is said every 5 s",
    )
    f.add_argument(
        "--arm-timeout",
        type=TIMEOUT,
        default=60.0,
        metavar="S",
        help="autopilot seconds to keep asking while the autopilot is not ready to arm",
    )
    f.add_argument(
        "--estimate-hover-thrust",
        action="store_true",
        help="estimate the thrust map's gain in flight (a Kalman filter on HIGHRES_IMU's vertical specific force, "
        "after PX4's hover thrust estimator) and correct the newton-to-normalised map with it",
    )
    f.add_argument(
        "--no-rates-feedforward",
        action="store_true",
        help="ignore the yaw rate too in SET_ATTITUDE_TARGET (type_mask 7/39; roll and pitch rates are never sent: "
        "PX4 would run them against its attitude controller)",
    )
    f.add_argument(
        "--no-attitude-lead",
        action="store_true",
        help="send R_p as it is (PX4: by default advanced by omega_p / MC_ROLL_P, MC_PITCH_P, so that PX4's "
        "P attitude loop asks for the rates omega_p it cannot take as a feed-forward)",
    )
    f.add_argument(
        "--compensate-latency",
        action="store_true",
        help="evaluate the law at the state predicted to when each setpoint will act (the sample's age and "
        "the uplink, from TIMESYNC; the setpoints in flight; docs/law.md)",
    )
    f.add_argument(
        "--imu-filter",
        type=ranged(float, 0.0, 10.0),
        default=0.02,
        metavar="S",
        help="e_v_dot: measured: time constant of the low-pass on the measured acceleration's residual "
        "against the model (0: the raw HIGHRES_IMU)",
    )
    f.add_argument("--hold-gains", metavar="GAINS.yaml", help="gains of take-off, settling and hover")
    f.add_argument("--source-system", type=ranged(int, 0, 255), default=0, help="our system id (0: the autopilot's)")
    f.add_argument(
        "--target-system",
        type=ranged(int, 0, 255),
        default=0,
        metavar="ID",
        help="the autopilot's system id (0: the first autopilot heartbeat's); every other system is ignored",
    )
    f.add_argument(
        "--target-component", type=ranged(int, 1, 255), default=1, metavar="ID", help="the autopilot's component id"
    )
    f.add_argument(
        "--expect",
        metavar="SUMMARY.json",
        help="judge the tracking against this prediction (vtol-sim run's summary of the scenario): the flight "
        "is degraded above fly.verdict.error_ratio x its max_ex_after_5s_m",
    )
    f.add_argument(
        "--abort-on-degraded",
        action="store_true",
        help="command Hold (PX4) / Land (ArduPilot) as soon as a fly.verdict limit is broken in flight (exit 6)",
    )
    f.add_argument(
        "--set-guid-options",
        action="store_true",
        help="ArduPilot: set GUID_OPTIONS bit 3 (thrust as thrust) for this flight and restore the old value after",
    )
    add_signing_arguments(f)
    f.add_argument("--no-figures", action="store_true", help="no figures folder")
    f.add_argument(
        "--live",
        type=ranged(int, 0, 65535),
        metavar="PORT",
        help="serve the flight's MCAP topics live over the Foxglove WebSocket protocol on 127.0.0.1:PORT (0: free)",
    )
    f.add_argument(
        "--keep-streams",
        action="store_true",
        help="leave the autopilot's other streams on (by default the high-rate ones the daemon does "
        "not read are stopped on its link during the flight and restored after)",
    )
    f.set_defaults(fn=_cmd_fly)
    args = ap.parse_args(argv)
    setup_logging(args.verbose, logging.ERROR)
    return args.fn(args)


if __name__ == "__main__":
    sys.exit(main())
