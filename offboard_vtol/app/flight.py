"""The phases of one offboard flight, in order, against an injected link and clock.

connect -> check -> stream setpoints (> 1 s) -> arm and OFFBOARD/GUIDED -> take off to
the trajectory's start and settle -> the trajectory -> hover -> land -> disarmed.

Each phase waits with a timeout and says one progress line; anything that goes
wrong raises :class:`~offboard_vtol.app.status.Abort` with the exit status and the
reason. :func:`fly` is the whole script; the machinery it drives (the link serviced
while the law streams setpoints) is :class:`~offboard_vtol.app.session.Session`.
Timeouts in *clock* seconds are the injected clock's (wall time on a vehicle,
simulated time in lockstep); *autopilot* seconds follow the telemetry's own time.
"""

from __future__ import annotations

import math

import numpy as np

from ..link.autopilots import ARDUPILOT, GUID_OPTIONS_THRUST, PX4
from ..link.dialect import mavlink
from .session import Session
from .status import Abort, ExitStatus, Phase

__all__ = ["fly", "run", "preflight", "check_autopilot"]

HINT_URL = "is the autopilot running and the URL right (udpin:0.0.0.0:14540 for PX4 SITL)?"
HINT_HOVER = "is the vehicle able to hover? (a wrong thrust map: try --estimate-hover-thrust)"


def wait_ready(s: Session) -> None:
    """Wait for the state streams under --ready-timeout (ArduCopter has no LOCAL_POSITION_NED for
    about 27 s after boot, until its EKF has an origin), saying every 5 s what is missing."""
    t0 = s.clock()
    said = t0
    while s.state.samples == 0:
        s.service(0.05)
        now = s.clock()
        if now - t0 > s.opts.ready_timeout:
            raise Abort(
                ExitStatus.PHASE_FAILED,
                f"{s.phase.value}: not ready after {s.opts.ready_timeout:g} s (--ready-timeout): {s.missing()}",
            )
        if now - said >= 5.0:
            said = now
            s.progress(f"waiting for the autopilot's estimate: {s.missing()}")


def heard_but_dropped(s: Session) -> str:
    """What the link dropped while no autopilot was heard: the likely cause, said (or nothing)."""
    d = s.link_drops()
    why = []
    if d.get("bad_signature"):
        why.append(f"{d['bad_signature']} frames signed with another key (is --signing-key the autopilot's?)")
    if d.get("unsigned"):
        why.append(f"{d['unsigned']} unsigned frames dropped (is the autopilot signing?)")
    if d.get("before_target") and not why:
        what = f"system {s.opts.target_system}" if s.opts.target_system else "an autopilot (component 1)"
        why.append(f"{d['before_target']} messages heard, none a heartbeat of {what}")
    return "; " + "; ".join(why) if why else ""


def run(s: Session) -> tuple[ExitStatus, str]:
    """:func:`fly`, with an abort turned into its exit status after the safe stop; the streams restored."""
    try:
        fly(s)
        s.verdict = v = s.judge.verdict(s.latency_us)
        if not v.ok:
            reason = "degraded: " + "; ".join(v.reasons)
            s.say(f"offboard-vtol: WARNING: the flight completed outside its limits (fly.verdict): {reason}")
            return ExitStatus.DEGRADED, reason
        return ExitStatus.OK, ""
    except Abort as a:
        s.say(f"offboard-vtol: {a.reason}")
        s.safe_stop(a.status)
        return a.status, a.reason
    finally:
        s.restore_streams()
        s.restore_params()


