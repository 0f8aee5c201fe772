"""Trackability analysis of a scenario (paper Sections IV-V).

* Nominal tilt ``theta_n(t) = angle(e3, f_ss)``, ``f_ss = m R_d^T (v_d_dot + g e3)``
  (eq:feed_force).
* Definition def:track_att_quad (coplanar rotors): the attitude is
  compatible iff ``theta_n = 0``; Definition def:track_att_tilt (cone):
  iff ``theta_n <= theta_b = asin(sin(theta_M)/sqrt(1+eps))``. The windows where
  they fail are reported (not fatal: position keeps priority, the planner
  tracks the closest feasible attitude).
* Proposition prop:goodR_c: ``lambda_2 < inf_t m |g + v_d_dot_3|`` keeps
  ``f_d`` away from zero and from the horizontal plane (fatal if broken).
* The peak thrust ``max_t |f_ss|`` against the vehicle's maximum (fatal if
  above), and the worst case ``f_M = sqrt(3) lambda_2 + f_M^ss`` (eq:f_d_max).
* The sufficient gain condition of NOTES,
  ``lambda_2 sat(2 k_2 lambda_1/lambda_2) > 4 k_1 lambda_1``.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import brentq

from .planner import band_edge
from .reference import REF_SIZE
from .stabilizer import gain_condition

__all__ = ["TrackabilityReport", "analyze", "prop2_bound", "theta_n_at", "windows_above"]

GRID_DT = 1e-3   # s, sampling of theta_n before the window edges are refined


def prop2_bound(traj, mass: float, duration: float, g: float = 9.81, dt: float = GRID_DT) -> float:
    """``inf_t m |g + v_d_dot_3(t)|`` over ``[0, duration]`` [N] (prop:goodR_c)."""
    t = np.linspace(0.0, duration, int(round(duration / dt)) + 1)
    S = traj.sample_many(t)
    return float(np.min(mass * np.abs(g + S[:, 8])))


def theta_n_at(traj, t: float, mass: float, g: float = 9.81, _buf=None) -> float:
    """``theta_n`` [rad] at one instant."""
    b = np.zeros(REF_SIZE) if _buf is None else _buf
    traj.sample_into(t, b)
    R_d = b[18:27].reshape(3, 3)
    f = mass * (R_d.T @ (b[6:9] + np.array([0.0, 0.0, g])))
    return math.atan2(math.hypot(f[0], f[1]), f[2])


def windows_above(traj, level: float, mass: float, duration: float, g: float = 9.81,
                  dt: float = GRID_DT) -> list[list[float]]:
    """Intervals of ``[0, duration]`` where ``theta_n > level``; edges refined to 1e-9 s."""
    t = np.linspace(0.0, duration, int(round(duration / dt)) + 1)
    th = traj.theta_n(t, mass, g)
    above = th > level
    buf = np.zeros(REF_SIZE)

    def fn(s):
        return theta_n_at(traj, s, mass, g, buf) - level

    out = []
    k = 0
    n = t.size
    while k < n:
        if not above[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and above[j + 1]:
            j += 1
        start = 0.0 if k == 0 else brentq(fn, t[k - 1], t[k], xtol=1e-9)
        end = duration if j == n - 1 else brentq(fn, t[j], t[j + 1], xtol=1e-9)
        out.append([float(start), float(end)])
        k = j + 1
    return out


@dataclass(frozen=True)
class TrackabilityReport:
    scenario: str
    vehicle: str
    definition: int                   # 1 (coplanar) or 2 (cone)
    theta_M_deg: float
    theta_b_deg: float
    eps: float
    infeasible_windows_s: list        # where the applicable definition fails
    theta_n_max_deg: float
    t_theta_n_max_s: float
    lambda_2: float
    lambda2_bound: float              # inf_t m|g + v_d_dot_3|, N
    prop2_ok: bool
    gain_condition_ok: bool
    gain_condition_lhs: float
    gain_condition_rhs: float
    peak_thrust_n: float              # max_t |f_ss|
    t_peak_thrust_s: float
    thrust_max_n: float               # the vehicle's maximum along body z
    thrust_ok: bool
    worst_case_force_n: float         # sqrt(3) lambda_2 + max |f_ss| (eq:f_d_max)
    duration_s: float
    safe: bool = field(default=False)
    problems: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return asdict(self)

    def table(self) -> str:
        """A table for people."""
        def yes(b):
            return "ok" if b else "FAIL"
        w = ", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in self.infeasible_windows_s) or "none"
        lines = [
            f"trackability of {self.scenario} (vehicle {self.vehicle}, {self.duration_s:g} s)",
            f"  attitude compatibility (Definition {self.definition}): "
            + (f"theta_M = {self.theta_M_deg:.3f} deg, theta_b = {self.theta_b_deg:.3f} deg (eps = {self.eps:g})"
               if self.definition == 2 else "coplanar rotors: theta_n must be 0"),
            f"    infeasible windows [s]     {w}",
            f"    peak theta_n               {self.theta_n_max_deg:.3f} deg at t = {self.t_theta_n_max_s:.3f} s",
            f"  Prop 2 (prop:goodR_c)        lambda_2 = {self.lambda_2:g} N < {self.lambda2_bound:.4f} N   {yes(self.prop2_ok)}",
            f"  gain condition (NOTES)       {self.gain_condition_lhs:.4f} > {self.gain_condition_rhs:.4f}   {yes(self.gain_condition_ok)}",
            f"  peak nominal thrust |f_ss|   {self.peak_thrust_n:.3f} N at t = {self.t_peak_thrust_s:.3f} s "
            f"(vehicle max {self.thrust_max_n:.3f} N)   {yes(self.thrust_ok)}",
            f"  worst-case |f_d| (eq:f_d_max) {self.worst_case_force_n:.3f} N",
            f"  verdict: {'can be flown' if self.safe else 'NOT SAFE: ' + '; '.join(self.problems)}",
        ]
        return "\n".join(lines)


def analyze(sc, dt: float = GRID_DT) -> TrackabilityReport:
    """The trackability report of a :class:`~offboard_vtol.config.Scenario`."""
    traj = sc.build_trajectory()
    veh, gains = sc.vehicle, sc.gains
    m, g, T = veh.mass, sc.g, sc.duration
    t = np.linspace(0.0, T, int(round(T / dt)) + 1)
    S = traj.sample_many(t)
    acc = S[:, 6:9].copy()
    acc[:, 2] += g
    R_d = S[:, 18:27].reshape(-1, 3, 3)
    f_ss = m * np.einsum("nji,nj->ni", R_d, acc)
    th = np.arctan2(np.hypot(f_ss[:, 0], f_ss[:, 1]), f_ss[:, 2])
    if veh.theta_M > 0:
        definition = 2
        theta_b = band_edge(veh.theta_M, gains.eps)
        level = theta_b
    else:
        definition = 1
        theta_b = 0.0
        level = 1e-9  # rad: theta_n must be zero; above round-off it is not
    windows = windows_above(traj, level, m, T, g, dt)
    bound = float(np.min(m * np.abs(g + S[:, 8])))
    ok_gain, lhs, rhs = gain_condition(gains.lambda_1, gains.lambda_2, gains.k_1, gains.k_2)
    fn = np.linalg.norm(f_ss, axis=1)
    kpk = int(np.argmax(fn))
    kth = int(np.argmax(th))
    problems = []
    prop2_ok = gains.lambda_2 < bound
    if not prop2_ok:
        problems.append(f"lambda_2 = {gains.lambda_2:g} N is not below the Prop 2 bound {bound:.4f} N")
    thrust_ok = bool(fn[kpk] <= veh.thrust_max)
    if not thrust_ok:
        problems.append(f"peak thrust {fn[kpk]:.3f} N exceeds the vehicle's {veh.thrust_max:.3f} N")
    return TrackabilityReport(
        scenario=sc.name, vehicle=veh.name, definition=definition,
        theta_M_deg=math.degrees(veh.theta_M), theta_b_deg=math.degrees(theta_b), eps=gains.eps,
        infeasible_windows_s=windows, theta_n_max_deg=math.degrees(float(th[kth])),
        t_theta_n_max_s=float(t[kth]), lambda_2=gains.lambda_2, lambda2_bound=bound,
        prop2_ok=bool(prop2_ok), gain_condition_ok=bool(ok_gain), gain_condition_lhs=lhs,
        gain_condition_rhs=rhs, peak_thrust_n=float(fn[kpk]), t_peak_thrust_s=float(t[kpk]),
        thrust_max_n=veh.thrust_max, thrust_ok=thrust_ok,
        worst_case_force_n=float(math.sqrt(3.0) * gains.lambda_2 + fn.max()), duration_s=T,
        safe=not problems, problems=problems)
