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
* The sufficient gain condition of the nested saturation (``docs/law.md`` §7),
  ``lambda_2 sat(2 k_2 lambda_1/lambda_2) > 4 k_1 lambda_1``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from numba import njit
from scipy.optimize import brentq

from .drag import drag_jet, hover_induced_coefficient
from .jit import JIT
from .planner import band_edge
from .reference import A_D, REF_A, REF_J, REF_RD, REF_SIZE, REF_V, R_d_of
from .stabilizer import gain_condition

__all__ = [
    "TrackabilityReport",
    "analyze",
    "nominal_force",
    "theta_n",
    "theta_n_of",
    "prop2_bound",
    "prop2_bound_of",
    "prop2_bound_terms",
    "trajectory_omega",
    "position_bandwidth",
    "windows_above",
    "infeasibility_level",
]

GRID_DT = 1e-3  # s, sampling of theta_n before the window edges are refined


def nominal_force(S: np.ndarray, mass: float, g: float = 9.81) -> np.ndarray:
    """``f_ss = m R_d^T (v_d_dot + g e3)`` [N] (eq:feed_force) of reference samples (N, REF_SIZE) -> (N, 3)."""
    S = np.atleast_2d(S)
    acc = S[:, A_D].copy()
    acc[:, 2] += g
    return mass * np.einsum("nji,nj->ni", R_d_of(S), acc)


@njit(**JIT)
def theta_n_of(ref, g=9.81):
    """Nominal tilt ``theta_n = angle(e3, f_ss)`` [rad] of one reference buffer (REF_SIZE,).

    ``f_ss / m = R_d^T (v_d_dot + g e3)`` (eq:feed_force); its direction does not depend on
    the mass. The one implementation: the trackability windows, the flight records and the
    MCAP internals all come here (:func:`theta_n` for many samples).
    """
    a0, a1, a2 = ref[REF_A], ref[REF_A + 1], ref[REF_A + 2] + g
    f = np.empty(3)
    for i in range(3):  # (R_d^T a)_i = sum_j R_d[j, i] a_j, R_d row-major from REF_RD
        f[i] = ref[REF_RD + i] * a0 + ref[REF_RD + 3 + i] * a1 + ref[REF_RD + 6 + i] * a2
    return math.atan2(math.sqrt(f[0] * f[0] + f[1] * f[1]), f[2])


@njit(**JIT)
def _theta_n_rows(S, g, out):
    for k in range(S.shape[0]):
        out[k] = theta_n_of(S[k], g)


def theta_n(S: np.ndarray, g: float = 9.81) -> np.ndarray:
    """:func:`theta_n_of` of reference samples (N, REF_SIZE) -> (N,) [rad]."""
    S = np.ascontiguousarray(np.atleast_2d(S), dtype=float)
    out = np.empty(S.shape[0])
    _theta_n_rows(S, float(g), out)
    return out


def prop2_bound_of(S: np.ndarray, mass: float, g: float = 9.81) -> float:
    """``inf m |g + v_d_dot_3|`` [N] over reference samples (N, REF_SIZE) (prop:goodR_c)."""
    return float(np.min(mass * np.abs(g + np.atleast_2d(S)[:, REF_A + 2])))


def _grid(duration: float, dt: float) -> np.ndarray:
    return np.linspace(0.0, duration, int(round(duration / dt)) + 1)


def prop2_bound(traj, mass: float, duration: float, g: float = 9.81, dt: float = GRID_DT) -> float:
    """``inf_t m |g + v_d_dot_3(t)|`` over ``[0, duration]`` [N] (prop:goodR_c)."""
    return prop2_bound_of(traj.sample_many(_grid(duration, dt)), mass, g)


def prop2_bound_terms(traj, vehicle, terms, duration: float, g: float = 9.81, dt: float = GRID_DT) -> float:
    """``inf_t (m (g + v_d_dot_3) + f_ff_3)`` [N] with the drag feed-forward of ``terms`` (docs/law.md §9).

    With the integral at its bound ``|zeta_3| <= D_3``, ``f_d_3 > 0`` holds when
    ``lambda_2 + D_3`` is below this (prop:goodR_c with eq:int_force).
    """
    S = traj.sample_many(_grid(duration, dt))
    f3 = vehicle.mass * (g + S[:, REF_A + 2])
    if terms.drag_feedforward:
        c_h = hover_induced_coefficient(vehicle.aero.c_I, vehicle.rotors.count, vehicle.mass, g)
        for k in range(S.shape[0]):
            r = S[k]
            f0, _, _ = drag_jet(r[REF_V : REF_V + 3], r[REF_A : REF_A + 3], r[REF_J : REF_J + 3], vehicle.aero.c_d, c_h)
            f3[k] += f0[2]
    return float(np.min(f3))


