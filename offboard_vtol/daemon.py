"""The offboard daemon: flies :class:`offboard_vtol.Controller` over MAVLink.

One thread, driven by telemetry: every state sample (ODOMETRY, or
ATTITUDE_QUATERNION with LOCAL_POSITION_NED) runs the law once in the
autopilot's time and sends one setpoint, so the control rate is the telemetry
rate the daemon requests (``--rate``). The flight is a script of phases, each
with a timeout and a progress line:

connect -> check -> stream setpoints (> 1 s) -> arm -> OFFBOARD/GUIDED ->
take off to the trajectory's start and settle -> the trajectory -> hover -> land -> disarmed.

Take-off, settling and hovering fly the same law with the static planner and the
gains of ``configs/controllers/onboard.yaml`` on a smooth :class:`Transfer`; the
trajectory flies the scenario's own controller. Safety: Ctrl-C at any point
commands Hold (PX4) or Land (ArduPilot) and exits 130; telemetry older than the
timeout commands Hold and exits 3; the autopilot leaving offboard by itself is
noticed at the next heartbeat, commanding stops, exit 4.
"""
from __future__ import annotations

import logging
import math
import signal
import time
from dataclasses import dataclass, field
from enum import Enum, IntEnum
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from . import Controller, frames
from .autopilots import ARDUPILOT, GUID_OPTIONS_THRUST, PX4, autopilot_for
from .config import load_gains
from .mavconn import open_connection
from .geometry import rot_z
from .mixer import RotorGeometry, allocate, px4_thrust_scale
from .record import LOG_DT, FlightRecord, columns, fill_row, write_outputs
from .state import StateTracker
from .trackability import analyze
from .trajectories import Transfer

log = logging.getLogger("offboard-vtol")

__all__ = ["Daemon", "FlyOptions", "ExitStatus", "Abort", "DEFAULT_HOLD_GAINS"]

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_HOLD_GAINS = ROOT / "configs" / "controllers" / "onboard.yaml"
MCAP_DT = 0.02    # s of autopilot time between MCAP samples (50 Hz; the CSV keeps a row per 10 ms).
                  # Writing MCAP costs about 0.1 ms of CPU a sample, which matters at 20x real time.


class ExitStatus(IntEnum):
    OK = 0
    REFUSED = 1            # the trackability check or the autopilot's configuration refuses the flight
    CONFIG = 2             # bad configuration or command line
    TELEMETRY_LOST = 3
    LEFT_OFFBOARD = 4      # the autopilot left offboard by itself (failsafe, pilot)
    PHASE_FAILED = 5       # a phase timed out or a command was rejected
    INTERRUPTED = 130


class Phase(Enum):
    CONNECT = "connect"
    PRESTREAM = "stream"
    ARM = "arm"
    OFFBOARD = "offboard"
    TAKEOFF = "takeoff"
    SETTLE = "settle"
    TRAJECTORY = "trajectory"
    HOVER = "hover"
    LAND = "land"
    DONE = "done"


class _Shifted:
    """The trajectory in autopilot time (for the path topic): ``sample_many(t) = traj(t - t0)``."""

    def __init__(self, traj, t0):
        self.traj, self.t0 = traj, t0

    def sample_many(self, timepts):
        return self.traj.sample_many(np.clip(np.asarray(timepts) - self.t0, 0.0, None))


class Abort(Exception):
    def __init__(self, status: ExitStatus, reason: str):
        super().__init__(reason)
        self.status, self.reason = status, reason


@dataclass
class FlyOptions:
    connect: str = "udpin:0.0.0.0:14540"
    baud: int | None = None
    autopilot: str = "auto"          # auto | px4 | ardupilot
    mode: str = "attitude"           # attitude | actuator
    rate: float = 250.0              # Hz, telemetry requested = control rate
    log_dir: str | None = None
    force: bool = False
    duration: float | None = None    # s, override the scenario's
    telemetry_timeout: float = 1.0   # s of wall time without a state sample
    heartbeat_timeout: float = 30.0  # s to wait for the autopilot
    estimate_hover_thrust: bool = False
    rates_feedforward: bool = True   # send omega_p as body rates (PX4 uses the yaw rate; the bundled simulator all)
    hold_gains: str | None = None
    source_system: int = 0           # 0: the autopilot's system id
    source_component: int = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
    figures: bool = True
    quiet_link: bool = True          # stop the high-rate streams it does not read while it flies (restored after)


