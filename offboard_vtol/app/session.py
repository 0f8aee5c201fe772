"""One flight's session with the autopilot: the link serviced, the law run on every state sample.

:class:`Session` is what :mod:`offboard_vtol.app.flight`'s phase script drives. It
owns no socket, no clock and no file: the ``link`` (``send(msg)``, ``recv(timeout)``),
the ``clock`` (seconds) and the :class:`~offboard_vtol.logs.record.FlightLogger` are
injected, so the same flight runs on a real vehicle (a pymavlink connection and the
wall clock, :mod:`offboard_vtol.app.daemon`) and in lockstep with the simulator
(:mod:`sim_bridge.lockstep`).

Every state sample (ODOMETRY, or ATTITUDE_QUATERNION with LOCAL_POSITION_NED) runs the
law once in the autopilot's time and sends one setpoint: take-off, settling and
hovering fly the same law with the static planner and the onboard gains on a smooth
:class:`~offboard_vtol.law.trajectories.Transfer`; the trajectory flies the
scenario's own controller. Messages from the autopilot update the heartbeat, the
arming state, the landed state, command acknowledgements and parameter reads.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from .. import Controller
from ..config import ONBOARD_GAINS, load_gains
from ..law.predict import predict_state
from ..law.reference import A_D, PSI, REF_SIZE, V_D, X_D
from ..law.trajectories import Transfer
from ..link import frames, setpoints
from ..link.autopilots import ARDUPILOT, PX4, Autopilot, autopilot_for
from ..link.commands import CommandClient
from ..link.dialect import MAV_RESULT_NAMES, SAT_SIZE, mavlink, plain_v2
from ..link.imu import MeasuredAcceleration
from ..link.latency import InFlight, LinkClock
from ..link.peers import PeerFilter
from ..link.state import StateTracker
from ..link.statustext import TextJoiner
from ..logs import mcapfile, record
from ..vehicle import RotorGeometry, allocate, px4_thrust_scale
from ..vehicle.hover_thrust import HoverThrustEstimator
from . import cycle, verdict
from .options import FlyOptions
from .status import FLYING, Abort, ExitStatus, Phase
from .verdict import FlightJudge, Verdict

HTE_PHASES = (Phase.TAKEOFF, Phase.SETTLE, Phase.TRAJECTORY, Phase.HOVER)  # airborne phases the estimate learns in

log = logging.getLogger("offboard-vtol")

__all__ = ["Session"]

# the phases whose state samples the law answers (on_state)
_LAW_PHASES = frozenset(Phase) - {Phase.CONNECT, Phase.PRESTREAM, Phase.ARM, Phase.OFFBOARD, Phase.LAND, Phase.DONE}
_NO_LEAD = np.zeros(3)


class Session:
    """The daemon's side of one flight. See the module docstring."""

    def __init__(self, sc, opts: FlyOptions, link, clock: Callable[[], float], logger, say=None):
        self.sc, self.opts, self.link, self.clock, self.logger = sc, opts, link, clock, logger
        self.say = say or (lambda text: print(text, flush=True))
        veh = sc.vehicle
        self.geo = RotorGeometry(veh.rotors)
        self.newtons_per_unit_frd = px4_thrust_scale(self.geo)  # N per unit normalised thrust, FRD axes
        self.thrust_gain = 1.0  # hover-thrust estimate: delivered / nominal
        self.offset = np.array(sc.fly.offset, dtype=float)
        self.traj = sc.build_trajectory(sc.fly.offset)
        # e_v_dot: measured takes the acceleration from HIGHRES_IMU (link/imu.py); the controller is built
        # with the model as its source and given the estimate on every step that has one (the steps
        # without one are counted and said, never silent)
        self.ctrl = Controller(veh, sc.gains, self.traj, planner=sc.planner, g=sc.g)
        self.e_v_dot_measured = sc.e_v_dot == "measured"
        # the in-flight hover thrust estimate (vehicle/hover_thrust.py) reads the IMU too
        self.hte = HoverThrustEstimator() if opts.estimate_hover_thrust else None
        self._hte_t_us = 0
        need_imu = self.e_v_dot_measured or self.hte is not None
        self.imu = MeasuredAcceleration(veh.mass, sc.g, opts.imu_tau_s) if need_imu else None
        self.imu_missing_steps = 0
        self._f_c_sent = np.array([0.0, 0.0, veh.mass * sc.g])  # N, FLU: the force of the last setpoint
        # latency compensation: the autopilot's clock (TIMESYNC) and the setpoints in flight
        self.linkclock = LinkClock()
        self.inflight = InFlight()
        self._ts_sent = -math.inf
        self._ref_log = np.zeros(REF_SIZE)
        self.horizons_us: deque[int] = deque(maxlen=200_000)
        self.hold_ref = Transfer((0.0, 0.0, 0.0))
        hold_gains = load_gains(opts.hold_gains or ONBOARD_GAINS)
        if not hold_gains.terms.any and sc.gains.terms.any:
            # the scenario's terms beyond the paper fly the take-off, hover and landing too
            hold_gains = dataclasses.replace(hold_gains, terms=sc.gains.terms)
        self.hold = Controller(veh, hold_gains, self.hold_ref, planner="static", g=sc.g)
        self.T = sc.duration if opts.duration is None else float(opts.duration)
        self.state = StateTracker()
        self.peers = PeerFilter(opts.target_system, opts.target_component)
        self.texts = TextJoiner()
        self.health: dict[str, Any] = {}  # the latest GPS_RAW_INT, SYS_STATUS, EKF_STATUS_REPORT
        self.changed_params: dict[str, tuple[float, int]] = {}  # name -> the value to restore, its type
        self.origin_source = "local origin"  # fly.offset is from: HOME_POSITION, or the position at arming
        self.judge = FlightJudge(sc.fly.verdict, opts.expected_max_error_m, judge_latency=opts.wall_clock)
        self.verdict: Verdict | None = None
        self._progress_next_us = 0
        self.phase = Phase.CONNECT
        self.identified = False  # the autopilot's heartbeat came and its adapter is chosen
        self.ap: Autopilot = PX4  # the adapter (PX4 until identified)
        self.sysid = 1
        self.hb: Any = None  # the autopilot's last HEARTBEAT
        self.armed = False
        self.landed_state = 0
        self.cmds = CommandClient(lambda msg: self.link.send(msg), self.sysid, 1)
        self.interrupted = False
        self._hb_sent = -math.inf
        self._hb_sent_us = 0  # autopilot time of our last heartbeat [us]
        self._t_last_us: int | None = None
        self._setpoint: Any = None  # the cycle's setpoint, sent last (see service)
        self._pending_log: tuple | None = None  # the cycle's log step, after its setpoint (see flush_log)
        self._pending_judge: tuple[int, float, Any, Any] | None = None  # _judge's arguments, after the setpoint
        self.streaming = False  # setpoints are being sent for every state sample
        self.t0 = math.nan  # s, flight clock at the trajectory's start
        self.t0_us = 0  # us, autopilot time at the trajectory's start
        self.traj_steps = 0
        self.steps = 0
        self.latency_us: list[float] = []
        self._rx_wall = 0.0
        self._settle_cz: list[float] = []
        self.estimated = False
        self.stopped_streams: list[int] = []
        self.trajectory_wall_s: float | None = None
        self._path_due = False
        self._last_text, self._text_repeats = "", 0
        self.lead_s: np.ndarray | None = None  # PX4's attitude lead per body axis [s] (see setpoints.px4_attitude)
        self._traj_wall0 = 0.0
        self.rotor_u = np.zeros(veh.rotors.count)
        self._rotor_speeds = np.zeros(veh.rotors.count)  # rad/s of rotor_u, for the logs (see _on_actuators)
        self._w = np.zeros(veh.rotors.count)
        # the common cycle in one compiled call (take, app/cycle.py): for PX4 attitude setpoints with
        # none of the law's extras that read more than the state sample (measured e_v_dot, the hover
        # thrust estimate, the latency compensation)
        self.fast_cycle = (
            opts.fast_cycle
            and opts.mode not in ("position", "actuator")
            and not self.e_v_dot_measured
            and self.hte is None
            and not opts.compensate_latency
        )
        self._px4_mask = setpoints.px4_attitude_mask(veh.coplanar, opts.rates_feedforward)  # the cycle's type_mask
        self._frame = np.empty(cycle.FRAME_SIZE, np.uint8)  # the cycle's setpoint frame (take), copied out at once
        self._abort: Abort | None = None  # a taken sample's invalid law output, raised by service
        self.taken = 0  # state samples answered by the common cycle

    @property
    def link(self):
        """The flight's link (an ``Endpoint``), which offers the session each datagram first (:meth:`take`)."""
        return self._link

    @link.setter
    def link(self, link) -> None:
        self._link = link
        if link is not None:
            link.take = self.take
            if link.offers_idle:
                link.idle = self.logger.background  # the log's deferred writes while the link waits

    # ------------------------------------------------------------------ talking
    def progress(self, text: str) -> None:
        t = self.state.t_autopilot
        stamp = "" if math.isnan(t) else f"[{t:8.3f} s] "  # no autopilot time before its first sample
        self.say(f"-- {stamp}{self.phase.value}: {text}")

    def warm_up(self) -> None:
        """Load every compiled kernel now: a first call in flight costs tens of milliseconds,
        seconds of simulated time at a high speed factor."""
        x, R = np.array([0.0, 0.0, 1.0]), np.eye(3)
        for c in (self.hold, self.ctrl):
            acc = np.zeros(3) if c.e_v_dot_source == "measured" else None
            c.evaluate(0.0, x, np.zeros(3), R, np.zeros(3), acc=acc)
            c.update(0.0, x, np.zeros(3), R, np.zeros(3), 0.004, acc=acc)
            c.reset()
        allocate(self.geo.A, np.array([0.0, 0.0, 9.81]), np.zeros(3), self.geo.omega_max, self._w)
        setpoints.px4_attitude_packed(
            0, 1, R, np.zeros(3), np.array([0.0, 0.0, 9.81]), self.newtons_per_unit_frd, self.sc.vehicle.coplanar
        ).pack(mavlink.MAVLink(None))  # its numbers, its payload and its frame
        frames.odometry_enu_flu(1.0, *([0.0] * 12))  # the state tracker's ODOMETRY kernels
        z = 0.0
        frames.odometry_state(1.0, z, z, z, z, z, z, z, z, z, z, z, z, True, np.zeros(3))  # pymavlink's message's
        frames.odometry_state_of_payload(bytes(233), True, np.zeros(3))  # decode_frame's ReceivedOdometry
        for c in (self.hold, self.ctrl):  # the common cycle's (take), refusing a datagram: nothing changes
            cycle.odometry_cycle(
                bytes(cycle.V2_OVERHEAD), 1, 1, self.state.origin, 0, 0, c._W, c._tp, c._code,
                self.newtons_per_unit_frd, 1.0, self.sc.vehicle.coplanar, True, _NO_LEAD, False, 1, 0,
                np.empty(SAT_SIZE, np.uint8), 0, 1, 191, self._frame,
            )  # fmt: skip
        self.traj.sample(0.0)
        self.traj.Omega_d(0.0)  # the flight record's (FlightLogger)
        mcapfile.warm_up(self.geo.n)  # the MCAP sample's numbers (McapRecorder.control_step_parts)
        record.warm_up(self.geo.n)  # a row's numbers (FlightLogger._fill)
        verdict.warm_up()  # the verdict's step (FlightJudge.step_at)
        self.hold_ref.sample(0.0)

    def identify(self) -> None:
        """The adapter for the autopilot whose heartbeat came, its system id, our ids."""
        self.ap = autopilot_for(self.hb.autopilot, self.opts.autopilot)
        self.sysid = self.hb.get_srcSystem()
        if not self.opts.source_system:
            self.link.src_system = self.sysid
        self.cmds.target_system = self.sysid
        self.identified = True

    # ------------------------------------------------------------------ the loop body
    def service(self, timeout: float) -> None:
        """Send our heartbeat when due, handle the next message, check the telemetry's age."""
        if self.interrupted:
            raise Abort(ExitStatus.INTERRUPTED, f"interrupted (Ctrl-C) in phase {self.phase.value}")
        now = self.clock()
        t_ap = self.state.t_us
        # 1 Hz on our clock and on the autopilot's: a simulator running faster than real time
        # (PX4 in lockstep) must still see one heartbeat per second of its time
        if now - self._hb_sent >= 1.0 or t_ap - self._hb_sent_us >= 1_000_000:
            self._hb_sent, self._hb_sent_us = now, t_ap
            self.link.send(
                mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                    mavlink.MAV_AUTOPILOT_INVALID,
                    0,
                    0,
                    mavlink.MAV_STATE_ACTIVE,
                    3,
                )
            )
        if self.opts.compensate_latency and self.identified and now - self._ts_sent >= 1.0:
            self._ts_sent = now
            self.link.send(self.linkclock.request(int(now * 1e9)))
        self.cmds.tick(now)
        self._flush_setpoint()
        msg = self.link.recv(timeout)
        if msg is not None:
            self._rx_wall = time.perf_counter()
            self.handle(msg)
        elif self._abort is not None:  # a datagram taken whole (take) with the law's output invalid
            abort, self._abort = self._abort, None
            raise abort
        if (
            self.phase not in (Phase.CONNECT, Phase.DONE)
            and self.state.samples > 0
            and self.state.sample_age(self.clock()) > self.opts.telemetry_timeout
        ):
            raise Abort(
                ExitStatus.TELEMETRY_LOST,
                f"telemetry lost in phase {self.phase.value}: no state for more than {self.opts.telemetry_timeout:g} s",
            )

    def _flush_setpoint(self) -> None:
        """Send the cycle's setpoint last, after the commands the cycle started: a lockstep
        simulator that steps on the setpoint then has everything the daemon said at that time."""
        if self._setpoint is not None:
            self.link.send(self._setpoint)
            self._setpoint = None
            self.latency_us.append((time.perf_counter() - self._rx_wall) * 1e6)
        self.flush_log()

    def flush_log(self, judge: bool = True) -> None:
        """Log the last state sample's step and feed the verdict its error (both held by :meth:`on_state`
        until its setpoint is out: the setpoint leaves without waiting for the CSV row, the MCAP topics
        and the verdict, and a lockstep simulator steps while they are done). Everything they read is
        still as it was: the next sample is not read before this runs. ``judge=False`` (the flight is
        over): the verdict's step without ``--abort-on-degraded``'s check, which would abort."""
        args = self._pending_log
        if args is not None:
            self._pending_log = None
            step_args, step_kw = args
            self.logger.step(*step_args, **step_kw)
            if not self._link.offers_idle:
                self.logger.background(record.SAMPLE_PARTS)  # a sample's messages a cycle; else the link's idle
        j = self._pending_judge
        if j is not None:
            self._pending_judge = None
            t_us, tc, x, x_d = j
            self._judge(t_us, tc, x, x_d, check=judge)  # after the row: a breach aborts with this step logged

    def wait(
        self, pred, timeout: float, what: str, hint: str, autopilot_time: bool = False, t_from: float | None = None
    ) -> None:
        """Service the link until ``pred()``; ``timeout`` in clock seconds, or autopilot seconds."""
        c0 = self.clock()
        a0 = self.state.t if t_from is None else t_from
        while not pred():
            self.service(0.05)
            use_clock = not autopilot_time or math.isnan(a0)
            elapsed = (self.clock() - c0) if use_clock else (self.state.t - a0)
            if elapsed > timeout or (not use_clock and self.clock() - c0 > 10 * timeout + 30):
                raise Abort(
                    ExitStatus.PHASE_FAILED,
                    f"{self.phase.value}: timed out after {timeout:g} s waiting "
                    f"for {what}{'; ' + hint if hint else ''}",
                )

    def command(self, cmd: int, params: list, must: bool = True, hint: str = "") -> int | None:
        """COMMAND_LONG with MAVSDK's retry policy; the setpoint stream goes on meanwhile."""
        p = self.cmds.start(cmd, params, self.clock())
        while not p.done:
            self.service(0.02)
        if p.result is None:
            if must:
                raise Abort(
                    ExitStatus.PHASE_FAILED, f"no answer to command {cmd} after {p.tries} tries: is the link up?"
                )
            return None
        if p.result != mavlink.MAV_RESULT_ACCEPTED and must:
            name = MAV_RESULT_NAMES.get(p.result, p.result)
            raise Abort(ExitStatus.PHASE_FAILED, f"command {cmd} {name}{': ' + hint if hint else ''}")
        return p.result

    def read_param(self, name: str) -> float | None:
        r = self.cmds.read_param(name, self.clock())
        while not r.done:
            self.service(0.02)
        return r.value

    def write_param(self, name: str, field: float, ptype: int) -> float | None:
        """PARAM_SET ``field`` (the float field as this autopilot encodes it); the value echoed, or None."""
        r = self.cmds.write_param(name, field, ptype, self.clock())
        while not r.done:
            self.service(0.02)
        return r.value

    def restore_params(self) -> None:
        """Put back the parameters the flight changed (--set-guid-options), whatever the flight's end."""
        while self.changed_params:
            name, (field, ptype) = self.changed_params.popitem()
            got = self.write_param(name, field, ptype)
            self.say(
                f"   {name} restored to {field:g}" if got == field else f"   could not restore {name} to {field:g}"
            )

    def handle(self, msg) -> None:
        # the held log and verdict steps before a message changes what they read (a safety net: service
        # flushes them with the setpoint, before it reads the next message)
        if self._pending_log is not None or self._pending_judge is not None:
            self.flush_log()
        kind = msg.get_type()
        pinned = self.peers.pinned
        if not self.peers.accept(msg):  # another system, or anything before the autopilot's first heartbeat
            return
        if not pinned:  # the autopilot's first heartbeat: the link talks to where it came from, only
            sender = getattr(msg, "sender", None)
            if sender is not None:
                self.link.pin(sender)
                sysid, comp = msg.get_srcSystem(), msg.get_srcComponent()
                self.say(f"   autopilot: system {sysid} component {comp} at {sender[0]}:{sender[1]}; link pinned there")
        if kind == "ODOMETRY":  # the state sample, most messages: straight to the state (no branch below is its)
            sampled = self.state.handle(msg, self.clock())
            if sampled:
                self.on_state()
            return
        if kind == "HEARTBEAT":
            if not self.peers.is_autopilot_heartbeat(msg):
                return  # the autopilot system's other heartbeats (a GCS type, say) are not its mode
            self.hb = msg
            self.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            if self.identified and self.phase in FLYING and not self.ap.in_offboard(msg):
                raise Abort(
                    ExitStatus.LEFT_OFFBOARD,
                    f"{self.ap.name} left {self.ap.offboard_label} by itself in phase {self.phase.value}: "
                    f"now {self.ap.mode_name(msg.custom_mode)}{'' if self.armed else ', disarmed'} "
                    f"(failsafe or pilot); commanding stopped",
                )
            return
        if kind == "COMMAND_ACK":
            self.cmds.on_ack(msg)
            return
        if kind == "PARAM_VALUE":
            self.cmds.on_param(msg)
            return
        if kind == "STATUSTEXT":
            text = self.texts.feed(msg)  # long texts come in chunks: said once whole
            if text is None:
                return
            if text == self._last_text:  # a retried command's refusal: once, then counted
                self._text_repeats += 1
                return
            if self._text_repeats:
                self.say(f"   (and {self._text_repeats} more times)")
            self._last_text, self._text_repeats = text, 0
            log.debug("autopilot: %s", text)
            self.say(f"   autopilot says: {text}")
            return
        if kind == "EXTENDED_SYS_STATE":
            self.landed_state = msg.landed_state
            return
        if kind == "HOME_POSITION":
            self.on_home(msg)
            return
        if kind in ("GPS_RAW_INT", "SYS_STATUS", "EKF_STATUS_REPORT"):
            self.health[kind] = msg  # what the wait for the estimate says is missing
        if kind == "TIMESYNC":
            if self.opts.compensate_latency and self.identified and msg.get_srcSystem() == self.sysid:
                reply = self.linkclock.on_timesync(msg, int(self.clock() * 1e9))
                if reply is not None:
                    self.link.send(reply)
            return
        if kind == "HIGHRES_IMU":
            if self.imu is not None and (not self.identified or msg.get_srcSystem() == self.sysid):
                self.imu.on_imu(msg)
            return
        if kind == "ACTUATOR_OUTPUT_STATUS":
            n = min(msg.active, len(self.rotor_u))
            self.rotor_u[:n] = msg.actuator[:n]
            self._rotor_speeds = self.geo.omega_max * np.sqrt(np.clip(self.rotor_u, 0, 1))  # when they change
            return
        if self.state.handle(msg, self.clock()):
            self.on_state()

    # ------------------------------------------------------------------ the law, per state sample
    def take(self, data: bytes) -> bool:
        """The link's offer of a datagram from the pinned autopilot before it is parsed: True when
        it is a state sample this cycle answers in one compiled call (:func:`cycle.odometry_cycle`),
        with everything :meth:`handle` and :meth:`on_state` do for it done (the state, the law, the
        setpoint, the held log and verdict steps); False with nothing done, for the message's way.
        The link counts and records a taken datagram as it would have parsed it. The setpoint goes out
        at once, before the bookkeeping, when nothing that :meth:`service` sends before it is due (our
        heartbeat, a command's retry); else it is held for service like any other."""
        if not cycle.could_be_odometry(data):  # the kernel's refusal, without the Python before it
            return False
        phase = self.phase
        if not self.fast_cycle or not self.identified or phase not in _LAW_PHASES or self.ap is not PX4:
            return False
        st, peers, t_last = self.state, self.peers, self._t_last_us
        if t_last is None or st.t0_us is None or peers.target_system is None or st.source == "attitude":
            return False
        in_traj = phase is Phase.TRAJECTORY
        c = self.ctrl if in_traj else self.hold
        if c._code < 0 or c._measured:
            return False
        self._rx_wall = time.perf_counter()
        if self._pending_log is not None or self._pending_judge is not None:
            self.flush_log()  # handle's: the held steps read what the law is about to rewrite
        coplanar, rates, mask = self.sc.vehicle.coplanar, self.opts.rates_feedforward, self._px4_mask
        payload = np.empty(SAT_SIZE, np.uint8)
        lead = self.lead_s
        link = self._link
        mav = link.mav
        status, t_us, s, reason, ms, numbers, ok, n = cycle.odometry_cycle(
            data, peers.target_system, peers.target_component, st.origin, t_last,
            self.t0_us if in_traj else st.t0_us, c._W, c._tp, c._code, self.newtons_per_unit_frd,
            float(self.thrust_gain), coplanar, rates, _NO_LEAD if lead is None else lead, lead is not None,
            self.sysid, mask, payload, mav.seq, mav.srcSystem, mav.srcComponent, self._frame,
        )  # fmt: skip
        if status < 0:
            return False
        now = self.clock()
        if status == cycle.TAKEN:
            at_once = (
                self._setpoint is None
                and not self.interrupted
                and not self.cmds.pending
                and not self.cmds.params
                and now - self._hb_sent < 1.0
                and t_us - self._hb_sent_us < 1_000_000
            )  # nothing else service would send first (its heartbeat, the commands' retries): out at once
            if at_once and n and link.sends_frames and plain_v2(mav):  # framed in the cycle, the link's next number
                link.send_frame(self._frame[:n].tobytes())
            else:  # packed by the link, with the number it goes out with
                sp = setpoints.packed_attitude_target(ms, self.sysid, mask, coplanar, numbers, payload if ok else None)
                if at_once:
                    link.send(sp)
                else:
                    self._setpoint = sp  # after what is due (service)
            if at_once:
                self.latency_us.append((time.perf_counter() - self._rx_wall) * 1e6)
        st.keep_odometry(t_us, s, now)  # StateTracker.handle's
        # on_state's
        self._t_last_us = t_us
        tc = (t_us - self.t0_us) * 1e-6 if in_traj else st.t
        o = c._out
        o.t = tc
        judged: tuple[int, float, Any, Any] | None = None
        if in_traj:
            self.traj_steps += 1
            judged = (t_us, tc, st.x, c._ref[X_D])
        if status == cycle.TAKEN_INVALID:
            self._abort = self._invalid_output(o, judged)
            return True
        self._f_c_sent[:] = o.f_c  # _send's
        self._hold_step(tc, in_traj, c._ref, o, judged)
        self.taken += 1
        return True

    def _invalid_output(self, o, judged) -> Abort:
        """The abort for an invalid output of the law, the verdict's step for it taken first."""
        if judged is not None:
            self._judge(*judged)
        return Abort(
            ExitStatus.PHASE_FAILED, f"the control law's output is invalid in phase {self.phase.value}: {o.reason}"
        )

    def _hold_step(self, tc: float, in_traj: bool, ref, o, judged) -> None:
        """After the law's step: its log and verdict steps held until its setpoint is out (flush_log),
        the settling hover's thrust kept, the step counted."""
        tracker = self.state
        self._pending_judge = judged
        self._pending_log = (
            (tc, tracker.x, tracker.R, ref, o, self._rotor_speeds),
            {"t_ns": tracker.t_us * 1000, "rotor_commands": self.rotor_u, "keep_row": in_traj},
        )
        if (
            self.phase is Phase.TAKEOFF
            and self.opts.mode != "actuator"
            and not self.estimated
            and tracker.t >= self.hold_ref.duration
            and np.linalg.norm(tracker.v) < 0.2
        ):
            self._settle_cz.append(o.f_c[2])  # steady hover at the end of the take-off
        self.steps += 1

    def on_state(self) -> None:
        st = self.state
        t = st.t
        if self._t_last_us is not None and st.t_us <= self._t_last_us:
            return  # a repeated or reordered sample
        dt = (st.t_us - self._t_last_us) * 1e-6 if self._t_last_us is not None else 1.0 / self.opts.rate
        self._t_last_us = st.t_us
        dt = min(dt, 0.1)
        if not self.identified or self.phase in (Phase.CONNECT, Phase.LAND, Phase.DONE):
            return
        if self.phase in (Phase.PRESTREAM, Phase.ARM, Phase.OFFBOARD):
            self._send_idle()
            return
        in_traj = self.phase is Phase.TRAJECTORY
        c = self.ctrl if in_traj else self.hold
        tc = (st.t_us - self.t0_us) * 1e-6 if in_traj else t
        if self.hte is not None:
            self._hover_thrust_step(dt)
        acc = None
        if in_traj and self.e_v_dot_measured and self.imu is not None:
            b = c.zeta + c._out.f_ff if self.traj_steps else c.zeta
            acc = self.imu.estimate(st.t_us, st.R, self._f_c_sent, b)
            if acc is None:
                if not self.imu_missing_steps:
                    self.say(
                        f"   e_v_dot: no HIGHRES_IMU within {self.imu.max_age_us / 1e3:g} ms of the state at "
                        f"t = {st.t:.3f} s: the design model's e_v_dot for such steps (counted in the summary)"
                    )
                self.imu_missing_steps += 1
        x, v, R, w, t_eval = st.x, st.v, st.R, st.omega, tc
        compensate = self.opts.compensate_latency
        now_ns = int(self.clock() * 1e9) if compensate else 0  # the clock only where it is used
        if compensate and self.linkclock.valid:
            # evaluate the law where and when this setpoint will act (docs/law.md §9.5)
            R_ps, w_ps, f_cs, dts = self.inflight.segments(st.t_us, self.linkclock.horizon_us(now_ns, st.t_us))
            if len(dts):
                b = c.zeta + c._out.f_ff if c.invalid_count == 0 and self.steps else c.zeta
                x, v, R, w = predict_state(x, v, R, w, R_ps, w_ps, f_cs, dts, c.vehicle.mass, c.g, b, 2)
                t_eval = tc + float(dts.sum())
            self.horizons_us.append(int(round(float(dts.sum()) * 1e6)))
        o = c.update(t_eval, x, v, R, w, dt, acc)
        if compensate:
            self.inflight.add(self.linkclock.acts_at_us(now_ns), o.f_c, o.R_p, o.omega_p)
        ref = c.last_reference if t_eval == tc else c.reference(tc, self._ref_log)
        judged: tuple[int, float, Any, Any] | None = None
        if in_traj:
            self.traj_steps += 1
            judged = (st.t_us, tc, st.x, ref[X_D])  # this sample's own arrays: still as they are at flush_log
        if not o.valid:
            raise self._invalid_output(o, judged)
        self._send(o, ref if in_traj else None)
        self._hold_step(tc, in_traj, ref, o, judged)

    def missing(self) -> str:
        """What the autopilot still lacks before it streams a state: one line."""
        need = [n for n in self.ap.state_streams if self.state.age(n, self.clock()) == math.inf]
        out = [f"no {' + '.join(need)} yet" if need else "no complete state sample yet"]
        gps = self.health.get("GPS_RAW_INT")
        if gps is None:
            out.append("no GPS_RAW_INT heard")
        elif gps.fix_type < 3:
            out.append(f"GPS fix type {gps.fix_type} (3D needs 3), {gps.satellites_visible} satellites")
        ekf = self.health.get("EKF_STATUS_REPORT")
        if ekf is not None and not ekf.flags & 0x10:  # EKF_POS_HORIZ_ABS: an origin, an absolute position
            out.append("EKF without an absolute horizontal position (no origin yet)")
        st = self.health.get("SYS_STATUS")
        pre = mavlink.MAV_SYS_STATUS_PREARM_CHECK
        if st is not None and st.onboard_control_sensors_enabled & pre and not st.onboard_control_sensors_health & pre:
            out.append("pre-arm checks failing (SYS_STATUS)")
        return "; ".join(out)

    def on_home(self, msg) -> None:
        """HOME_POSITION before arming: the trajectory is placed from home (its local x, y, z),
        not from the autopilot's local origin (PX4's EKF origin sat 1.5 m below the ground)."""
        if self.armed or self.phase not in (Phase.CONNECT, Phase.PRESTREAM, Phase.ARM):
            return
        home = frames.enu_from_ned([msg.x, msg.y, msg.z])
        if not np.all(np.isfinite(home)):
            return
        self.set_origin(home, "HOME_POSITION")

    def set_origin(self, origin_enu, source: str) -> None:
        """The flight's origin in the local frame: every position the law and the logs see is from it."""
        self.state.set_origin(origin_enu)
        self.origin_source = source

    def _judge(self, t_us: int, tc: float, x, x_d, check: bool = True) -> None:
        """The verdict's step for the sample at ``x`` with the reference's ``x_d`` (``|e_x|`` in its
        compiled call), then :meth:`_judged`."""
        self.judge.step_at(t_us, tc, x, x_d)
        self._judged(t_us, check)

    def _judged(self, t_us: int, check: bool) -> None:
        """After the verdict's step: every 5 s of the trajectory a progress line with the error, the
        latency and the stream; with --abort-on-degraded (and ``check``), Hold as soon as a limit is broken."""
        j = self.judge
        if t_us >= self._progress_next_us:
            first = self._progress_next_us == 0
            self._progress_next_us = t_us + 5_000_000
            if not first:
                self.progress(j.progress_text(self._latency_p99_ms() if self.opts.wall_clock else None))
        if self.opts.abort_on_degraded and check:
            why = j.breach(self._latency_p99_ms() if self.traj_steps % 250 == 0 else None)
            if why is not None:
                raise Abort(ExitStatus.DEGRADED, f"degraded in flight: {why}; --abort-on-degraded: holding")

    def _latency_p99_ms(self) -> float | None:
        lat = self.latency_us[-2000:]
        return float(np.percentile(lat, 99)) * 1e-3 if lat else None

    def _hover_thrust_step(self, dt: float) -> None:
        """Feed the hover thrust estimate one new IMU sample while airborne (PX4's HTE does the same)."""
        imu, st, hte = self.imu, self.state, self.hte
        assert imu is not None and hte is not None
        if imu.f_frd is None or imu.t_us == self._hte_t_us or abs(st.t_us - imu.t_us) > imu.max_age_us:
            return
        if self.landed_state != mavlink.MAV_LANDED_STATE_IN_AIR or self.phase not in HTE_PHASES:
            return
        self._hte_t_us = imu.t_us
        y = float(imu.measured(st.R)[2]) + self.sc.g
        u = float((st.R @ self._f_c_sent)[2]) / (self.sc.vehicle.mass * self.thrust_gain)
        if hte.update(u, y, dt, float(st.v[2])):
            self.thrust_gain = hte.G

    def _send_idle(self) -> None:
        if not self.streaming:
            self.streaming = True
            self.state.rebase()  # the flight clock starts at the first sample answered with a setpoint
        t = self.state.t_us
        if self.opts.mode == "actuator":
            self._setpoint = setpoints.actuator_controls(t, self.sysid, np.zeros(self.geo.n))
            return
        R = self.state.R
        coplanar = self.sc.vehicle.coplanar or self.ap is not PX4
        self._setpoint = setpoints.px4_idle(t, self.sysid, math.atan2(R[1, 0], R[0, 0]), coplanar)

    def _send(self, o, ref=None) -> None:
        """The setpoint for the law's output (``--mode position`` in the trajectory: the reference
        ``ref`` for the autopilot's own controller); held until the cycle's other messages are out
        (:meth:`service`)."""
        t = self.state.t_us
        self._f_c_sent[:] = o.f_c
        if self.opts.mode == "position" and ref is not None:
            psi = ref[PSI]
            self._setpoint = setpoints.position_target(
                t, self.sysid, ref[X_D] + self.state.origin, ref[V_D], ref[A_D], float(psi[0]), float(psi[1])
            )
        elif self.opts.mode == "actuator":
            allocate(self.geo.A, o.f_c, o.tau_c, self.geo.omega_max, self._w)
            self._setpoint = setpoints.actuator_controls(t, self.sysid, (self._w / self.geo.omega_max) ** 2)
        elif self.ap is ARDUPILOT:
            self._setpoint = setpoints.ardupilot_attitude(
                t, self.sysid, o.R_p, o.f_c, self.sc.vehicle.thrust_max, self.thrust_gain
            )
        else:
            self._setpoint = setpoints.px4_attitude_packed(
                t,
                self.sysid,
                o.R_p,
                o.omega_p,
                o.f_c,
                self.newtons_per_unit_frd,
                self.sc.vehicle.coplanar,
                self.opts.rates_feedforward,
                self.thrust_gain,
                self.lead_s,
            )

    # ------------------------------------------------------------------ phase helpers
    def in_offboard(self) -> bool:
        return self.identified and self.hb is not None and self.ap.in_offboard(self.hb)

    def arm(self) -> None:
        """Arm; while the autopilot answers that it is not ready yet (TEMPORARILY_REJECTED, or
        ArduPilot's FAILED: its pre-arm checks), ask again every autopilot second for up to
        ``arm_timeout`` autopilot seconds (a PX4 just booted needs 20-35 s)."""
        self.phase = Phase.ARM
        self.progress("arming")
        hint = "check the autopilot's pre-arm messages above"
        t_first = self.state.t
        not_ready = (mavlink.MAV_RESULT_TEMPORARILY_REJECTED, mavlink.MAV_RESULT_FAILED)
        while True:
            r = self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0, 0, 0, 0, 0, 0], must=False)
            if r == mavlink.MAV_RESULT_ACCEPTED:
                break
            name = MAV_RESULT_NAMES.get(r, r) if r is not None else "no answer"
            if r not in not_ready or self.state.t - t_first > self.opts.arm_timeout:
                waited = f" for {self.state.t - t_first:.0f} s" if r in not_ready else ""
                raise Abort(ExitStatus.PHASE_FAILED, f"arming {name}{waited}: {hint}")
            if t_first == self.state.t:
                self.progress(f"not ready to arm ({name}): asking again for up to {self.opts.arm_timeout:g} s")
            t_next = self.state.t + 1.0
            self.wait(lambda t=t_next: self.state.t >= t, 10.0, "the autopilot's clock", "", autopilot_time=True)
        self.wait(lambda: self.armed, 5.0, "the heartbeat to show armed", "")

    def set_mode(self, name: str) -> None:
        if name == "offboard":
            self.phase = Phase.OFFBOARD
            self.progress(f"switching to {self.ap.offboard_label}")
        self.command(
            mavlink.MAV_CMD_DO_SET_MODE,
            self.ap.set_mode_params(name, self.armed),
            hint=f"the autopilot refused mode {name}",
        )

    def request_streams(self) -> None:
        """The state's streams at the control rate; the unused high-rate ones stopped on this link."""
        us = 1e6 / self.opts.rate
        for name in self.ap.state_streams + (("HIGHRES_IMU",) if self.imu is not None else ()):
            self.command(
                mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                [float(getattr(mavlink, f"MAVLINK_MSG_ID_{name}")), us],
                must=False,
            )
        self.stopped_streams = []
        if self.opts.quiet_link:
            for name in self.ap.quiet_streams:
                if name == "HIGHRES_IMU" and self.imu is not None:
                    continue
                mid = getattr(mavlink, f"MAVLINK_MSG_ID_{name}")
                if (
                    self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, [float(mid), -1.0], must=False)
                    == mavlink.MAV_RESULT_ACCEPTED
                ):
                    self.stopped_streams.append(mid)
        self.command(
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, [float(mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE), 1e5], must=False
        )

    def restore_streams(self) -> None:
        """Give the link back its default streams (and the state's their default rates)."""
        if not self.identified:
            return
        names = self.ap.state_streams + (("HIGHRES_IMU",) if self.imu is not None else ())
        ids = self.stopped_streams + [getattr(mavlink, f"MAVLINK_MSG_ID_{n}") for n in names]
        for mid in ids:
            try:
                self.cmds.fire(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, [float(mid), 0.0])
            except OSError:
                return

    def estimate_hover_thrust(self) -> None:
        """In a steady hover the delivered force is m g: if the law asked for f_z [N] through the
        current map, the vehicle delivers ``m g / f_z`` times what the map assumes."""
        self.estimated = True
        cz = np.array(self._settle_cz[len(self._settle_cz) // 2 :])  # the second half of the samples
        f_nom = float(np.mean(cz)) if len(cz) else 0.0
        if f_nom <= 0:
            return
        mg = self.sc.vehicle.mass * self.sc.g
        self.thrust_gain = float(np.clip(self.thrust_gain * mg / f_nom, 0.5, 2.0))
        if self.hte is not None:
            self.hte.reset(self.thrust_gain)
        self.progress(
            f"hover thrust estimate: the vehicle delivers {self.thrust_gain:.3f} x the nominal thrust "
            f"map (normalised hover thrust {mg / (self.newtons_per_unit_frd[2] * self.thrust_gain):.3f})"
        )

    def on_trajectory_start(self) -> None:
        self._traj_wall0 = time.perf_counter()
        self._path_due = True

    def on_trajectory_end(self) -> None:
        self.trajectory_wall_s = time.perf_counter() - self._traj_wall0
        if self.hte is not None:
            hover = self.sc.vehicle.mass * self.sc.g / (self.newtons_per_unit_frd[2] * self.thrust_gain)
            self.progress(
                f"hover thrust estimate: the vehicle delivers {self.thrust_gain:.3f} +- {self.hte.sigma:.3f} x the "
                f"nominal thrust map (normalised hover thrust {hover:.3f}; "
                f"{self.hte.updates} updates, {self.hte.rejected} gated out)"
            )

    def write_path(self) -> None:
        """The reference path topic, stamped at the trajectory's start, written when the flight is over
        (before the MCAP closes): sampling and encoding its poses takes tens of milliseconds (hundreds on
        a slow machine), which in flight would hold back setpoints (at the start of the trajectory a
        transient; at its end, on a loaded machine at 4x, the autopilot's offboard-loss failsafe)."""
        self.flush_log(judge=False)  # the flight's last step before the path (the order the topics had)
        mcap = self.logger.mcap
        if mcap is not None and self._path_due:
            mcap.trajectory_path(self.t0_us * 1000, self.traj, self.T)
        self._path_due = False

    def settle_samples(self) -> int:
        return len(self._settle_cz)

    def safe_stop(self, status: ExitStatus) -> None:
        """Hold (PX4) or Land (ArduPilot) after an abort, unless the autopilot already took
        over by itself: its failsafe or the pilot's choice stands."""
        if not self.identified or not self.armed or status is ExitStatus.LEFT_OFFBOARD:
            return
        mode = self.ap.abort_mode
        self.say(f"offboard-vtol: commanding {mode}")
        try:
            p = self.cmds.start(mavlink.MAV_CMD_DO_SET_MODE, self.ap.set_mode_params(mode, True), self.clock())
            end = self.clock() + 1.0
            while not p.done and self.clock() < end:
                msg = self.link.recv(0.1)
                if msg is not None and msg.get_type() == "COMMAND_ACK" and self.peers.accept(msg):
                    self.cmds.on_ack(msg)
            if p.result is not None:
                self.say(f"offboard-vtol: {mode} {'accepted' if p.result == 0 else f'refused ({p.result})'}")
        except OSError as e:
            self.say(f"offboard-vtol: could not command {mode}: {e}")

    def record(self, status: ExitStatus, reason: str, wall_s: float):
        """The flight's :class:`~offboard_vtol.logs.record.FlightRecord` (None if it ended before the trajectory)."""
        self.write_path()  # a flight that ended in its trajectory (and its last step logged)
        if self.logger.nrow == 0 and status is not ExitStatus.OK:
            return None
        word = {ExitStatus.OK: "completed", ExitStatus.DEGRADED: "degraded"}.get(status, "aborted")
        if status is ExitStatus.DEGRADED and self.opts.abort_on_degraded and self.verdict is None:
            word = "aborted"  # Hold commanded in flight: the trajectory was not finished
        return self.logger.record(
            word,
            reason,
            self.logger.t_last,
            steps=self.traj_steps,
            controller_steps=self.traj_steps,
            projection_clamps=self.ctrl.projection_clamps,
            wall_s=wall_s,
            meta={**self.meta(), "exit_status": int(status)},
        )

    def meta(self) -> dict:
        """What the summary says about how the flight was flown."""
        lat = self.latency_us
        return {
            "source": "offboard-vtol fly",
            "autopilot": self.ap.name if self.ap else None,
            "mode": self.opts.mode,
            "rate_hz": self.opts.rate,
            "e_v_dot": self.sc.e_v_dot,
            "imu_samples": self.imu.samples if self.imu is not None else None,
            "imu_rejected": self.imu.rejected if self.imu is not None else None,
            "imu_missing_steps": self.imu_missing_steps if self.imu is not None else None,
            "imu_tau_s": self.imu.tau_s if self.imu is not None else None,
            "terms": self.sc.gains.terms.describe(),
            "latency_compensation": self.opts.compensate_latency,
            "timesync_rtt_ms": self.linkclock.rtt_ns * 1e-6 if self.linkclock.valid else None,
            "horizon_median_ms": float(np.median(self.horizons_us)) * 1e-3 if self.horizons_us else None,
            "zeta_final_n": [float(z) for z in self.ctrl.zeta] if self.sc.gains.terms.integral is not None else None,
            "offset_m": list(self.offset),
            "origin": {"source": self.origin_source, "local_enu_m": [float(a) for a in self.state.origin]},
            "state_source": self.state.used,
            "hover_thrust_gain": self.thrust_gain if self.estimated or self.hte is not None else None,
            "hover_thrust_normalised": (
                self.sc.vehicle.mass * self.sc.g / (self.newtons_per_unit_frd[2] * self.thrust_gain)
                if self.hte is not None
                else None
            ),
            "hover_thrust_updates": self.hte.updates if self.hte is not None else None,
            "hover_thrust_sigma": self.hte.sigma if self.hte is not None else None,
            "attitude_lead_s": [float(a) for a in self.lead_s] if self.lead_s is not None else None,
            "trajectory_wall_s": self.trajectory_wall_s,
            "cycle_latency_median_us": float(np.median(lat)) if lat else None,
            "cycle_latency_p99_us": float(np.percentile(lat, 99)) if lat else None,
            "target": [self.peers.target_system, self.peers.target_component] if self.peers.pinned else None,
            "link_drops": self.link_drops(),
            "verdict": (self.verdict or self.judge.verdict(self.latency_us)).as_dict(),
            "signed": bool(getattr(self.link, "signing", None)),
        }

    def link_drops(self) -> dict[str, int]:
        """Every message the daemon did not act on, by reason: the link's and the peer filter's."""
        drops = dict(self.link.drops) if self.link is not None else {}
        drops.update(self.peers.counters)
        return drops