def infeasibility_level(theta_M: float, eps: float) -> float:
    """The level of ``theta_n`` above which the attitude is not trackable [rad]:
    ``theta_b`` for a force cone (Definition def:track_att_tilt), round-off above 0 for
    coplanar rotors (Definition def:track_att_quad)."""
    return band_edge(theta_M, eps) if theta_M > 0 else 1e-9


def windows_above(traj, level: float, duration: float, g: float = 9.81, dt: float = GRID_DT) -> list[list[float]]:
    """Intervals of ``[0, duration]`` where ``theta_n > level``; edges refined to 1e-9 s."""
    t = _grid(duration, dt)
    above = theta_n(traj.sample_many(t), g) > level
    buf = np.zeros(REF_SIZE)

    def fn(s):
        return theta_n_of(traj.sample_into(s, buf), float(g)) - level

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
    definition: int  # 1 (coplanar) or 2 (cone)
    theta_M_deg: float
    theta_b_deg: float
    eps: float
    infeasible_windows_s: list  # where the applicable definition fails
    theta_n_max_deg: float
    t_theta_n_max_s: float
    lambda_2: float
    lambda2_bound: float  # inf_t m|g + v_d_dot_3|, N
    prop2_ok: bool
    gain_condition_ok: bool
    gain_condition_lhs: float
    gain_condition_rhs: float
    peak_thrust_n: float  # max_t |f_ss|
    t_peak_thrust_s: float
    thrust_max_n: float  # the vehicle's maximum along body z
    thrust_ok: bool
    worst_case_force_n: float  # sqrt(3) lambda_2 + max |f_ss| (eq:f_d_max)
    duration_s: float
    # is the position loop fast enough for the trajectory? (docs/law.md §7; reported, not enforced)
    loop_pole_slow: float = math.nan  # 1/s, the slowest pole of the linearised stabilizer (no integral)
    trajectory_omega: float = 0.0  # rad/s, the median frequency of the reference acceleration's energy
    bias_error_m_per_n: float = math.nan  # m/N, steady position error per newton of unmodelled force
    error_at_trajectory_m_per_n: float = math.nan  # m/N, at trajectory_omega
    bandwidth_ok: bool = True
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
            + (
                f"theta_M = {self.theta_M_deg:.3f} deg, theta_b = {self.theta_b_deg:.3f} deg (eps = {self.eps:g})"
                if self.definition == 2
                else "coplanar rotors: theta_n must be 0"
            ),
            f"    infeasible windows [s]     {w}",
            f"    peak theta_n               {self.theta_n_max_deg:.3f} deg at t = {self.t_theta_n_max_s:.3f} s",
            f"  Prop 2 (prop:goodR_c)        lambda_2 = {self.lambda_2:g} N < {self.lambda2_bound:.4f} N   "
            f"{yes(self.prop2_ok)}",
            f"  gain condition (docs/law.md) {self.gain_condition_lhs:.4f} > {self.gain_condition_rhs:.4f}   "
            f"{yes(self.gain_condition_ok)}",
            f"  peak nominal thrust |f_ss|   {self.peak_thrust_n:.3f} N at t = {self.t_peak_thrust_s:.3f} s "
            f"(vehicle max {self.thrust_max_n:.3f} N)   {yes(self.thrust_ok)}",
            f"  worst-case |f_d| (eq:f_d_max) {self.worst_case_force_n:.3f} N",
            f"  bandwidth (docs/law.md §7)   slowest pole {self.loop_pole_slow:.3f} 1/s (needs >= half the "
            f"trajectory's {self.trajectory_omega:.3f} rad/s); per newton of unmodelled force "
            f"{self.bias_error_m_per_n:.3f} m steady, {self.error_at_trajectory_m_per_n:.3f} m at "
            f"{self.trajectory_omega:.2f} rad/s   "
            f"{'ok' if self.bandwidth_ok else 'SLOW'}",
            f"  verdict: {'can be flown' if self.safe else 'NOT SAFE: ' + '; '.join(self.problems)}",
        ]
        return "\n".join(lines)