@dataclass
class _Pending:
    result: int | None = None
    sent_wall: float = 0.0
    tries: int = 0


class Daemon:
    def __init__(self, sc, opts: FlyOptions):
        self.sc, self.opts = sc, opts
        veh = sc.vehicle
        self.geo = RotorGeometry(veh.rotors)
        self.newtons_per_unit_frd = px4_thrust_scale(self.geo)   # N per unit normalised thrust, FRD axes
        self.thrust_gain = 1.0                          # hover-thrust estimate: delivered / nominal thrust map
        self.offset = np.array(sc.fly.offset, dtype=float)
        self.traj = sc.build_trajectory(sc.fly.offset)
        self.ctrl = Controller(veh, sc.gains, self.traj, planner=sc.planner, g=sc.g, e_v_dot=sc.e_v_dot)
        self.hold_ref = Transfer((0.0, 0.0, 0.0))
        self.hold = Controller(veh, load_gains(opts.hold_gains or DEFAULT_HOLD_GAINS), self.hold_ref,
                               planner="static", g=sc.g)
        self.T = sc.duration if opts.duration is None else float(opts.duration)
        self.state = StateTracker()
        self.phase = Phase.CONNECT
        self.ap = None
        self.conn = None
        self.sysid = 1
        self.hb = None
        self.hb_wall = -math.inf
        self.armed = False
        self.landed_state = 0
        self.pending: dict[int, _Pending] = {}
        self.interrupted = False
        self.last_sent = -math.inf
        self._hb_sent = -math.inf
        self._t_last = math.nan
        self.t0 = math.nan                               # autopilot time at the trajectory's start
        self.rows = np.full((int(self.T / LOG_DT) + 2, len(columns(veh.rotors.count))), np.nan)
        self.nrow = 0
        self._next_log = 0.0
        self.max_theta_c = 0.0
        self.traj_steps = 0
        self.steps = 0
        self.latency_us: list[float] = []
        self._rx_wall = 0.0
        self._settle_cz: list[float] = []
        self._estimated = False
        self.rotor_u = np.zeros(veh.rotors.count)
        self._w = np.zeros(veh.rotors.count)
        self.log_dir = Path(opts.log_dir) if opts.log_dir else (
            Path("out") / "flights" / f"{sc.name}-{time.strftime('%Y%m%d-%H%M%S')}")

    # ------------------------------------------------------------------ entry point
    def run(self) -> ExitStatus:
        o = self.opts
        rep = analyze(self.sc)
        if not rep.safe and not o.force:
            print(f"offboard-vtol: {self.sc.source}: refused by the trackability check: {'; '.join(rep.problems)}; "
                  f"see vtol-check {self.sc.source}, or --force")
            return ExitStatus.REFUSED
        z_min = float(np.min(self.traj.sample_many(np.linspace(0, self.T, 401))[:, 2]))
        if z_min < self.sc.fly.min_altitude:
            print(f"offboard-vtol: {self.sc.source}: the trajectory goes down to z = {z_min:.2f} m, below "
                  f"fly.min_altitude = {self.sc.fly.min_altitude:g} m: set fly.offset in the scenario")
            return ExitStatus.REFUSED
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.tlog_path = self.log_dir / "flight.tlog"
        from .mcaplog import McapRecorder

        self.mcap_path = self.log_dir / "flight.mcap"
        self.mcap = McapRecorder(self.mcap_path, source="offboard-vtol fly",
                                 files=[p for p in (self.sc.source, self.sc.vehicle.source, self.sc.gains.source) if p],
                                 extra_metadata={"scenario": self.sc.name, "connect": o.connect, "mode": o.mode,
                                                 "offset_m": list(self.offset)})
        self._mcap_next = -math.inf
        self._warm_up()
        old = signal.signal(signal.SIGINT, self._on_sigint)
        status, reason = ExitStatus.OK, ""
        wall0 = time.perf_counter()
        try:
            try:
                self.conn = open_connection(o.connect, o.baud, source_system=o.source_system or 255,
                                            source_component=o.source_component, tlog_path=self.tlog_path)
            except Exception as e:              # a serial device that is not there, a port in use
                raise Abort(ExitStatus.CONFIG, f"cannot open {o.connect}: {type(e).__name__}: {e}") from None
            self._fly()
        except Abort as a:
            status, reason = a.status, a.reason
            print(f"offboard-vtol: {a.reason}")
            self._safe_stop(a.status)
        finally:
            signal.signal(signal.SIGINT, old)
            self._restore_streams()
            self.mcap.close()
            print(f"wrote {self.mcap_path}")
            self.wall_s = time.perf_counter() - wall0
            self._write(status, reason)
            if self.conn is not None:
                if self.conn.tlog is not None:
                    self.conn.tlog.close()
                    print(f"wrote {self.tlog_path}")
                self.conn.close()
        if status is ExitStatus.OK:
            print(f"offboard-vtol: flight complete; log {self.tlog_path}, summary {self.log_dir / 'summary.json'}, "
                  f"figures {self.log_dir / 'figures'}")
        return status

    def _warm_up(self) -> None:
        """Load every compiled kernel now: a first call in flight costs tens of milliseconds,
        seconds of simulated time at a high speed factor."""
        x, R = np.array([0.0, 0.0, 1.0]), np.eye(3)
        for c in (self.hold, self.ctrl):
            c.evaluate(0.0, x, np.zeros(3), R, np.zeros(3))
            c.update(0.0, x, np.zeros(3), R, np.zeros(3), 0.004)
            c.reset()
        allocate(self.geo.A, np.array([0.0, 0.0, 9.81]), np.zeros(3), self.geo.omega_max, self._w)
        frames.q_ned_frd_from_R_enu_flu(R)
        frames.R_enu_flu_from_q_ned_frd([1.0, 0.0, 0.0, 0.0])
        self.traj.sample(0.0)
        self.hold_ref.sample(0.0)

    def _on_sigint(self, *_):
        self.interrupted = True

    # ------------------------------------------------------------------ the flight
    def _fly(self) -> None:
        o, sc = self.opts, self.sc
        self._progress(f"waiting for the autopilot on {o.connect}")
        self._wait(lambda: self.hb is not None, o.heartbeat_timeout, "a heartbeat from the autopilot",
                   "is the autopilot running and the URL right (udpin:0.0.0.0:14540 for PX4 SITL)?", wall=True)
        self.ap = autopilot_for(self.hb.autopilot, o.autopilot)
        self.sysid = self.conn.target_system
        if not o.source_system:
            self.conn.mav.srcSystem = self.sysid
        print(f"offboard-vtol fly: scenario={sc.name} vehicle={sc.vehicle.name} planner={sc.planner} "
              f"autopilot={self.ap.name} sysid={self.sysid} mode={o.mode} rate={o.rate:g}Hz "
              f"duration={self.T:g}s offset={[float(a) for a in self.offset]} e_v_dot={sc.e_v_dot} log={self.log_dir}")
        if self.ap is ARDUPILOT:
            self._check_ardupilot()
        if o.mode == "actuator" and self.ap is not PX4:
            raise Abort(ExitStatus.REFUSED, "actuator mode needs PX4 up to 1.13 or the bundled simulator, "
                                            "not ArduPilot: use --mode attitude")
        if self.ap is PX4 and o.mode == "attitude" and not self.sc.vehicle.coplanar and not self.ap.thrust_body:
            raise Abort(ExitStatus.REFUSED, "this autopilot takes no thrust_body")
        self._request_streams()
        self._wait(lambda: self.state.samples > 0, 10.0, "telemetry (ODOMETRY or ATTITUDE_QUATERNION + "
                   "LOCAL_POSITION_NED)", "does the autopilot stream them at the requested rate?", wall=True)
        self._progress(f"state from {self.state.used} at t = {self.state.t:.3f} s (autopilot time)")
        # setpoints for more than 1 s before arming and switching
        self.phase = Phase.PRESTREAM
        t_start = self.state.t
        self._wait(lambda: self.state.t - t_start > 1.2, 15.0, "1.2 s of streamed setpoints", "")
        if self.ap is PX4:
            self._arm()
            self._set_mode("offboard")
        else:
            self._set_mode("offboard")
            self._arm()
        self._wait(lambda: self.hb is not None and self.ap.in_offboard(self.hb), 5.0,
                   f"the heartbeat to show {self.ap.offboard_label}", "", wall=True)
        # take off to the start, settle
        start = self.traj.sample(0.0)
        self.phase = Phase.TAKEOFF
        x0 = self.state.x.copy()
        yaw0 = start.psi_d
        self.hold_ref.retarget(self.state.t, start.x_d, self.sc.fly.takeoff_speed, start=x0, yaw=yaw0)
        self.hold.reset()
        self._progress(f"taking off from {np.round(x0, 2).tolist()} to the start {np.round(start.x_d, 2).tolist()}")
        tol = self.sc.fly.settle_tol_m

        def at_start():
            if (self.opts.estimate_hover_thrust and not self._estimated and self.state.t >= self.hold_ref.duration
                    and len(self._settle_cz) >= int(1.5 * self.opts.rate)):
                self._estimate_hover_thrust()        # a thrust map error would leave the start out of reach
            return (self.state.t >= self.hold_ref.duration and np.linalg.norm(self.state.x - start.x_d) < tol
                    and np.linalg.norm(self.state.v) < 0.2)

        self._wait(at_start, self.sc.fly.phase_timeout_s, "the start of the trajectory",
                   "is the vehicle able to hover? (a wrong thrust map: try --estimate-hover-thrust)")
        self.phase = Phase.SETTLE
        t_settle = self.state.t
        self._progress(f"settling at the start for {self.sc.fly.settle_s:g} s")
        self._wait(lambda: self.state.t - t_settle >= self.sc.fly.settle_s, self.sc.fly.settle_s + 10.0,
                   "the end of the settling", "")
        # the trajectory
        self.ctrl.reset()
        self.phase = Phase.TRAJECTORY
        self.t0 = self.state.t
        self.mcap.trajectory_path(int(round(self.t0 * 1e9)), _Shifted(self.traj, self.t0), self.t0 + self.T)
        self._progress(f"flying {self.sc.trajectory.kind} for {self.T:g} s (planner {self.sc.planner})")
        w0 = time.perf_counter()
        self._wait(lambda: self.state.t - self.t0 >= self.T, self.T * 3 + 30.0, "the end of the trajectory", "")
        self.trajectory_wall_s = time.perf_counter() - w0
        # hover where the reference ended, then land
        end = self.traj.sample(self.T)
        self.phase = Phase.HOVER
        self.hold_ref.retarget(self.state.t, end.x_d, self.sc.fly.takeoff_speed, start=self.state.x.copy(),
                               yaw=end.psi_d)
        self.hold.reset()
        t_hover = self.state.t
        self._progress(f"hovering for {self.sc.fly.hover_s:g} s")
        self._wait(lambda: self.state.t - t_hover >= self.sc.fly.hover_s + (self.hold_ref.duration - t_hover),
                   self.sc.fly.phase_timeout_s, "the end of the hover", "")
        self.phase = Phase.LAND
        self._progress("landing")
        self._set_mode("land")
        t_land = self.state.t
        on_ground_since = [math.nan]

        def disarmed():
            if self.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND and math.isnan(on_ground_since[0]):
                on_ground_since[0] = self.state.t
            if self.armed and not math.isnan(on_ground_since[0]) and self.state.t - on_ground_since[0] > 5.0:
                self._command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, [0.0] * 7, wait=False)
                on_ground_since[0] = self.state.t
            return not self.armed

        self._wait(disarmed, self.sc.fly.phase_timeout_s, "landing and disarming",
                   "the vehicle may still be in the air: take control", wall=False, t_from=t_land)
        self.phase = Phase.DONE
        self._progress("landed and disarmed")

    def _progress(self, text: str) -> None:
        t = self.state.t
        print(f"-- [{'' if math.isnan(t) else f'{t:8.3f} s'}] {self.phase.value}: {text}", flush=True)

    # ------------------------------------------------------------------ autopilot specifics
    def _check_ardupilot(self) -> None:
        if not self.sc.vehicle.coplanar and self.sc.planner == "dynamic":
            raise Abort(ExitStatus.REFUSED, "ArduPilot takes no thrust_body: the dynamic planner's lateral "
                                            "force cannot be sent; fly a coplanar vehicle or PX4")
        v = self._read_param("GUID_OPTIONS")
        if v is None:
            raise Abort(ExitStatus.REFUSED, "cannot read GUID_OPTIONS from ArduPilot")
        if not int(v) & GUID_OPTIONS_THRUST:
            raise Abort(ExitStatus.REFUSED, "ArduPilot reads SET_ATTITUDE_TARGET thrust as a climb rate: set "
                                            f"GUID_OPTIONS bit 3 (add 8; now {int(v)}), e.g. in MAVProxy "
                                            f"'param set GUID_OPTIONS {int(v) | 8}', then retry")

    def _read_param(self, name: str, timeout: float = 3.0):
        self.conn.mav.param_request_read_send(self.sysid, 1, name.encode(), -1)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = self.conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.2)
            if m is not None and m.param_id == name:
                return m.param_value          # ArduPilot: a plain float (C cast)
        return None

    # high-rate streams the daemon does not read: stopped on its link while it flies, restored after
    UNUSED_STREAMS = ("ATTITUDE", "HIGHRES_IMU", "GLOBAL_POSITION_INT", "ATTITUDE_QUATERNION",
                      "LOCAL_POSITION_NED", "GPS_RAW_INT")

    def _request_streams(self) -> None:
        us = 1e6 / self.opts.rate
        names = ["ODOMETRY"] if self.ap is PX4 else ["ATTITUDE_QUATERNION", "LOCAL_POSITION_NED"]
        for name in names:
            mid = getattr(mavlink, f"MAVLINK_MSG_ID_{name}")
            self._command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, [float(mid), us, 0, 0, 0, 0, 0], wait=True,
                          must=False)
        self._stopped_streams = []
        if self.ap is PX4 and self.opts.quiet_link:
            for name in self.UNUSED_STREAMS:
                mid = getattr(mavlink, f"MAVLINK_MSG_ID_{name}")
                if self._command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, [float(mid), -1.0, 0, 0, 0, 0, 0],
                                 wait=True, must=False) == mavlink.MAV_RESULT_ACCEPTED:
                    self._stopped_streams.append(mid)
        self._command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                      [float(mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE), 1e5, 0, 0, 0, 0, 0], wait=True, must=False)

    def _arm(self) -> None:
        self.phase = Phase.ARM
        self._progress("arming")
        self._command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0, 0, 0, 0, 0, 0], wait=True,
                      hint="check the autopilot's pre-arm messages above")
        self._wait(lambda: self.armed, 5.0, "the heartbeat to show armed", "", wall=True)

    def _set_mode(self, name: str) -> None:
        if name == "offboard":
            self.phase = Phase.OFFBOARD
            self._progress(f"switching to {self.ap.offboard_label}")
        self._command(mavlink.MAV_CMD_DO_SET_MODE, self.ap.set_mode_params(name, self.armed), wait=True,
                      hint=f"the autopilot refused mode {name}")

    # ------------------------------------------------------------------ commands
    def _command(self, cmd: int, params: list, wait: bool = True, must: bool = True, hint: str = "",
                 timeout: float = 0.5, retries: int = 3) -> int | None:
        """COMMAND_LONG with MAVSDK's retry policy (0.5 s, 3 retries); the stream goes on meanwhile."""
        p = _Pending()
        self.pending[cmd] = p
        for attempt in range(retries + 1):
            self.conn.mav.command_long_send(self.sysid, 1, cmd, attempt, *params)
            if not wait:
                return None
            end = time.monotonic() + timeout
            while time.monotonic() < end and p.result is None:
                self._service(0.02)
            if p.result is not None:
                break
        if p.result is None:
            if must:
                raise Abort(ExitStatus.PHASE_FAILED, f"no answer to command {cmd} after {retries + 1} tries: "
                                                     f"is the link up?")
            return None
        if p.result != mavlink.MAV_RESULT_ACCEPTED and must:
            name = mavlink.enums["MAV_RESULT"][p.result].name if p.result in mavlink.enums["MAV_RESULT"] else p.result
            raise Abort(ExitStatus.PHASE_FAILED, f"command {cmd} {name}{': ' + hint if hint else ''}")
        return p.result

    def _wait(self, pred, timeout: float, what: str, hint: str, wall: bool = False, t_from: float | None = None):
        """Service the link until ``pred()``; ``timeout`` in autopilot seconds (wall seconds if ``wall``)."""
        w0 = time.monotonic()
        a0 = self.state.t if t_from is None else t_from
        while not pred():
            self._service(0.05)
            elapsed = (time.monotonic() - w0) if (wall or math.isnan(a0)) else (self.state.t - a0)
            if elapsed > timeout or (not wall and time.monotonic() - w0 > 10 * timeout + 30):
                raise Abort(ExitStatus.PHASE_FAILED, f"{self.phase.value}: timed out after {timeout:g} s waiting "
                                                     f"for {what}{'; ' + hint if hint else ''}")

    # ------------------------------------------------------------------ the loop body
    def _service(self, timeout: float) -> None:
        if self.interrupted:
            raise Abort(ExitStatus.INTERRUPTED, f"interrupted (Ctrl-C) in phase {self.phase.value}")
        now = time.monotonic()
        if now - self._hb_sent >= 1.0:
            self._hb_sent = now
            self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                         mavlink.MAV_STATE_ACTIVE)
        msg = self.conn.recv_match(blocking=True, timeout=timeout)
        if msg is not None:
            self._rx_wall = time.perf_counter()
            self._handle(msg)
        if (self.phase not in (Phase.CONNECT, Phase.DONE) and self.state.samples > 0
                and self.state.age_wall("ODOMETRY" if self.state.used == "odometry" else "ATTITUDE_QUATERNION")
                > self.opts.telemetry_timeout):
            raise Abort(ExitStatus.TELEMETRY_LOST, f"telemetry lost in phase {self.phase.value}: no state for more "
                                                   f"than {self.opts.telemetry_timeout:g} s")

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.get_srcComponent() != 1 or msg.type in (mavlink.MAV_TYPE_GCS, mavlink.MAV_TYPE_ONBOARD_CONTROLLER):
                return
            if self.ap is not None and msg.get_srcSystem() != self.sysid:
                return
            self.hb, self.hb_wall = msg, time.monotonic()
            self.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            if (self.ap is not None and self.phase in (Phase.TAKEOFF, Phase.SETTLE, Phase.TRAJECTORY, Phase.HOVER)
                    and not self.ap.in_offboard(msg)):
                raise Abort(ExitStatus.LEFT_OFFBOARD,
                            f"{self.ap.name} left {self.ap.offboard_label} by itself in phase {self.phase.value}: "
                            f"now {self.ap.mode_name(msg.custom_mode)}{'' if self.armed else ', disarmed'} "
                            f"(failsafe or pilot); commanding stopped")
            return
        if kind == "COMMAND_ACK":
            p = self.pending.get(msg.command)
            if p is not None and msg.result != mavlink.MAV_RESULT_IN_PROGRESS:
                p.result = msg.result
            return
        if kind == "STATUSTEXT":
            log.warning("autopilot: %s", msg.text)
            print(f"   autopilot says: {msg.text}", flush=True)
            return
        if kind == "EXTENDED_SYS_STATE":
            self.landed_state = msg.landed_state
            return
        if kind == "ACTUATOR_OUTPUT_STATUS":
            n = min(msg.active, len(self.rotor_u))
            self.rotor_u[:n] = msg.actuator[:n]
            return
        if self.state.handle(msg):
            self._on_state()

    def _on_state(self) -> None:
        st = self.state
        t = st.t
        dt = t - self._t_last if math.isfinite(self._t_last) else 1.0 / self.opts.rate
        if dt <= 0.0:
            return                                 # a repeated or reordered sample
        self._t_last = t
        dt = min(dt, 0.1)
        if self.ap is None or self.phase in (Phase.CONNECT, Phase.LAND, Phase.DONE):
            return
        if self.phase in (Phase.PRESTREAM, Phase.ARM, Phase.OFFBOARD):
            self._send_idle(st)
            return
        if self.phase is Phase.TRAJECTORY:
            tt = t - self.t0
            o = self.ctrl.update(tt, st.x, st.v, st.R, st.omega, dt)
            self.traj_steps += 1
            if o.valid:
                if o.theta_c > self.max_theta_c:
                    self.max_theta_c = o.theta_c
                if tt >= self._next_log - 1e-9 and self.nrow < self.rows.shape[0]:
                    fill_row(self.rows[self.nrow], tt, st.x, st.R, self.ctrl.last_reference, o,
                             self.sc.g, float(self.traj.Omega_d(tt)) if hasattr(self.traj, "Omega_d") else math.nan,
                             self.geo.omega_max * np.sqrt(np.clip(self.rotor_u, 0, 1)), 0)
                    self.nrow += 1
                    self._next_log += LOG_DT
        else:
            o = self.hold.update(t, st.x, st.v, st.R, st.omega, dt)
        if not o.valid:
            raise Abort(ExitStatus.PHASE_FAILED, f"the control law's output is invalid in phase {self.phase.value}: "
                                                 f"{o.reason}")
        self._send(o)
        if t >= self._mcap_next:
            self._mcap_next = t + MCAP_DT
            c = self.ctrl if self.phase is Phase.TRAJECTORY else self.hold
            self.mcap.control_step(int(round(t * 1e9)), t - (self.t0 if self.phase is Phase.TRAJECTORY else 0.0),
                                   st.x, st.R, c.last_reference, o, self.sc.g, self.rotor_u)
        if (self.phase is Phase.TAKEOFF and self.opts.mode == "attitude" and not self._estimated
                and self.state.t >= self.hold_ref.duration and np.linalg.norm(self.state.v) < 0.2):
            self._settle_cz.append(o.f_c[2])          # steady hover at the end of the take-off
        self.steps += 1
        self.latency_us.append((time.perf_counter() - self._rx_wall) * 1e6)

    # ------------------------------------------------------------------ setpoints
    def _send_idle(self, st) -> None:
        if self.opts.mode == "actuator":
            self.conn.mav.set_actuator_control_target_send(0, 0, self.sysid, 1, [0.0] * 8)
            return
        yaw = math.atan2(st.R[1, 0], st.R[0, 0])
        q = frames.q_ned_frd_from_R_enu_flu(rot_z(yaw))
        if self.ap is PX4 and not self.sc.vehicle.coplanar:
            self.conn.mav.set_attitude_target_send(self._tms(), self.sysid, 1, 39, list(q), 0, 0, 0, 0.0,
                                                   [0.0, 0.0, 0.0])
        else:
            self.conn.mav.set_attitude_target_send(self._tms(), self.sysid, 1, 7, list(q), 0, 0, 0, 0.0)

    def _tms(self) -> int:
        return int(self.state.t * 1000.0) & 0xFFFFFFFF if math.isfinite(self.state.t) else 0

    def _send(self, o) -> None:
        if self.opts.mode == "actuator":
            allocate(self.geo.A, o.f_c, o.tau_c, self.geo.omega_max, self._w)
            u = (self._w / self.geo.omega_max) ** 2            # relative thrust per rotor
            self.conn.mav.set_actuator_control_target_send(int(self.state.t * 1e6), 0, self.sysid, 1,
                                                           list(u) + [0.0] * (8 - len(u)))
            return
        q = list(frames.q_ned_frd_from_R_enu_flu(o.R_p))              # q = R_p, FRD -> NED
        w = frames.frd_from_flu(o.omega_p)                            # body rates = omega_p, FRD
        f_frd = frames.frd_from_flu(o.f_c) / self.thrust_gain       # f_c [N, FRD], corrected by the estimate
        if self.ap is ARDUPILOT:
            thrust = float(np.clip(-f_frd[2] / self.sc.vehicle.thrust_max, 0.0, 1.0))
            self.conn.mav.set_attitude_target_send(self._tms(), self.sysid, 1, 7, q, 0, 0, 0, thrust)
            return
        rates = (0.0, 0.0, 0.0)
        if self.opts.rates_feedforward:
            rates = (float(w[0]), float(w[1]), float(w[2]))
        if self.sc.vehicle.coplanar:
            thrust = float(np.clip(-f_frd[2] / self.newtons_per_unit_frd[2], 0.0, 1.0))
            mask = 0 if self.opts.rates_feedforward else 7
            self.conn.mav.set_attitude_target_send(self._tms(), self.sysid, 1, mask, q, *rates, thrust)
        else:
            tb = np.clip(f_frd / self.newtons_per_unit_frd, -1.0, 1.0)                  # per-axis normalisation (PX4 v1.14)
            mask = 32 if self.opts.rates_feedforward else 39
            self.conn.mav.set_attitude_target_send(self._tms(), self.sysid, 1, mask, q, *rates, 0.0,
                                                   [float(tb[0]), float(tb[1]), float(tb[2])])

    def _estimate_hover_thrust(self) -> None:
        """In a steady hover the delivered force is m g: if the law asked for f_z [N] through the
        current map, the vehicle delivers ``m g / f_z`` times what the map assumes."""
        self._estimated = True
        cz = np.array(self._settle_cz[len(self._settle_cz) // 2:])      # the second half of the samples
        f_nom = float(np.mean(cz))
        if f_nom <= 0:
            return
        self.thrust_gain = float(np.clip(self.thrust_gain * self.sc.vehicle.mass * self.sc.g / f_nom, 0.5, 2.0))
        self._progress(f"hover thrust estimate: the vehicle delivers {self.thrust_gain:.3f} x the nominal thrust "
                       f"map (normalised hover thrust {self.sc.vehicle.mass * self.sc.g / (self.newtons_per_unit_frd[2] * self.thrust_gain):.3f})")

    # ------------------------------------------------------------------ stopping
    def _safe_stop(self, status: ExitStatus) -> None:
        """Hold (PX4) or Land (ArduPilot) after an abort, unless the autopilot already took
        over by itself: its failsafe or pilot's choice stands."""
        if self.conn is None or self.ap is None or self.hb is None:
            return
        if not self.armed or status is ExitStatus.LEFT_OFFBOARD:
            return
        mode = self.ap.abort_mode
        print(f"offboard-vtol: commanding {mode}", flush=True)
        try:
            self.conn.mav.command_long_send(self.sysid, 1, mavlink.MAV_CMD_DO_SET_MODE, 0,
                                            *self.ap.set_mode_params(mode, True))
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                m = self.conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.1)
                if m is not None and m.command == mavlink.MAV_CMD_DO_SET_MODE:
                    print(f"offboard-vtol: {mode} {'accepted' if m.result == 0 else f'refused ({m.result})'}")
                    break
        except OSError as e:
            print(f"offboard-vtol: could not command {mode}: {e}")

    def _restore_streams(self) -> None:
        """Give the link back its default streams (and ODOMETRY its default rate)."""
        if self.conn is None or self.ap is None:
            return
        ids = list(getattr(self, "_stopped_streams", [])) + [mavlink.MAVLINK_MSG_ID_ODOMETRY]
        for mid in ids:
            try:
                self.conn.mav.command_long_send(self.sysid, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                float(mid), 0.0, 0, 0, 0, 0, 0)
            except OSError:
                return

    def _write(self, status: ExitStatus, reason: str) -> None:
        if self.nrow == 0 and status is not ExitStatus.OK:
            return
        rec = FlightRecord(status="completed" if status is ExitStatus.OK else "aborted", reason=reason,
                           t_end=float(self.rows[self.nrow - 1, 0]) if self.nrow else 0.0,
                           columns=columns(self.sc.vehicle.rotors.count), rows=self.rows[:self.nrow],
                           max_theta_c=self.max_theta_c, steps=self.traj_steps, controller_steps=self.traj_steps,
                           clip_steps=0, clip_count=0, projection_clamps=self.ctrl.projection_clamps,
                           wall_s=getattr(self, "wall_s", 0.0),
                           meta={"source": "offboard-vtol fly", "autopilot": self.ap.name if self.ap else None,
                                 "mode": self.opts.mode, "rate_hz": self.opts.rate, "e_v_dot": self.sc.e_v_dot,
                                 "offset_m": list(self.offset), "exit_status": int(status),
                                 "state_source": self.state.used,
                                 "trajectory_wall_s": getattr(self, "trajectory_wall_s", None),
                                 "cycle_latency_median_us": float(np.median(self.latency_us)) if self.latency_us else None,
                                 "cycle_latency_p99_us": float(np.percentile(self.latency_us, 99)) if self.latency_us else None})
        summary, written, _ = write_outputs(self.sc, rec, self.log_dir, figures=self.opts.figures)
        self.summary = summary
        for p in written:
            print(f"wrote {p}")
