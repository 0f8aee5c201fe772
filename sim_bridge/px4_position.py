"""A baseline: PX4's multicopter position-control structure, written here from PX4's
documented behaviour (``PositionControl`` of PX4 v1.15, ``mc_pos_control`` parameters).

**A baseline, not PX4.** It keeps PX4's structure and default ``MPC_*`` gains so that
the law's tracking can be compared with what a user of a stock autopilot already has
(``bench/tracking.py``): P on position with the velocity feed-forward, PID on velocity
with the acceleration feed-forward and PX4's anti-windup (vertical: stop integrating
into a saturated thrust; horizontal: back-calculation with gain ``2 / P``), the
acceleration turned into a thrust direction (``body_z`` along ``(-a_x, -a_y, g)`` in
NED), the tilt limit ``MPC_TILTMAX_AIR``, the collective thrust from the hover thrust,
the thrust limits and PX4's horizontal thrust margin. The velocity derivative is the
filtered difference of the velocity estimate (``MPC_VELD_LP``). Pure: state,
reference and time in; a body-z thrust [N] and an attitude setpoint out.

Computed in NED as PX4 does, with the state converted at the edge by
:mod:`offboard_vtol.link.frames`; the attitude setpoint is returned in the paper's frame
(``R_sp`` world ENU <- body FLU) for the project's attitude loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from offboard_vtol.law.attitude import thrust_frame
from offboard_vtol.link.frames import enu_from_ned, ned_from_enu

__all__ = ["Px4PositionGains", "Px4PositionControl", "setpoint_valid"]

G = 9.80665  # PX4's CONSTANTS_ONE_G


@dataclass(frozen=True)
class Px4PositionGains:
    """PX4 v1.15 defaults (``mc_pos_control_params.c``, ``multicopter_position_control_gain_params.c``)."""

    MPC_XY_P: float = 0.95  # 1/s
    MPC_Z_P: float = 1.0  # 1/s
    MPC_XY_VEL_P_ACC: float = 1.8  # 1/s
    MPC_XY_VEL_I_ACC: float = 0.4  # 1/s^2
    MPC_XY_VEL_D_ACC: float = 0.2  # -
    MPC_Z_VEL_P_ACC: float = 4.0  # 1/s
    MPC_Z_VEL_I_ACC: float = 2.0  # 1/s^2
    MPC_Z_VEL_D_ACC: float = 0.0  # -
    MPC_XY_VEL_MAX: float = 12.0  # m/s
    MPC_Z_VEL_MAX_UP: float = 3.0  # m/s
    MPC_Z_VEL_MAX_DN: float = 1.5  # m/s
    MPC_TILTMAX_AIR: float = 45.0  # deg
    MPC_THR_MIN: float = 0.12  # -, of the maximum thrust
    MPC_THR_MAX: float = 1.0  # -
    MPC_THR_XY_MARG: float = 0.3  # -
    MPC_VELD_LP: float = 5.0  # Hz, low-pass of the velocity derivative


def _add_if_not_nan(setpoint: np.ndarray, addition: np.ndarray) -> np.ndarray:
    """PX4's ``ControlMath::addIfNotNan`` per component: the sum where both are numbers, the
    addition where the setpoint is NaN, the setpoint where the addition is NaN."""
    out = setpoint + addition
    a_nan, s_nan = ~np.isfinite(addition), ~np.isfinite(setpoint)
    out[a_nan] = setpoint[a_nan]
    out[s_nan & ~a_nan] = addition[s_nan & ~a_nan]
    return out


def setpoint_valid(pos_sp, vel_sp, acc_sp) -> bool:
    """PX4's ``PositionControl::_inputValid`` on a setpoint (NED, NaN = not given): every axis has a
    position, a velocity or an acceleration, and x and y come in pairs."""
    p, v, a = np.isfinite(pos_sp), np.isfinite(vel_sp), np.isfinite(acc_sp)
    return bool(np.all(p | v | a) and p[0] == p[1] and v[0] == v[1] and a[0] == a[1])


def _limit_tilt(body_z: np.ndarray, world_z: np.ndarray, tilt_max: float) -> np.ndarray:
    """PX4's ``ControlMath::limitTilt``."""
    dot = float(np.clip(body_z @ world_z, -1.0, 1.0))
    angle = math.acos(dot)
    if angle <= tilt_max:
        return body_z
    rej = body_z - dot * world_z
    n = np.linalg.norm(rej)
    if n < 1e-9:
        return world_z.copy()
    rej /= n
    return math.cos(tilt_max) * world_z + math.sin(tilt_max) * rej


