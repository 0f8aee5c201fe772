"""Reference trajectories with derivatives up to snap (Assumption assum_setpoint: C4).

* :class:`Hover`: a fixed point and heading.
* :class:`Circle`: the paper's circle ``x_d = c + r (cos phi, sin phi, 0)``
  with ``phi = Omega_d(t) t`` (the product as printed, NOTES section 5) or
  ``phi = int Omega_d`` (``phase: integral``), ``Omega_d(t) = Omega_1 +
  (Omega_2 - Omega_1) S((t - t_s)/T_r)`` and the C4 smoothstep
  ``S(x) = 126x^5 - 420x^6 + 540x^7 - 315x^8 + 70x^9``.
* :class:`Lemniscate`: Gerono's figure eight ``x_d = c + a (sin phi, sin phi cos phi, 0)``
  with the same phase law (``Omega_1 = 0`` starts from rest).
* :class:`MinSnap`: piecewise degree-9 polynomials through waypoints (x, y, z,
  yaw), minimum integral of squared snap, C6 at the waypoints and at rest
  (derivatives 1..4 zero) at both ends; held at the ends outside the time span.

Each trajectory writes :mod:`offboard_vtol.reference` samples with a compiled
kernel: ``traj.kernel(t, *traj.args, out)``. :meth:`Trajectory.sample` returns
a named :class:`~offboard_vtol.reference.ReferenceSample` for people.
"""
from __future__ import annotations

import math
from math import factorial

import numpy as np
from numba import njit

from .geometry import _JIT, rot_x, rot_y, rot_z, mm
from .reference import REF_SIZE, ReferenceSample, fill_attitude

__all__ = ["Trajectory", "Hover", "Circle", "Lemniscate", "MinSnap", "smoothstep9",
           "phase_jet", "G"]

G = 9.81  # m/s^2, gravity used throughout (paper: -g e3)


