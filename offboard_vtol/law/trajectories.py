"""Reference trajectories with derivatives up to snap (Assumption assum_setpoint: C4).

* :class:`Hover`: a fixed point and heading.
* :class:`Circle`: the paper's circle ``x_d = c + r (cos phi, sin phi, 0)``
  with ``phi = Omega_d(t) t`` (the product as printed, docs/law.md §5) or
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
a named :class:`~offboard_vtol.reference.ReferenceSample` for people. The
trajectories here take one parameter vector each (``args == (p,)``) and have a
kind code (:data:`KIND_CODES`), so a compiled caller (the controller's
``update``, the compiled closed loop) evaluates any of them through one kernel,
:func:`reference_kernel` ``(code, t, p, out)``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from math import factorial
from typing import Any

import numpy as np
from numba import njit

from . import vec3
from .geometry import mm, rot_x, rot_y
from .jit import JIT
from .reference import REF_PSI, REF_SIZE, REF_X, ReferenceSample, fill_attitude

__all__ = [
    "Trajectory",
    "Hover",
    "Circle",
    "Lemniscate",
    "MinSnap",
    "Transfer",
    "smoothstep9",
    "phase_jet",
    "reference_kernel",
    "kind_code",
    "KIND_CODES",
    "G",
]

G = 9.81  # m/s^2, gravity used throughout (paper: -g e3)


# --------------------------------------------------------------------------- parameter packs
# hover: [x, y, z, psi, R_0 (9)]
HP_POS, HP_PSI, HP_R0, HP_SIZE = 0, 3, 4, 13
# circle and lemniscate: [cx, cy, cz, size, Omega_1, Omega_2, t_s, T_r, integral, psi, R_0 (9)]
CP_CENTER, CP_SIZE, CP_W1, CP_W2, CP_TS, CP_TR, CP_INTEGRAL, CP_PSI, CP_R0, CP_LEN = 0, 3, 4, 5, 6, 7, 8, 9, 10, 19
# transfer: [a (3), b (3), t0, T, psi, R_0 (9)]
TP_A, TP_B, TP_T0, TP_T, TP_PSI, TP_R0, TP_SIZE = 0, 3, 6, 7, 8, 9, 18
# minimum snap: [R_0 (9), segments, coefficients per axis, knots (segments + 1), coefficients
# (segments, 4 axes, coefficients per axis) row-major]
MP_R0, MP_NSEG, MP_NCOEF, MP_KNOTS = 0, 9, 10, 11


# --------------------------------------------------------------------------- kernels
@njit(**JIT)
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


@njit(**JIT)
def phase_jet(t, omega_1, omega_2, t_s, T_r, integral):
    """``(phi, phi', phi'', phi''', phi'''')`` of the ramped phase (``docs/law.md``, "The paper's circle")."""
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


@njit(**JIT)
def _exp_jet(p0, p1, p2, p3, p4):
    """Derivatives 0..4 of ``exp(i phi)`` given those of ``phi`` (Faa di Bruno)."""
    z = complex(math.cos(p0), math.sin(p0))
    z1 = 1j * p1 * z
    z2 = (1j * p2 - p1 * p1) * z
    z3 = (1j * p3 - 3.0 * p1 * p2 - 1j * p1**3) * z
    z4 = (1j * p4 - 4.0 * p1 * p3 - 3.0 * p2 * p2 - 6j * p1 * p1 * p2 + p1**4) * z
    return z, z1, z2, z3, z4


@njit(**JIT)
def hover_kernel(t, p, out):
    """``p = [x, y, z, psi, R_0 (9)]`` (``HP_*``)."""
    for k in range(REF_PSI):
        out[k] = 0.0
    for i in range(3):
        out[REF_X + i] = p[HP_POS + i]
    fill_attitude(out, p[HP_PSI], 0.0, 0.0, vec3.m33_at(p, HP_R0))


@njit(**JIT)
def circle_kernel(t, p, out):
    """``p = [cx, cy, cz, r, Omega_1, Omega_2, t_s, T_r, integral, psi, R_0 (9)]`` (``CP_*``).

    Derivative ``k`` of ``x_d`` goes to ``out[3 k .. 3 k + 2]`` (``REF_X`` .. ``REF_S``)."""
    ph = phase_jet(t, p[CP_W1], p[CP_W2], p[CP_TS], p[CP_TR], p[CP_INTEGRAL] > 0.5)
    z = _exp_jet(ph[0], ph[1], ph[2], ph[3], ph[4])
    r = p[CP_SIZE]
    for k in range(5):
        out[REF_X + 3 * k] = r * z[k].real
        out[REF_X + 3 * k + 1] = r * z[k].imag
        out[REF_X + 3 * k + 2] = 0.0
    for i in range(3):
        out[REF_X + i] += p[CP_CENTER + i]
    fill_attitude(out, p[CP_PSI], 0.0, 0.0, vec3.m33_at(p, CP_R0))


@njit(**JIT)
def lemniscate_kernel(t, p, out):
    """``p = [cx, cy, cz, a, Omega_1, Omega_2, t_s, T_r, integral, psi, R_0 (9)]`` (``CP_*``).

    ``x = a sin(phi)``, ``y = a sin(phi) cos(phi) = (a/2) sin(2 phi)``.
    """
    ph = phase_jet(t, p[CP_W1], p[CP_W2], p[CP_TS], p[CP_TR], p[CP_INTEGRAL] > 0.5)
    z = _exp_jet(ph[0], ph[1], ph[2], ph[3], ph[4])
    z2 = _exp_jet(2.0 * ph[0], 2.0 * ph[1], 2.0 * ph[2], 2.0 * ph[3], 2.0 * ph[4])
    a = p[CP_SIZE]
    for k in range(5):
        out[REF_X + 3 * k] = a * z[k].imag
        out[REF_X + 3 * k + 1] = 0.5 * a * z2[k].imag
        out[REF_X + 3 * k + 2] = 0.0
    for i in range(3):
        out[REF_X + i] += p[CP_CENTER + i]
    fill_attitude(out, p[CP_PSI], 0.0, 0.0, vec3.m33_at(p, CP_R0))


@njit(**JIT)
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
                val /= T**n
            if ax < 3:
                out[REF_X + 3 * n + ax] = val
            elif n < 3:
                psi[n] = val
    fill_attitude(out, psi[0], psi[1], psi[2], vec3.m33(R_0))


@njit(**JIT)
def minsnap_packed_kernel(t, p, out):
    """:func:`minsnap_kernel` on its parameters in one vector (``MP_*``); views, no copies."""
    nseg, ncoef = int(p[MP_NSEG]), int(p[MP_NCOEF])
    o = MP_KNOTS + nseg + 1
    knots = p[MP_KNOTS:o]
    coeffs = p[o : o + nseg * 4 * ncoef].reshape((nseg, 4, ncoef))
    minsnap_kernel(t, knots, coeffs, p[MP_R0 : MP_R0 + 9].reshape((3, 3)), out)


# --------------------------------------------------------------------------- classes
def _tilt(roll_deg: float, pitch_deg: float) -> np.ndarray:
    return np.ascontiguousarray(mm(rot_y(math.radians(pitch_deg)), rot_x(math.radians(roll_deg))))


class Trajectory(ABC):
    """The interface every reference trajectory implements.

    A trajectory is a compiled kernel and its parameter pack: ``kernel(t, *args, out)``
    writes the :mod:`~offboard_vtol.law.reference` sample at ``t`` [s] into ``out``
    (REF_SIZE,) without allocating. Subclasses set ``kind``, ``kernel`` and ``args`` in
    their constructor and may set ``duration`` (their natural end) and override
    :meth:`Omega_d` (their angular-rate schedule).
    """

    kind: str = "trajectory"
    kernel: Any = None  # a numba kernel (t, *args, out) -> None
    args: tuple = ()
    duration: float = math.inf  # s; the natural end of the trajectory (inf if none)

    @abstractmethod
    def __init__(self, *args, **kwargs) -> None: ...

    def sample_into(self, t: float, out: np.ndarray) -> np.ndarray:
        self.kernel(float(t), *self.args, out)
        return out

    def sample(self, t: float) -> ReferenceSample:
        return ReferenceSample.from_buffer(t, self.sample_into(t, np.zeros(REF_SIZE)))

    def sample_many(self, timepts) -> np.ndarray:
        """``(N, REF_SIZE)`` array of samples at ``timepts`` [s]."""
        timepts = np.asarray(timepts, dtype=float)
        out = np.zeros((timepts.size, REF_SIZE))
        for k, t in enumerate(timepts.ravel()):
            self.kernel(float(t), *self.args, out[k])
        return out

    def Omega_d(self, timepts) -> np.ndarray:
        """The angular-rate schedule ``Omega_d(t)`` [rad/s]; NaN for a trajectory without one."""
        return np.full(np.shape(timepts), np.nan)


class Hover(Trajectory):
    kind = "hover"

    def __init__(self, position=(0.0, 0.0, 1.0), yaw_deg: float = 0.0, roll_deg: float = 0.0, pitch_deg: float = 0.0):
        p = np.zeros(HP_SIZE)
        p[HP_POS : HP_POS + 3] = np.asarray(position, dtype=float)
        p[HP_PSI] = math.radians(yaw_deg)
        p[HP_R0 : HP_R0 + 9] = _tilt(roll_deg, pitch_deg).ravel()
        self.kernel = hover_kernel
        self.args = (p,)


class _Phased(Trajectory):
    def __init__(self, kernel, center, size, omega_1, omega_2, t_s, T_r, phase, yaw_deg, roll_deg, pitch_deg):
        if phase not in ("product", "integral"):
            raise ValueError(f"phase must be 'product' or 'integral', not {phase!r}")
        if T_r <= 0:
            raise ValueError(f"T_r must be > 0, not {T_r!r}")
        p = np.zeros(CP_LEN)
        p[CP_CENTER : CP_CENTER + 3] = np.asarray(center, dtype=float)
        p[CP_SIZE], p[CP_W1], p[CP_W2], p[CP_TS], p[CP_TR] = size, omega_1, omega_2, t_s, T_r
        p[CP_INTEGRAL] = 1.0 if phase == "integral" else 0.0
        p[CP_PSI] = math.radians(yaw_deg)
        p[CP_R0 : CP_R0 + 9] = _tilt(roll_deg, pitch_deg).ravel()
        self.kernel = kernel
        self.args = (p,)

    def Omega_d(self, timepts) -> np.ndarray:
        """The angular-rate schedule ``Omega_d(t)`` [rad/s] (the top of the paper's trackability figure)."""
        p = self.args[0]
        x = (np.asarray(timepts, dtype=float) - p[CP_TS]) / p[CP_TR]
        if x.ndim == 0:  # one instant: no arrays (the flight records' path)
            return p[CP_W1] + (p[CP_W2] - p[CP_W1]) * smoothstep9(float(x))[0]
        S = np.array([smoothstep9(float(v))[0] for v in np.ravel(x)]).reshape(np.shape(x))
        return p[CP_W1] + (p[CP_W2] - p[CP_W1]) * S


class Circle(_Phased):
    """The paper's circle (``docs/law.md``, "The paper's circle"); defaults are the values that reproduce it."""

    kind = "circle"

    def __init__(
        self,
        center=(0.0, 0.0, 0.0),
        radius: float = 1.0,
        omega_1: float = 1.0740047,
        omega_2: float = 1.2813876,
        t_s: float = 13.390116,
        T_r: float = 14.052452,
        phase: str = "product",
        yaw_deg: float = 0.0,
        roll_deg: float = 0.0,
        pitch_deg: float = 0.0,
    ):
        super().__init__(circle_kernel, center, radius, omega_1, omega_2, t_s, T_r, phase, yaw_deg, roll_deg, pitch_deg)


class Lemniscate(_Phased):
    kind = "lemniscate"

    def __init__(
        self,
        center=(0.0, 0.0, 1.0),
        size: float = 1.0,
        omega_1: float = 0.0,
        omega_2: float = 0.8,
        t_s: float = 0.0,
        T_r: float = 5.0,
        phase: str = "integral",
        yaw_deg: float = 0.0,
        roll_deg: float = 0.0,
        pitch_deg: float = 0.0,
    ):
        super().__init__(
            lemniscate_kernel, center, size, omega_1, omega_2, t_s, T_r, phase, yaw_deg, roll_deg, pitch_deg
        )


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

    def __init__(self, waypoints, durations, t0: float = 0.0, roll_deg: float = 0.0, pitch_deg: float = 0.0):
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
        knots = np.concatenate([[t0], t0 + np.cumsum(T)])
        o = MP_KNOTS + knots.size
        p = np.zeros(o + coeffs.size)
        p[MP_R0 : MP_R0 + 9] = _tilt(roll_deg, pitch_deg).ravel()
        p[MP_NSEG], p[MP_NCOEF] = T.size, self.DEG + 1
        p[MP_KNOTS:o] = knots
        p[o:] = coeffs.ravel()
        self.knots = p[MP_KNOTS:o]  # views of the parameter vector
        self.coeffs = p[o:].reshape(coeffs.shape)
        self.duration = float(self.knots[-1])
        self.kernel = minsnap_packed_kernel
        self.args = (p,)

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
        return Q / T**7

    @classmethod
    def _deriv_row(cls, tau: float, n: int, T: float) -> np.ndarray:
        """Row ``r`` with ``r @ c = d^n x/dt^n`` at normalised time ``tau``."""
        row = np.zeros(cls.DEG + 1)
        for k in range(n, cls.DEG + 1):
            row[k] = factorial(k) / factorial(k - n) * tau ** (k - n)
        return row / T**n

    @classmethod
    def _solve_axis(cls, v: np.ndarray, T: np.ndarray) -> np.ndarray:
        nseg, m = T.size, cls.DEG + 1
        N = nseg * m
        Q = np.zeros((N, N))
        rows, rhs = [], []

        def put(seg, row):
            full = np.zeros(N)
            full[seg * m : (seg + 1) * m] = row
            return full

        for i in range(nseg):
            Q[i * m : (i + 1) * m, i * m : (i + 1) * m] = cls._snap_cost(T[i])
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


@njit(**JIT)
def transfer_kernel(t, p, out):
    """``p = [a (3), b (3), t0, T, psi, R_0 (9)]`` (``TP_*``): ``x_d = a + (b - a) S((t - t0)/T)``."""
    S = smoothstep9((t - p[TP_T0]) / p[TP_T])
    for k in range(5):
        s = S[k] / p[TP_T] ** k
        for i in range(3):
            out[REF_X + 3 * k + i] = (p[TP_B + i] - p[TP_A + i]) * s
    for i in range(3):
        out[REF_X + i] += p[TP_A + i]
    fill_attitude(out, p[TP_PSI], 0.0, 0.0, vec3.m33_at(p, TP_R0))


class Transfer(Trajectory):
    """A smooth, C4 move from ``a`` to ``b`` (rest to rest) starting at ``t0``, at most ``speed`` [m/s].

    Holding is a transfer of zero length. :meth:`retarget` starts a new move from
    where the reference is at ``t`` (used by the onboard modes of the simulator
    and by the daemon's take-off)."""

    kind = "transfer"
    PEAK_SLOPE = 2.4609375  # max S'(x) of the C4 smoothstep, at x = 1/2
    # max |S''|, |S'''|, |S''''| of the smoothstep on [0, 1]: a move of d in T has peak
    # acceleration PEAK_D2 d / T^2, jerk PEAK_D3 d / T^3, snap PEAK_D4 d / T^4
    PEAK_D2, PEAK_D3, PEAK_D4 = 9.371976216962981, 78.75, 622.5327354977608
    # the limits every move keeps besides its speed: a short move at a given peak speed would
    # otherwise take so little time that its jerk and snap (f_d_dot, f_d_ddot, and so omega_p)
    # grow as 1/d^3: a 5 cm retarget asked for 200 rad/s of yaw rate
    ACC_MAX, JERK_MAX, SNAP_MAX = 1.0, 2.0, 5.0  # m/s^2, m/s^3, m/s^4

    def __init__(self, a=(0.0, 0.0, 0.0), b=None, t0: float = 0.0, speed: float = 1.0, yaw_deg: float = 0.0):
        self._p = np.zeros(TP_SIZE)
        self._p[TP_R0 : TP_R0 + 9] = np.eye(3).ravel()
        self._p[TP_PSI] = math.radians(yaw_deg)
        self.kernel = transfer_kernel
        self.args = (self._p,)
        self.retarget(t0, b if b is not None else a, speed, start=a)

    def retarget(self, t: float, b, speed: float = 1.0, start=None, yaw: float | None = None) -> None:
        """Move to ``b`` from the reference at ``t`` (or from ``start``), at peak speed ``speed`` and
        within :attr:`ACC_MAX`, :attr:`JERK_MAX` and :attr:`SNAP_MAX`."""
        a = np.asarray(start, dtype=float) if start is not None else self.sample(t).x_d
        b = np.asarray(b, dtype=float)
        d = float(np.linalg.norm(b - a))
        self._p[TP_A : TP_A + 3], self._p[TP_B : TP_B + 3] = a, b
        self._p[TP_T0] = t
        self._p[TP_T] = max(
            self.PEAK_SLOPE * d / max(speed, 1e-6),
            math.sqrt(self.PEAK_D2 * d / self.ACC_MAX),
            (self.PEAK_D3 * d / self.JERK_MAX) ** (1.0 / 3.0),
            (self.PEAK_D4 * d / self.SNAP_MAX) ** 0.25,
            1e-3,
        )
        if yaw is not None:
            self._p[TP_PSI] = yaw
        self.duration = t + self._p[TP_T]

    @property
    def target(self) -> np.ndarray:
        return self._p[TP_B : TP_B + 3].copy()


# --------------------------------------------------------------------------- by kind code
KIND_CODES = {hover_kernel: 0, circle_kernel: 1, lemniscate_kernel: 2, minsnap_packed_kernel: 3, transfer_kernel: 4}
"""The kind code of each kernel here, for :func:`reference_kernel`."""


def kind_code(traj: Trajectory) -> int:
    """The trajectory's code for :func:`reference_kernel`, or -1 for a kernel not defined here
    (a user's own trajectory: call ``traj.kernel(t, *traj.args, out)``)."""
    code = KIND_CODES.get(traj.kernel, -1)
    return code if code >= 0 and len(traj.args) == 1 else -1


@njit(**JIT)
def reference_kernel(code, t, p, out):
    """The sample at ``t`` of the trajectory of kind ``code`` (:data:`KIND_CODES`) and parameters ``p``."""
    if code == 0:
        hover_kernel(t, p, out)
    elif code == 1:
        circle_kernel(t, p, out)
    elif code == 2:
        lemniscate_kernel(t, p, out)
    elif code == 3:
        minsnap_packed_kernel(t, p, out)
    else:
        transfer_kernel(t, p, out)