class Px4PositionControl:
    """PX4's position and velocity loops (a baseline; see the module docstring).

    ``thrust_max`` [N]: the vehicle's thrust at full command along body z;
    ``mass`` [kg]: the nominal mass the hover thrust is computed from (the law's knowledge).
    """

    def __init__(self, mass: float, thrust_max: float, gains: Px4PositionGains | None = None, g: float = 9.81):
        self.k = gains or Px4PositionGains()
        self.thrust_max = float(thrust_max)
        self.hover = mass * g / thrust_max  # MPC_THR_HOVER of the nominal vehicle
        self.vel_int = np.zeros(3)  # NED, m/s^2
        self._v_prev: np.ndarray | None = None
        self.vel_dot = np.zeros(3)
        self.thrust_ned = np.zeros(3)  # normalised, NED

    def reset(self) -> None:
        self.vel_int[:] = 0.0
        self._v_prev = None
        self.vel_dot[:] = 0.0

    def update(self, x_enu, v_enu, x_d_enu, v_d_enu, a_d_enu, psi_d: float, dt: float):
        """One step; returns ``(thrust_N, R_sp)``: collective thrust along body z [N] and the
        attitude setpoint (world ENU <- body FLU)."""
        pos, vel = ned_from_enu(np.asarray(x_enu, float)), ned_from_enu(np.asarray(v_enu, float))
        pos_sp, vel_ff, acc_ff = ned_from_enu(x_d_enu), ned_from_enu(v_d_enu), ned_from_enu(a_d_enu)
        thr = self.control_ned(pos, vel, pos_sp, vel_ff, acc_ff, dt)
        assert thr is not None  # a full position, velocity and acceleration setpoint is always valid
        # to a force and an attitude setpoint in the paper's frame
        f_enu = self.thrust_max * enu_from_ned(thr)
        R_sp, _, _ = thrust_frame(f_enu, psi_d)
        return float(np.linalg.norm(thr) * self.thrust_max), R_sp

    def control_ned(self, pos, vel, pos_sp, vel_ff, acc_ff, dt: float) -> np.ndarray | None:
        """``PositionControl::update`` with PX4's NaN rules: a NaN component of ``pos_sp``,
        ``vel_ff`` or ``acc_ff`` (NED) is not controlled (``addIfNotNan``): an axis with a
        position is a P loop plus its velocity feed-forward, one with only a velocity a velocity
        loop, one with only an acceleration that acceleration. The normalised thrust (NED), or
        None when the setpoint is invalid (``_inputValid``: an axis with nothing, x and y not in
        pairs), as PX4 refuses it."""
        if not setpoint_valid(pos_sp, vel_ff, acc_ff):
            return None
        k = self.k
        # velocity derivative: filtered difference of the estimate
        if self._v_prev is None:
            self._v_prev = vel.copy()
        raw = (vel - self._v_prev) / dt if dt > 0 else np.zeros(3)
        a = dt / (dt + 1.0 / (2.0 * math.pi * k.MPC_VELD_LP))
        self.vel_dot += a * (raw - self.vel_dot)
        self._v_prev = vel.copy()
        # _positionControl
        P = np.array([k.MPC_XY_P, k.MPC_XY_P, k.MPC_Z_P])
        vel_sp = _add_if_not_nan(vel_ff, (pos_sp - pos) * P)
        vxy = np.linalg.norm(vel_sp[:2])
        if vxy > k.MPC_XY_VEL_MAX:
            vel_sp[:2] *= k.MPC_XY_VEL_MAX / vxy
        vel_sp[2] = min(max(vel_sp[2], -k.MPC_Z_VEL_MAX_UP), k.MPC_Z_VEL_MAX_DN)
        # _velocityControl
        Pv = np.array([k.MPC_XY_VEL_P_ACC, k.MPC_XY_VEL_P_ACC, k.MPC_Z_VEL_P_ACC])
        Iv = np.array([k.MPC_XY_VEL_I_ACC, k.MPC_XY_VEL_I_ACC, k.MPC_Z_VEL_I_ACC])
        Dv = np.array([k.MPC_XY_VEL_D_ACC, k.MPC_XY_VEL_D_ACC, k.MPC_Z_VEL_D_ACC])
        vel_err = vel_sp - vel
        acc_sp = _add_if_not_nan(acc_ff, vel_err * Pv + self.vel_int - self.vel_dot * Dv)
        thr = self._acceleration_control(acc_sp)
        # vertical anti-windup: no integration into a saturated thrust
        thr_min, thr_max = k.MPC_THR_MIN, k.MPC_THR_MAX
        if (thr[2] >= -thr_min and vel_err[2] >= 0.0) or (thr[2] <= -thr_max and vel_err[2] <= 0.0):
            vel_err[2] = 0.0
        # prioritise vertical thrust, keeping a horizontal margin
        thr_xy = thr[:2].copy()
        n_xy = float(np.linalg.norm(thr_xy))
        allocated_xy = min(n_xy, k.MPC_THR_XY_MARG)
        thr_z_max_sq = thr_max**2 - allocated_xy**2
        thr[2] = max(thr[2], -math.sqrt(thr_z_max_sq))
        thr_max_xy_sq = thr_max**2 - thr[2] ** 2
        thr_max_xy = math.sqrt(thr_max_xy_sq) if thr_max_xy_sq > 0.0 else 0.0
        if n_xy > thr_max_xy:
            thr[:2] = thr_xy / n_xy * thr_max_xy
        # horizontal anti-windup: tracking (Rundqwist 1990), gain 2 / P
        acc_xy_produced = thr[:2] * (G / self.hover)
        acc_xy = acc_sp[:2]
        acc_lim = acc_xy_produced if acc_xy @ acc_xy > acc_xy_produced @ acc_xy_produced else acc_xy
        vel_err[:2] -= (2.0 / k.MPC_XY_VEL_P_ACC) * (acc_xy - acc_lim)
        vel_err[~np.isfinite(vel_err)] = 0.0  # no velocity setpoint: nothing to integrate
        self.vel_int += vel_err * Iv * dt
        self.vel_int[2] = min(abs(self.vel_int[2]), G) * math.copysign(1.0, self.vel_int[2])
        self.thrust_ned = thr
        return thr

    def _acceleration_control(self, acc_sp: np.ndarray) -> np.ndarray:
        """PX4's ``_accelerationControl``: thrust direction and collective thrust (NED, normalised)."""
        k = self.k
        body_z = np.array([-acc_sp[0], -acc_sp[1], G])
        body_z /= np.linalg.norm(body_z)
        world_z = np.array([0.0, 0.0, 1.0])
        body_z = _limit_tilt(body_z, world_z, math.radians(k.MPC_TILTMAX_AIR))
        thrust_ned_z = acc_sp[2] * (self.hover / G) - self.hover
        cos_ned_body = float(world_z @ body_z)
        collective = min(thrust_ned_z / cos_ned_body, -k.MPC_THR_MIN)
        return body_z * collective