# --------------------------------------------------------------------------- kernels
@njit(**_JIT)
def smoothstep9(x):
    """``(S, S', S'', S''', S'''', int_0^x S)`` of the C4 smoothstep, clamped outside [0, 1]."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0, 0.0, 0.0, 0.5 + (x - 1.0)
    x2 = x * x
    x3 = x2 * x
    x4 = x3 * x
    x5 = x4 * x
    S = x5 * (126.0 - 420.0 * x + 540.0 * x2 - 315.0 * x3 + 70.0 * x4)
    S1 = x4 * (630.0 - 2520.0 * x + 3780.0 * x2 - 2520.0 * x3 + 630.0 * x4)
    S2 = x3 * (2520.0 - 12600.0 * x + 22680.0 * x2 - 17640.0 * x3 + 5040.0 * x4)
    S3 = x2 * (7560.0 - 50400.0 * x + 113400.0 * x2 - 105840.0 * x3 + 35280.0 * x4)
    S4 = x * (15120.0 - 151200.0 * x + 453600.0 * x2 - 529200.0 * x3 + 211680.0 * x4)
    I = x5 * x * (21.0 - 60.0 * x + 67.5 * x2 - 35.0 * x3 + 7.0 * x4)
    return S, S1, S2, S3, S4, I


@njit(**_JIT)
def phase_jet(t, omega_1, omega_2, t_s, T_r, integral):
    """``(phi, phi', phi'', phi''', phi'''')`` of the ramped phase (NOTES section 5)."""
    S, S1, S2, S3, S4, I = smoothstep9((t - t_s) / T_r)
    dW = omega_2 - omega_1
    W0 = omega_1 + dW * S
    W1 = dW * S1 / T_r
    W2 = dW * S2 / (T_r * T_r)
    W3 = dW * S3 / (T_r * T_r * T_r)
    W4 = dW * S4 / (T_r * T_r * T_r * T_r)
    if integral:
        return omega_1 * t + dW * T_r * I, W0, W1, W2, W3
    return W0 * t, W1 * t + W0, W2 * t + 2.0 * W1, W3 * t + 3.0 * W2, W4 * t + 4.0 * W3


@njit(**_JIT)
def _exp_jet(p0, p1, p2, p3, p4):
    """Derivatives 0..4 of ``exp(i phi)`` given those of ``phi`` (Faa di Bruno)."""
    z = complex(math.cos(p0), math.sin(p0))
    z1 = 1j * p1 * z
    z2 = (1j * p2 - p1 * p1) * z
    z3 = (1j * p3 - 3.0 * p1 * p2 - 1j * p1 ** 3) * z
    z4 = (1j * p4 - 4.0 * p1 * p3 - 3.0 * p2 * p2 - 6j * p1 * p1 * p2 + p1 ** 4) * z
    return z, z1, z2, z3, z4


@njit(**_JIT)
def hover_kernel(t, p, out):
    """``p = [x, y, z, psi, R_0 (9)]``."""
    for k in range(15):
        out[k] = 0.0
    out[0], out[1], out[2] = p[0], p[1], p[2]
    fill_attitude(out, p[3], 0.0, 0.0, p[4:13].reshape(3, 3))


@njit(**_JIT)
def circle_kernel(t, p, out):
    """``p = [cx, cy, cz, r, Omega_1, Omega_2, t_s, T_r, integral, psi, R_0 (9)]``."""
    ph = phase_jet(t, p[4], p[5], p[6], p[7], p[8] > 0.5)
    z = _exp_jet(ph[0], ph[1], ph[2], ph[3], ph[4])
    r = p[3]
    for k in range(5):
        out[3 * k] = r * z[k].real
        out[3 * k + 1] = r * z[k].imag
        out[3 * k + 2] = 0.0
    out[0] += p[0]
    out[1] += p[1]
    out[2] += p[2]
    fill_attitude(out, p[9], 0.0, 0.0, p[10:19].reshape(3, 3))


@njit(**_JIT)
def lemniscate_kernel(t, p, out):
    """``p = [cx, cy, cz, a, Omega_1, Omega_2, t_s, T_r, integral, psi, R_0 (9)]``.

    ``x = a sin(phi)``, ``y = a sin(phi) cos(phi) = (a/2) sin(2 phi)``.
    """
    ph = phase_jet(t, p[4], p[5], p[6], p[7], p[8] > 0.5)
    z = _exp_jet(ph[0], ph[1], ph[2], ph[3], ph[4])
    z2 = _exp_jet(2.0 * ph[0], 2.0 * ph[1], 2.0 * ph[2], 2.0 * ph[3], 2.0 * ph[4])
    a = p[3]
    for k in range(5):
        out[3 * k] = a * z[k].imag
        out[3 * k + 1] = 0.5 * a * z2[k].imag
        out[3 * k + 2] = 0.0
    out[0] += p[0]
    out[1] += p[1]
    out[2] += p[2]
    fill_attitude(out, p[9], 0.0, 0.0, p[10:19].reshape(3, 3))


@njit(**_JIT)
def minsnap_kernel(t, knots, coeffs, R_0, out):
    """Piecewise polynomials: ``coeffs[i, axis, k]`` multiplies ``tau^k`` on segment i,
    ``tau = (t - knots[i])/(knots[i+1] - knots[i])``; axes x, y, z, psi."""
    nseg = coeffs.shape[0]
    deg = coeffs.shape[2] - 1
    hold = False
    if t <= knots[0]:
        i = 0
        tau = 0.0
        hold = True
    elif t >= knots[nseg]:
        i = nseg - 1
        tau = 1.0
        hold = True
    else:
        i = np.searchsorted(knots, t, side="right") - 1
        if i > nseg - 1:
            i = nseg - 1
        tau = (t - knots[i]) / (knots[i + 1] - knots[i])
    T = knots[i + 1] - knots[i]
    psi = np.zeros(3)
    for ax in range(4):
        c = coeffs[i, ax]
        for n in range(5):
            if hold and n > 0:
                val = 0.0
            else:
                # n-th derivative in tau, Horner's scheme
                val = 0.0
                for k in range(deg, n - 1, -1):
                    f = 1.0
                    for m in range(n):
                        f *= k - m
                    val = val * tau + f * c[k]
                val /= T ** n
            if ax < 3:
                out[3 * n + ax] = val
            elif n < 3:
                psi[n] = val
    fill_attitude(out, psi[0], psi[1], psi[2], R_0)


# --------------------------------------------------------------------------- classes
def _tilt(roll_deg: float, pitch_deg: float) -> np.ndarray:
    return np.ascontiguousarray(mm(rot_y(math.radians(pitch_deg)), rot_x(math.radians(roll_deg))))


class Trajectory:
    """Base class: ``kernel(t, *args, out)`` writes a reference sample into ``out``."""

    kind = "trajectory"
    kernel = None
    args: tuple = ()
    duration: float = math.inf   # s; the natural end of the trajectory (inf if none)

    def sample_into(self, t: float, out: np.ndarray) -> np.ndarray:
        self.kernel(float(t), *self.args, out)
        return out

    def sample(self, t: float) -> ReferenceSample:
        return ReferenceSample.from_buffer(t, self.sample_into(t, np.zeros(REF_SIZE)))

    def sample_many(self, timepts) -> np.ndarray:
        """``(N, REF_SIZE)`` array of samples at ``timepts`` [s]."""
        timepts = np.asarray(timepts, dtype=float)
        out = np.zeros((timepts.size, REF_SIZE))
        for k, t in enumerate(timepts):
            self.kernel(float(t), *self.args, out[k])
        return out

    def theta_n(self, timepts, mass: float, g: float = G) -> np.ndarray:
        """Nominal tilt ``theta_n(t) = angle(e3, f_ss)`` [rad], ``f_ss = m R_d^T (v_d_dot + g e3)`` (eq:feed_force)."""
        S = self.sample_many(timepts)
        acc = S[:, 6:9].copy()
        acc[:, 2] += g
        R_d = S[:, 18:27].reshape(-1, 3, 3)
        f_ss = mass * np.einsum("nji,nj->ni", R_d, acc)
        return np.arctan2(np.hypot(f_ss[:, 0], f_ss[:, 1]), f_ss[:, 2])


class Hover(Trajectory):
    kind = "hover"

    def __init__(self, position=(0.0, 0.0, 1.0), yaw_deg: float = 0.0, roll_deg: float = 0.0,
                 pitch_deg: float = 0.0):
        p = np.zeros(13)
        p[0:3] = np.asarray(position, dtype=float)
        p[3] = math.radians(yaw_deg)
        p[4:13] = _tilt(roll_deg, pitch_deg).ravel()
        self.kernel = hover_kernel
        self.args = (p,)


class _Phased(Trajectory):
    def __init__(self, kernel, center, size, omega_1, omega_2, t_s, T_r, phase, yaw_deg,
                 roll_deg, pitch_deg):
        if phase not in ("product", "integral"):
            raise ValueError(f"phase must be 'product' or 'integral', not {phase!r}")
        if T_r <= 0:
            raise ValueError(f"T_r must be > 0, not {T_r!r}")
        p = np.zeros(19)
        p[0:3] = np.asarray(center, dtype=float)
        p[3:10] = [size, omega_1, omega_2, t_s, T_r, 1.0 if phase == "integral" else 0.0,
                   math.radians(yaw_deg)]
        p[10:19] = _tilt(roll_deg, pitch_deg).ravel()
        self.kernel = kernel
        self.args = (p,)

    def Omega_d(self, timepts) -> np.ndarray:
        """The angular-rate schedule ``Omega_d(t)`` [rad/s] (the top of the paper's trackability figure)."""
        p = self.args[0]
        x = (np.asarray(timepts, dtype=float) - p[6]) / p[7]
        S = np.array([smoothstep9(float(v))[0] for v in np.ravel(x)]).reshape(np.shape(x))
        return p[4] + (p[5] - p[4]) * S


class Circle(_Phased):
    """The paper's circle (NOTES section 5); defaults are the values that reproduce it."""

    kind = "circle"

    def __init__(self, center=(0.0, 0.0, 0.0), radius: float = 1.0, omega_1: float = 1.0740047,
                 omega_2: float = 1.2813876, t_s: float = 13.390116, T_r: float = 14.052452,
                 phase: str = "product", yaw_deg: float = 0.0, roll_deg: float = 0.0,
                 pitch_deg: float = 0.0):
        super().__init__(circle_kernel, center, radius, omega_1, omega_2, t_s, T_r, phase,
                         yaw_deg, roll_deg, pitch_deg)


class Lemniscate(_Phased):
    kind = "lemniscate"

    def __init__(self, center=(0.0, 0.0, 1.0), size: float = 1.0, omega_1: float = 0.0,
                 omega_2: float = 0.8, t_s: float = 0.0, T_r: float = 5.0,
                 phase: str = "integral", yaw_deg: float = 0.0, roll_deg: float = 0.0,
                 pitch_deg: float = 0.0):
        super().__init__(lemniscate_kernel, center, size, omega_1, omega_2, t_s, T_r, phase,
                         yaw_deg, roll_deg, pitch_deg)


class MinSnap(Trajectory):
    """Minimum-snap piecewise polynomials through waypoints ``[x, y, z, yaw_deg]``.

    Degree 9 per segment in normalised time. Constraints: waypoint values;
    derivatives 1..4 zero at both ends (rest, C4 with the hold outside); at
    interior waypoints continuity of derivatives 1..6. The free coefficients
    minimise ``sum_i int snap^2 dt`` (the KKT system is solved exactly, per axis).
    Yaw is unwrapped between waypoints.
    """

    kind = "minsnap"
    DEG = 9
    CONT = 6

    def __init__(self, waypoints, durations, t0: float = 0.0, roll_deg: float = 0.0,
                 pitch_deg: float = 0.0):
        W = np.asarray(waypoints, dtype=float)
        if W.ndim != 2 or W.shape[1] not in (3, 4) or W.shape[0] < 2:
            raise ValueError(f"waypoints must be a list of >= 2 [x, y, z] or [x, y, z, yaw_deg], got shape {W.shape}")
        if W.shape[1] == 3:
            W = np.hstack([W, np.zeros((W.shape[0], 1))])
        T = np.asarray(durations, dtype=float).ravel()
        if T.size != W.shape[0] - 1 or np.any(~(T > 0)):
            raise ValueError(f"durations must be {W.shape[0] - 1} positive numbers, got {list(T)}")
        yaw = np.unwrap(np.radians(W[:, 3]))
        vals = np.column_stack([W[:, :3], yaw])
        coeffs = np.zeros((T.size, 4, self.DEG + 1))
        for ax in range(4):
            coeffs[:, ax, :] = self._solve_axis(vals[:, ax], T)
        self.knots = np.concatenate([[t0], t0 + np.cumsum(T)])
        self.coeffs = coeffs
        self.duration = float(self.knots[-1])
        self.kernel = minsnap_kernel
        self.args = (self.knots, self.coeffs, _tilt(roll_deg, pitch_deg))

    @classmethod
    def _snap_cost(cls, T: float) -> np.ndarray:
        """``Q`` with ``c^T Q c = int_0^T (d^4x/dt^4)^2 dt`` for ``x = sum c_k (t/T)^k``."""
        n = cls.DEG + 1
        Q = np.zeros((n, n))
        for i in range(4, n):
            for j in range(4, n):
                ci = factorial(i) / factorial(i - 4)
                cj = factorial(j) / factorial(j - 4)
                Q[i, j] = ci * cj / (i + j - 7)
        return Q / T ** 7

    @classmethod
    def _deriv_row(cls, tau: float, n: int, T: float) -> np.ndarray:
        """Row ``r`` with ``r @ c = d^n x/dt^n`` at normalised time ``tau``."""
        row = np.zeros(cls.DEG + 1)
        for k in range(n, cls.DEG + 1):
            row[k] = factorial(k) / factorial(k - n) * tau ** (k - n)
        return row / T ** n

    @classmethod
    def _solve_axis(cls, v: np.ndarray, T: np.ndarray) -> np.ndarray:
        nseg, m = T.size, cls.DEG + 1
        N = nseg * m
        Q = np.zeros((N, N))
        rows, rhs = [], []

        def put(seg, row):
            full = np.zeros(N)
            full[seg * m:(seg + 1) * m] = row
            return full

        for i in range(nseg):
            Q[i * m:(i + 1) * m, i * m:(i + 1) * m] = cls._snap_cost(T[i])
            rows.append(put(i, cls._deriv_row(0.0, 0, T[i])))
            rhs.append(v[i])
            rows.append(put(i, cls._deriv_row(1.0, 0, T[i])))
            rhs.append(v[i + 1])
        for n in range(1, 5):
            rows.append(put(0, cls._deriv_row(0.0, n, T[0])))
            rhs.append(0.0)
            rows.append(put(nseg - 1, cls._deriv_row(1.0, n, T[-1])))
            rhs.append(0.0)
        for i in range(nseg - 1):
            for n in range(1, cls.CONT + 1):
                rows.append(put(i, cls._deriv_row(1.0, n, T[i])) - put(i + 1, cls._deriv_row(0.0, n, T[i + 1])))
                rhs.append(0.0)
        A = np.array(rows)
        b = np.array(rhs)
        K = np.block([[2.0 * Q, A.T], [A, np.zeros((A.shape[0], A.shape[0]))]])
        sol = np.linalg.lstsq(K, np.concatenate([np.zeros(N), b]), rcond=None)[0]
        return sol[:N].reshape(nseg, m)


@njit(**_JIT)
def transfer_kernel(t, p, out):
    """``p = [a (3), b (3), t0, T, psi, R_0 (9)]``: ``x_d = a + (b - a) S((t - t0)/T)``."""
    S = smoothstep9((t - p[6]) / p[7])
    for k in range(5):
        s = S[k] / p[7] ** k
        for i in range(3):
            out[3 * k + i] = (p[3 + i] - p[i]) * s
    for i in range(3):
        out[i] += p[i]
    fill_attitude(out, p[8], 0.0, 0.0, p[9:18].reshape(3, 3))


class Transfer(Trajectory):
    """A smooth, C4 move from ``a`` to ``b`` (rest to rest) starting at ``t0``, at most ``speed`` [m/s].

    Holding is a transfer of zero length. :meth:`retarget` starts a new move from
    where the reference is at ``t`` (used by the onboard modes of the simulator
    and by the daemon's take-off)."""

    kind = "transfer"
    PEAK_SLOPE = 2.4609375   # max S'(x) of the C4 smoothstep, at x = 1/2

    def __init__(self, a=(0.0, 0.0, 0.0), b=None, t0: float = 0.0, speed: float = 1.0, yaw_deg: float = 0.0):
        self._p = np.zeros(18)
        self._p[9:18] = np.eye(3).ravel()
        self._p[8] = math.radians(yaw_deg)
        self.kernel = transfer_kernel
        self.args = (self._p,)
        self.retarget(t0, b if b is not None else a, speed, start=a)

    def retarget(self, t: float, b, speed: float = 1.0, start=None, yaw: float | None = None) -> None:
        """Move to ``b`` from the reference at ``t`` (or from ``start``), at peak speed ``speed``."""
        a = np.asarray(start, dtype=float) if start is not None else self.sample(t).x_d
        b = np.asarray(b, dtype=float)
        d = float(np.linalg.norm(b - a))
        self._p[0:3], self._p[3:6] = a, b
        self._p[6] = t
        self._p[7] = max(self.PEAK_SLOPE * d / max(speed, 1e-6), 1e-3)
        if yaw is not None:
            self._p[8] = yaw
        self.duration = t + self._p[7]

    @property
    def target(self) -> np.ndarray:
        return self._p[3:6].copy()