def fly(s: Session) -> None:
    """Fly the scenario through ``s``; returns when landed and disarmed."""
    o, fly_cfg = s.opts, s.sc.fly
    # connect: the autopilot's heartbeat, its identity, its configuration
    s.progress(f"waiting for the autopilot on {o.connect}")
    try:
        s.wait(lambda: s.hb is not None, o.heartbeat_timeout, "a heartbeat from the autopilot", HINT_URL)
    except Abort as a:
        raise Abort(a.status, a.reason + heard_but_dropped(s)) from None
    s.identify()
    s.say(
        f"offboard-vtol fly: scenario={s.sc.name} vehicle={s.sc.vehicle.name} planner={s.sc.planner} "
        f"autopilot={s.ap.name} sysid={s.sysid} mode={o.mode} rate={o.rate:g}Hz duration={s.T:g}s "
        f"offset={[float(a) for a in s.offset]} e_v_dot={s.sc.e_v_dot}"
    )
    check_autopilot(s)
    attitude_lead(s)
    s.request_streams()
    wait_ready(s)
    s.progress(f"state from {s.state.used} at t = {s.state.t_autopilot:.3f} s (autopilot time)")
    # home: fly.offset is measured from it, not from the autopilot's local origin (answered in handle)
    s.command(mavlink.MAV_CMD_REQUEST_MESSAGE, [float(mavlink.MAVLINK_MSG_ID_HOME_POSITION)], must=False)

    # setpoints for more than 1 s before arming and switching (the flight clock starts with them)
    s.phase = Phase.PRESTREAM
    s.wait(lambda: s.streaming and s.state.t > 1.2, 15.0, "1.2 s of streamed setpoints", "")
    if s.ap.arm_first:
        s.arm()
        s.set_mode("offboard")
    else:
        s.set_mode("offboard")
        s.arm()
    s.wait(s.in_offboard, 5.0, f"the heartbeat to show {s.ap.offboard_label}", "")
    if s.origin_source == "local origin":  # no HOME_POSITION before arming: where it armed is home
        s.set_origin(s.state.x_local, "position at arming")
    o_ = np.round(s.state.origin, 2).tolist()
    s.progress(f"trajectory placed from {s.origin_source} (local ENU {o_} m) + fly.offset {list(fly_cfg.offset)}")

    # take off to the start of the trajectory, settle there
    start = s.traj.sample(0.0)
    s.phase = Phase.TAKEOFF
    x0 = s.state.x.copy()
    s.hold_ref.retarget(s.state.t, start.x_d, fly_cfg.takeoff_speed, start=x0, yaw=start.psi_d)
    s.hold.reset()
    s.progress(f"taking off from {np.round(x0, 2).tolist()} to the start {np.round(start.x_d, 2).tolist()}")

    def at_start() -> bool:
        arrived = s.state.t >= s.hold_ref.duration
        if o.estimate_hover_thrust and not s.estimated and arrived and s.settle_samples() >= int(1.5 * o.rate):
            s.estimate_hover_thrust()  # a thrust map error would leave the start out of reach
        near = np.linalg.norm(s.state.x - start.x_d) < fly_cfg.settle_tol_m
        return bool(arrived and near and np.linalg.norm(s.state.v) < 0.2)

    s.wait(at_start, fly_cfg.phase_timeout_s, "the start of the trajectory", HINT_HOVER, autopilot_time=True)
    s.phase = Phase.SETTLE
    t_settle = s.state.t
    s.progress(f"settling at the start for {fly_cfg.settle_s:g} s")
    s.wait(
        lambda: s.state.t - t_settle >= fly_cfg.settle_s,
        fly_cfg.settle_s + 10.0,
        "the end of the settling",
        "",
        autopilot_time=True,
    )

    # the trajectory
    s.ctrl.reset()
    if s.ctrl.integral_bound.any() and s.hold.integral_bound.any():
        # the force the hover has learnt (mass error, wind) carries into the trajectory
        s.ctrl.zeta = np.clip(s.hold.zeta, -s.ctrl.integral_bound, s.ctrl.integral_bound)
    s.phase = Phase.TRAJECTORY
    s.t0, s.t0_us = s.state.t, s.state.t_us
    s.progress(f"flying {s.sc.trajectory.kind} for {s.T:g} s (planner {s.sc.planner})")
    s.on_trajectory_start()
    s.wait(lambda: s.state.t - s.t0 >= s.T, s.T * 3 + 30.0, "the end of the trajectory", "", autopilot_time=True)
    s.on_trajectory_end()

    # hover where the reference ended, then land
    end = s.traj.sample(s.T)
    s.phase = Phase.HOVER
    s.hold_ref.retarget(s.state.t, end.x_d, fly_cfg.takeoff_speed, start=s.state.x.copy(), yaw=end.psi_d)
    s.hold.reset()
    t_hover = s.state.t
    s.progress(f"hovering for {fly_cfg.hover_s:g} s")
    s.wait(
        lambda: s.state.t - t_hover >= fly_cfg.hover_s + (s.hold_ref.duration - t_hover),
        fly_cfg.phase_timeout_s,
        "the end of the hover",
        "",
        autopilot_time=True,
    )
    s.phase = Phase.LAND
    s.progress("landing")
    s.set_mode("land")
    t_land = s.state.t
    on_ground_since = [math.nan]

    def disarmed() -> bool:
        if s.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND and math.isnan(on_ground_since[0]):
            on_ground_since[0] = s.state.t
        if s.armed and not math.isnan(on_ground_since[0]) and s.state.t - on_ground_since[0] > 5.0:
            s.cmds.fire(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, [0.0])  # on the ground for 5 s: disarm
            on_ground_since[0] = s.state.t
        return not s.armed

    s.wait(
        disarmed,
        fly_cfg.phase_timeout_s,
        "landing and disarming",
        "the vehicle may still be in the air: take control",
        autopilot_time=True,
        t_from=t_land,
    )
    s.phase = Phase.DONE
    s.progress("landed and disarmed")