def trajectory_omega(S: np.ndarray, dt: float, share: float = 0.5) -> float:
    """The angular frequency [rad/s] below which ``share`` of the reference acceleration's
    energy lies (its mean removed, a Hann window against the leakage of the window's ends),
    from samples ``S`` (N, REF_SIZE) every ``dt`` [s]."""
    a = np.atleast_2d(S)[:, REF_A : REF_A + 3]
    a = (a - a.mean(axis=0)) * np.hanning(len(a))[:, None]
    spec = (np.abs(np.fft.rfft(a, axis=0)) ** 2).sum(axis=1)
    if spec.sum() <= 1e-12 * max(len(a), 1):
        return 0.0
    freqs = np.fft.rfftfreq(len(a), dt)
    k = int(np.searchsorted(np.cumsum(spec) / spec.sum(), share))
    return float(2.0 * math.pi * freqs[min(k, len(freqs) - 1)])


def position_bandwidth(gains, mass: float, omega: float) -> tuple[float, float, float, bool]:
    """The linearised position loop ``m s^2 + k_2 s + k_2 k_1`` (per axis, docs/law.md §7).

    Returns ``(slowest pole [1/s], steady error per newton [m/N], error per newton at
    omega [m/N], ok)``: ok when the slowest pole is at least half the trajectory's
    frequency. With the integral (docs/law.md §9.3) the steady error is 0.
    """
    m, k1, k2 = mass, gains.k_1, gains.k_2
    poles = np.roots([m, k2, k2 * k1])
    slow = float(np.min(np.abs(poles.real)))
    integral = getattr(getattr(gains, "terms", None), "integral", None)
    steady = 0.0 if integral is not None else 1.0 / (k1 * k2)
    s = 1j * omega
    if integral is not None:
        kappa = integral.rate  # the integral's loop: m s^3 + k_2 s^2 + k_2 (k_1 + kappa) s + kappa k_2 k_1
        at = abs(s / (m * s**3 + k2 * s**2 + k2 * (k1 + kappa) * s + kappa * k2 * k1)) if omega > 0 else 0.0
    else:
        at = abs(1.0 / (m * s**2 + k2 * s + k2 * k1))
    return slow, steady, float(at), slow >= 0.5 * omega


def analyze(sc, dt: float = GRID_DT) -> TrackabilityReport:
    """The trackability report of a :class:`~offboard_vtol.config.Scenario`."""
    traj = sc.build_trajectory()
    veh, gains = sc.vehicle, sc.gains
    m, g, T = veh.mass, sc.g, sc.duration
    t = _grid(T, dt)
    S = traj.sample_many(t)
    f_ss = nominal_force(S, m, g)
    th = theta_n(S, g)
    if veh.theta_M > 0:
        definition = 2
        theta_b = band_edge(veh.theta_M, gains.eps)
    else:
        definition = 1
        theta_b = 0.0
    windows = windows_above(traj, infeasibility_level(veh.theta_M, gains.eps), T, g, dt)
    bound = prop2_bound_of(S, m, g)
    ok_gain, lhs, rhs = gain_condition(gains.lambda_1, gains.lambda_2, gains.k_1, gains.k_2)
    fn = np.linalg.norm(f_ss, axis=1)
    w_traj = trajectory_omega(S, dt)
    slow, steady, at_w, bw_ok = position_bandwidth(gains, m, w_traj)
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
        scenario=sc.name,
        vehicle=veh.name,
        definition=definition,
        theta_M_deg=math.degrees(veh.theta_M),
        theta_b_deg=math.degrees(theta_b),
        eps=gains.eps,
        infeasible_windows_s=windows,
        theta_n_max_deg=math.degrees(float(th[kth])),
        t_theta_n_max_s=float(t[kth]),
        lambda_2=gains.lambda_2,
        lambda2_bound=bound,
        prop2_ok=bool(prop2_ok),
        gain_condition_ok=bool(ok_gain),
        gain_condition_lhs=lhs,
        gain_condition_rhs=rhs,
        peak_thrust_n=float(fn[kpk]),
        t_peak_thrust_s=float(t[kpk]),
        thrust_max_n=veh.thrust_max,
        thrust_ok=thrust_ok,
        worst_case_force_n=float(math.sqrt(3.0) * gains.lambda_2 + fn.max()),
        duration_s=T,
        loop_pole_slow=slow,
        trajectory_omega=w_traj,
        bias_error_m_per_n=steady,
        error_at_trajectory_m_per_n=at_w,
        bandwidth_ok=bool(bw_ok),
        safe=not problems,
        problems=problems,
    )
