"""The commander: modes, arming, failsafes, and what the rotors are told each control period.

Onboard modes (Hold, Position, Takeoff, Land, ArduCopter's Stabilize) fly the
project's own :class:`offboard_vtol.Controller` (static planner, the onboard gains)
on a smooth :class:`~offboard_vtol.law.trajectories.Transfer` reference. Offboard
attitude setpoints (q, thrust) are tracked with the paper's torque law eq:cont_torque,
``R_p`` the setpoint attitude, ``omega_p`` only the yaw rate PX4 takes as feed-forward;
rate setpoints with ``omega_p`` the rates and ``omega_p_dot`` the backward difference of
successive ones; both then allocated to the rotors with the vehicle's mixer. An attitude
sent with roll and pitch rates brings PX4's second, competing rate setpoint (the scalar
thrust only): the control cycle after each such message flies it, as PX4 v1.15 does.
Pure: time comes in through :meth:`Commander.tick`.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from offboard_vtol import Controller
from offboard_vtol.law.attitude import thrust_frame
from offboard_vtol.law.trajectories import Transfer
from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink

from ..px4_position import Px4PositionControl
from .attitude_loop import attitude_to_rotors
from .mission import Leg
from .mission import legs as mission_legs
from .modes import Mode

log = logging.getLogger("vtol-sim")

__all__ = ["Commander", "PX4_LOSS_FALLBACK", "IDLE_THRUST", "CLIMB_RATE_GAIN"]

PX4_LOSS_FALLBACK = {0: Mode.POSCTL, 4: Mode.LAND, 5: Mode.HOLD}  # COM_OBL_RC_ACT -> mode (others: Hold)
IDLE_THRUST = 0.05  # relative thrust of each rotor when armed on the ground
CLIMB_RATE_GAIN = 2.0  # 1/s, vertical-speed loop of a thrust read as a climb rate (ArduCopter)


class Commander:
    """Mode and arming state of one vehicle; ``ap`` is the :class:`~sim_bridge.autopilot.front.Autopilot`."""

    def __init__(self, ap, onboard_gains):
        self.ap = ap
        self.sim = ap.sim
        self.vehicle = ap.sim.vehicle
        self.pers = ap.personality
        self.mode = self.pers.initial_mode
        self.armed = False
        self.armed_since = 0.0
        self.ready_at = 0.0  # s: pre-arm checks pass from this time on (a real PX4 needs 20-35 s after boot)
        self.landed_since = 0.0
        self.took_off = False
        self.failsafe = False
        self.takeoff_alt = 2.5  # m above home, of the next take-off
        self.ref = Transfer((0.0, 0.0, 0.0))
        self.ctrl = Controller(self.vehicle, onboard_gains, self.ref, planner="static", g=ap.sim.g)
        self.J = np.array(self.vehicle.J)
        self.K_R = np.array(onboard_gains.K_R)
        self.K_omega = np.array(onboard_gains.K_omega)
        # PX4 reports its attitude P gains; ours are the torque law's K_R / K_omega (1/s: a steady
        # rotation at omega lags by K_omega/K_R omega without feed-forward), and setting them sets K_R
        k_r, k_w = np.diag(self.K_R), np.diag(self.K_omega)  # the gains are diagonal matrices
        for name, i in (("MC_ROLL_P", 0), ("MC_PITCH_P", 1)):
            if name in ap.params:
                ap.params.set(name, float(k_r[i] / k_w[i]))
        self._K_R_key: tuple | None = None  # (MC_ROLL_P, MC_PITCH_P) of _K_R_cached
        self._K_R_cached = self.K_R
        self.idle_speed = self.sim.nominal.omega_max * math.sqrt(IDLE_THRUST)
        # offboard position/velocity/acceleration setpoints: PX4's position-control structure, the
        # thrust of a full command along body z as PX4's thrust scale has it, the nominal hover thrust
        self.pos_ctrl = Px4PositionControl(self.vehicle.mass, float(ap.newtons_per_unit_frd[2]), g=ap.sim.g)
        self._holding = False  # ArduCopter GUIDED without a live setpoint: hold here
        self.route: list = []  # the legs still to fly (Return, Mission): mission.Leg
        self.route_then: Mode | None = None  # the mode when the route is flown (Return: Land)
        self._leg = None  # the leg being flown
        self._arrived_at: float | None = None  # s, when it arrived (its hold time runs from there)

    # ------------------------------------------------------------------ modes
    def hold_here(self) -> None:
        yaw = math.atan2(self.sim.R[1, 0], self.sim.R[0, 0])
        self.ref.retarget(self.ap.t, self.sim.x.copy(), 1.0, start=self.sim.x.copy(), yaw=yaw)
        self.ctrl.reset()

    def go_to(self, target_enu, speed: float, yaw_enu: float | None = None) -> None:
        """Fly to ``target_enu`` [m, world ENU] at peak ``speed`` [m/s] and hold there (Hold's reposition)."""
        self.route, self.route_then = [], None
        self.ref.retarget(self.ap.t, np.asarray(target_enu, float), speed, start=self.sim.x.copy(), yaw=yaw_enu)

    def _start_route(self, legs: list, then: Mode | None) -> None:
        self.route, self.route_then = list(legs), then
        if self.route:
            self._next_leg()

    def _next_leg(self) -> None:
        self._leg = self.route.pop(0)
        self._arrived_at = None
        for seq in self._leg.passes:  # the DO items between the last position and this one
            self._reached(seq)
        self.ref.retarget(self.ap.t, self._leg.target, self._leg.speed, start=self.ref.sample(self.ap.t).x_d)

    def _fly_route(self) -> None:
        """Return and Mission: the next leg once the reference has arrived, the vehicle is within
        0.3 m of it (a landing leg: on the ground) and the leg's hold time is over; the items reached
        are reported (MISSION_ITEM_REACHED) and the mission's current item moves on."""
        if self.mode is Mode.MISSION and self.armed and (self.ap.mission.changed or self._leg is None):
            self._plan_mission()
        leg = self._leg
        if self.mode not in (Mode.RTL, Mode.MISSION) or leg is None:
            return
        if self._arrived_at is None:
            landed = leg.action == "land" and self.sim.on_ground and self.took_off
            near = self.ap.t >= self.ref.duration and np.linalg.norm(self.sim.x - self.ref.target) <= 0.3
            if not (landed or near):
                return
            self._arrived_at = self.ap.t
            if leg.seq is not None:
                self._reached(leg.seq)
        if leg.action in ("loiter", "land") or self.ap.t - self._arrived_at < leg.hold_s:
            return
        if leg.action == "rtl":
            self.set_mode(Mode.RTL, "mission item")
        elif self.route:
            self._next_leg()
        elif self.route_then is not None:
            self.set_mode(self.route_then, "return complete")

    def _reached(self, seq: int) -> None:
        m = self.ap.mission
        m.reached = seq
        m.current = min(seq + 1, max(len(m.items) - 1, 0))
        self.ap.broadcast(mavlink.MAVLink_mission_item_reached_message(seq))
        self.ap.broadcast(m.current_message(self.mode is Mode.MISSION))

    def _plan_mission(self) -> None:
        m = self.ap.mission
        m.changed = False
        up, down = self.pers.speeds(self.ap.params)
        cruise = self.pers.return_plan(self.ap.params)[2]
        takeoff = float(self.ap.params["MIS_TAKEOFF_ALT"]) if "MIS_TAKEOFF_ALT" in self.ap.params else 2.5
        legs = mission_legs(m.items, m.current, self.sim.x.copy(), self.ap.home, cruise, up, down, takeoff)
        if not legs:
            self.hold_here()
            self._leg = Leg(self.sim.x.copy(), 1.0, action="loiter")  # nothing (more) to fly: hold
            return
        self._start_route(legs, None)

    def _return_legs(self) -> list:
        """Return (RTL_TYPE 0): up to the return altitude, home above it, down to the descend altitude."""
        up, down = self.pers.speeds(self.ap.params)
        ret, descend, cruise = self.pers.return_plan(self.ap.params)
        x = self.sim.x.copy()
        alt = max(x[2], ret)
        legs = [Leg(np.array([x[0], x[1], alt]), up), Leg(np.array([0.0, 0.0, alt]), cruise)]  # home: the origin
        if alt > descend:
            legs.append(Leg(np.array([0.0, 0.0, descend]), down))
        return legs

    def set_mode(self, mode: Mode, reason: str = "") -> None:
        if mode is self.mode:
            return
        prev, self.mode = self.mode, mode
        log.info("mode %s -> %s%s", self.pers.label(prev), self.pers.label(mode), f" ({reason})" if reason else "")
        up, down = self.pers.speeds(self.ap.params)
        self.route, self.route_then, self._leg = [], None, None
        if mode is Mode.RTL:
            self.hold_here()
            if not self.sim.on_ground:  # landed: nothing to return from (the auto-disarm follows)
                self._start_route(self._return_legs(), then=Mode.LAND)
        elif mode is Mode.MISSION:
            self.hold_here()  # the legs are planned once armed (_fly_route)
        elif mode in (Mode.HOLD, Mode.POSCTL, Mode.STABILIZE):
            self.hold_here()
        elif mode is Mode.TAKEOFF:
            self.hold_here()
            target = self.sim.x.copy()
            target[2] = self.takeoff_alt
            self.ref.retarget(self.ap.t, target, up, start=self.sim.x.copy())
        elif mode is Mode.LAND:
            self.hold_here()
            target = self.sim.x.copy()
            target[2] = -1.0  # through the ground: the contact stops the descent
            self.ref.retarget(self.ap.t, target, down, start=self.sim.x.copy())
        elif mode is Mode.OFFBOARD and self.pers.offboard_loss == "hold":
            self._start_holding()  # GUIDED with no setpoint yet: hold here
        if mode is not Mode.OFFBOARD:
            self.failsafe = self.failsafe and mode is not prev

    def offboard_signal(self) -> bool:
        return self.ap.t - self.ap.sp.t < self.pers.offboard_timeout(self.ap.params)

    @property
    def ready(self) -> bool:
        """The pre-arm checks pass (SYS_STATUS's PREARM_CHECK bit)."""
        return self.ap.t >= self.ready_at

    def arm(self, force: bool = False) -> str | None:
        """Arm; returns the reason for a refusal or None."""
        if self.armed:
            return None
        if not self.ready:
            return "Arming denied: estimator not ready"
        if not self.sim.on_ground:
            return "Arming denied: vehicle not landed"
        if self.mode is Mode.LAND:
            return "Arming denied: not in a mode that allows arming (Land)"
        if self.mode is Mode.OFFBOARD and self.pers.offboard_entry_needs_signal and not self.offboard_signal():
            return "Arming denied: no offboard signal"
        self.armed = True
        self.armed_since = self.ap.t
        self.took_off = False
        self.failsafe = False
        if self.mode in (Mode.HOLD, Mode.POSCTL, Mode.STABILIZE):
            self.hold_here()
        log.info("armed at t = %.3f s", self.ap.t)
        return None

    def disarm(self, force: bool = False, reason: str = "") -> str | None:
        if not self.armed:
            return None
        if not self.sim.on_ground and not force:
            return "Disarming denied: not landed"
        self.armed = False
        self.sim.command_rotors(np.zeros(self.sim.n))
        log.info("disarmed at t = %.3f s%s", self.ap.t, f" ({reason})" if reason else "")
        after = self.pers.mode_after_disarm
        if after is not None and self.mode is not after:
            self.set_mode(after, "disarmed")
        return None

    # ------------------------------------------------------------------ time
    def tick(self, dt: float) -> None:
        """One control period: failsafes, auto-disarm, mode logic, the rotor command."""
        s, ap = self.sim, self.ap
        if not s.on_ground:
            if self.armed:
                self.took_off = True
            self.landed_since = ap.t
        self._offboard_loss()
        self._auto_disarm()
        if self.mode is Mode.TAKEOFF and ap.t >= self.ref.duration and abs(s.x[2] - self.takeoff_alt) < 0.15:
            self.set_mode(self.pers.mode_after_takeoff, "takeoff complete")
        self._fly_route()
        self._control(dt)

    def _offboard_loss(self) -> None:
        if self.mode is not Mode.OFFBOARD or self.offboard_signal():
            return
        if self.pers.offboard_loss == "fallback":  # PX4: COM_OBL_RC_ACT
            act = int(self.ap.params["COM_OBL_RC_ACT"])
            fb = PX4_LOSS_FALLBACK.get(act, Mode.HOLD)
            self.ap.statustext(
                f"Failsafe: offboard signal lost, switching to {self.pers.label(fb)}", mavlink.MAV_SEVERITY_CRITICAL
            )
            self.set_mode(fb, "offboard loss")
            self.failsafe = True
        elif not self._holding:  # ArduCopter: GUID_TIMEOUT, still GUIDED
            self._start_holding()

    def _start_holding(self) -> None:
        self._holding = True
        self.hold_here()
        self.ap.sp.kind = ""

    def setpoint_arrived(self) -> None:
        """A fresh offboard setpoint was taken: fly it (ends ArduCopter's hold)."""
        if self.mode is Mode.OFFBOARD:
            self._holding = False

    def _auto_disarm(self) -> None:
        s, ap = self.sim, self.ap
        if not (self.armed and s.on_ground):
            return
        prflt, land = self.pers.auto_disarm(ap.params)
        if self.mode is not Mode.OFFBOARD:
            if not self.took_off and prflt > 0 and ap.t - self.armed_since > prflt:
                ap.statustext("Auto-disarm: no takeoff")
                self.disarm(True, "no takeoff")
            elif self.took_off and land > 0 and ap.t - self.landed_since > land:
                ap.statustext("Auto-disarm: landed")
                self.disarm(True, "landed")
        elif (
            self.took_off
            and land > 0
            and ap.t - self.landed_since > land
            and ap.sp.kind == "attitude"
            and ap.sp.f_c[2] < 0.2 * self.vehicle.mass * s.g
        ):
            self.disarm(True, "landed in offboard")

    def _control(self, dt: float) -> None:
        s, sp = self.sim, self.ap.sp
        if not self.armed:
            s.command_rotors(np.zeros(s.n))
            return
        if self.mode is Mode.OFFBOARD and not self._holding:
            if sp.kind == "actuator":
                s.command_rotors(s.nominal.omega_max * np.sqrt(sp.u[: s.n]))
                return
            if sp.kind == "attitude" and sp.competing_rates:
                # PX4's second rate setpoint (attitude and roll/pitch rates both sent): this cycle
                # flies the rates with the scalar thrust, the next the attitude again
                sp.competing_rates = False
                w = s.omega.copy()
                tau = -self.K_omega @ (w - sp.competing_omega) + np.cross(sp.competing_omega, self.J @ w)
                s.command_wrench(sp.competing_f_c, tau)
                return
            if sp.kind == "attitude":
                self._attitude_loop(sp.R_p, sp.omega_p, sp.omega_p_dot, self._thrust(sp))
                return
            if sp.kind == "position":
                f_c, R_sp, w_sp = self._position_setpoint(sp.traj, dt)
                self._attitude_loop(R_sp, w_sp, np.zeros(3), f_c)
                return
            if sp.kind == "rates":
                w = s.omega.copy()
                tau = -self.K_omega @ (w - sp.omega_p) + np.cross(sp.omega_p, self.J @ w) + self.J @ sp.omega_p_dot
                s.command_wrench(self._thrust(sp), tau)
                return
            s.command_rotors(np.full(s.n, self.idle_speed))
            return
        climbing = self.mode is Mode.TAKEOFF or (
            self.mode is Mode.MISSION
            and self._leg is not None
            and self._leg.action != "land"
            and self._leg.target[2] > 0.0
        )
        if s.on_ground and not climbing:
            s.command_rotors(np.full(s.n, self.idle_speed))  # landed: spinning at idle
            return
        o = self.ctrl.update(self.ap.t, s.x.copy(), s.v.copy(), s.R.copy(), s.omega.copy(), dt)
        if o.valid:
            s.command_wrench(o.f_c, o.tau_c)

    def _attitude_loop(self, R_p, omega_p, omega_p_dot, f_c) -> None:
        """The attitude setpoint ``R_p`` (ENU/FLU) with ``omega_p`` [rad/s, FLU] and its derivative,
        and the body force ``f_c`` [N, FLU]: eq:cont_torque on the true state and the mixer, one
        compiled call (:mod:`.attitude_loop`)."""
        s = self.sim
        g = s.nominal
        mask = attitude_to_rotors(
            s.s, R_p, omega_p, omega_p_dot, f_c, self.J, self._K_R(), self.K_omega, g.A, g.omega_max,
            s.f_c, s.tau_c, s.w_cmd,
        )  # fmt: skip
        s.count_clips(mask)

    def _position_setpoint(self, ts, dt: float):
        """PX4's position controller on a trajectory setpoint (NED, NaN = not given): the body force
        [N, FLU], the attitude setpoint and the yaw-rate feed-forward [rad/s, FLU]."""
        s = self.sim
        pos = frames.ned_from_enu(s.x - self.ap.local_origin_enu)
        vel = frames.ned_from_enu(s.v)
        thr = self.pos_ctrl.control_ned(pos, vel, ts.pos, ts.vel, ts.acc, dt)
        assert thr is not None  # the decoder refuses setpoints PX4's controller finds invalid
        yaw_enu = math.atan2(s.R[1, 0], s.R[0, 0]) if math.isnan(ts.yaw) else frames.yaw_enu_from_yaw_ned(ts.yaw)
        N_z = self.pos_ctrl.thrust_max
        R_sp, _, _ = thrust_frame(N_z * frames.enu_from_ned(thr), yaw_enu)
        yaw_rate = 0.0 if math.isnan(ts.yawspeed) else -ts.yawspeed  # FRD -> FLU
        sp = self.ap.sp  # what ATTITUDE_TARGET reports: the position controller's attitude setpoint
        sp.q_ned_frd = frames.q_ned_frd_from_R_enu_flu(R_sp)
        sp.thrust = float(np.linalg.norm(thr))
        return np.array([0.0, 0.0, float(np.linalg.norm(thr)) * N_z]), R_sp, np.array([0.0, 0.0, yaw_rate])

    def _K_R(self) -> np.ndarray:
        """K_R with its roll and pitch entries from MC_ROLL_P / MC_PITCH_P (x K_omega), if the table has them."""
        p = self.ap.params
        if "MC_ROLL_P" not in p:
            return self.K_R
        key = (p["MC_ROLL_P"], p["MC_PITCH_P"])
        if key != self._K_R_key:  # built again only when a gain was set
            k_w = np.diag(self.K_omega)
            self._K_R_key = key
            self._K_R_cached = np.diag([key[0] * k_w[0], key[1] * k_w[1], self.K_R[2, 2]])
        return self._K_R_cached

    def _thrust(self, sp) -> np.ndarray:
        """The body force of the setpoint [N, FLU]; a climb-rate demand through a vertical-speed loop."""
        if sp.climb_rate is None:
            return sp.f_c
        s = self.sim
        cos_tilt = max(s.R[2, 2], 0.3)
        f_z = self.vehicle.mass * (s.g + CLIMB_RATE_GAIN * (sp.climb_rate - s.v[2])) / cos_tilt
        return np.array([0.0, 0.0, max(f_z, 0.0)])