def preflight(s: Session) -> None:
    """Refusals before anything is sent: the trackability check, the altitude, what the daemon cannot fly."""
    from ..law.trackability import analyze

    sc, o = s.sc, s.opts
    rep = analyze(sc)
    if not rep.safe and not o.force:
        raise Abort(
            ExitStatus.REFUSED,
            f"{sc.source}: refused by the trackability check: {'; '.join(rep.problems)}; "
            f"see vtol-check {sc.source}, or --force",
        )
    z_min = float(np.min(s.traj.sample_many(np.linspace(0, s.T, 401))[:, 2]))
    if z_min < sc.fly.min_altitude:
        raise Abort(
            ExitStatus.REFUSED,
            f"{sc.source}: the trajectory goes down to z = {z_min:.2f} m, below "
            f"fly.min_altitude = {sc.fly.min_altitude:g} m: set fly.offset in the scenario",
        )


def check_autopilot(s: Session) -> None:
    """What this autopilot cannot fly, refused before arming."""
    sc, o = s.sc, s.opts
    if s.ap is ARDUPILOT:
        if not sc.vehicle.coplanar and sc.planner == "dynamic":
            raise Abort(
                ExitStatus.REFUSED,
                "ArduPilot takes no thrust_body: the dynamic planner's lateral "
                "force cannot be sent; fly a coplanar vehicle or PX4",
            )
        v = s.read_param("GUID_OPTIONS")
        if v is None:
            raise Abort(ExitStatus.REFUSED, "cannot read GUID_OPTIONS from ArduPilot")
        if not int(v) & GUID_OPTIONS_THRUST and o.set_guid_options:
            new = float(int(v) | GUID_OPTIONS_THRUST)
            if s.write_param("GUID_OPTIONS", new, mavlink.MAV_PARAM_TYPE_INT32) != new:
                raise Abort(ExitStatus.REFUSED, f"ArduPilot did not take GUID_OPTIONS = {new:g}")
            s.changed_params["GUID_OPTIONS"] = (float(v), mavlink.MAV_PARAM_TYPE_INT32)
            s.progress(f"GUID_OPTIONS {int(v)} -> {int(new)} for the flight (thrust as thrust); restored after")
            v = new
        if not int(v) & GUID_OPTIONS_THRUST:
            raise Abort(
                ExitStatus.REFUSED,
                "ArduPilot reads SET_ATTITUDE_TARGET thrust as a climb rate: set "
                f"GUID_OPTIONS bit 3 (add 8; now {int(v)}), e.g. in MAVProxy "
                f"'param set GUID_OPTIONS {int(v) | 8}', then retry (or --set-guid-options for this flight)",
            )
    if o.mode == "actuator" and s.ap is not PX4:
        raise Abort(
            ExitStatus.REFUSED,
            "actuator mode needs PX4 up to 1.13 or the bundled simulator, not ArduPilot: use --mode attitude",
        )
    if s.ap is PX4 and o.mode != "actuator" and not sc.vehicle.coplanar and not s.ap.thrust_body:
        raise Abort(ExitStatus.REFUSED, "this autopilot takes no thrust_body")


def attitude_lead(s: Session) -> None:
    """PX4's attitude gains, read once: the lead that gives its P attitude loop the rates omega_p
    (``Session.lead_s``, body FLU, seconds; see :func:`offboard_vtol.link.setpoints.px4_attitude`)."""
    if s.ap is not PX4 or s.opts.mode == "actuator" or not s.opts.attitude_lead:
        return
    roll_p, pitch_p = (s.read_param(n) for n in ("MC_ROLL_P", "MC_PITCH_P"))
    if roll_p is not None and pitch_p is not None and roll_p > 0.0 and pitch_p > 0.0:
        s.lead_s = np.array([1.0 / roll_p, 1.0 / pitch_p, 0.0])  # FLU x, y: |FRD| the same axes
        s.progress(
            f"attitude lead: R_p advanced by omega_p / (MC_ROLL_P, MC_PITCH_P) = omega_p / ({roll_p:g}, "
            f"{pitch_p:g}) 1/s (PX4 takes no roll/pitch rate feed-forward)"
        )
    else:
        s.progress("attitude lead off: MC_ROLL_P / MC_PITCH_P not readable")
