"""Geometry on R^3 and SO(3): hat, vee, skew, exp/log, quaternions.

Every function is compiled with numba (``njit``) and works on float64 numpy
arrays, so the same code serves the control law's hot path and plain Python
callers. Small 3-vectors and 3x3 matrices are handled with explicit loops
instead of BLAS: for these sizes a call to BLAS costs more than the arithmetic.

Conventions
-----------
* ``R`` maps body vectors to world vectors (``R_world_body``).
* Quaternions are Hamilton, **scalar first**, ``q_wxyz = (w, x, y, z)``; the
  names of the functions say so. (scipy's ``Rotation.as_quat`` is xyzw.)
* ``hat(w) @ y == cross(w, y)``; ``vee`` is its inverse; ``skew(A) = (A - A^T)/2``
  (paper, Notation).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "cross",
    "dot",
    "norm",
    "mv",
    "mtv",
    "mm",
    "mtm",
    "mmt",
    "hat",
    "vee",
    "skew_vee",
    "normalize",
    "expm_so3",
    "logm_so3",
    "rot_x",
    "rot_y",
    "rot_z",
    "quat_wxyz_to_matrix",
    "matrix_to_quat_wxyz",
    "angle_between",
    "rotation_angle",
    "psi_distance",
    "project_to_so3",
]

from . import vec3
from .jit import JIT


@njit(**JIT)
def cross(a, b):
    """Cross product ``a x b`` of two 3-vectors."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(**JIT)
def dot(a, b):
    """Inner product of two 3-vectors."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**JIT)
def norm(a):
    """Euclidean norm of a 3-vector."""
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit(**JIT)
def mv(A, v):
    """``A @ v`` for a 3x3 matrix and a 3-vector."""
    out = np.empty(3)
    for i in range(3):
        out[i] = A[i, 0] * v[0] + A[i, 1] * v[1] + A[i, 2] * v[2]
    return out


@njit(**JIT)
def mtv(A, v):
    """``A.T @ v`` for a 3x3 matrix and a 3-vector."""
    out = np.empty(3)
    for i in range(3):
        out[i] = A[0, i] * v[0] + A[1, i] * v[1] + A[2, i] * v[2]
    return out


@njit(**JIT)
def mm(A, B):
    """``A @ B`` for 3x3 matrices."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return out


@njit(**JIT)
def mtm(A, B):
    """``A.T @ B`` for 3x3 matrices."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = A[0, i] * B[0, j] + A[1, i] * B[1, j] + A[2, i] * B[2, j]
    return out


@njit(**JIT)
def mmt(A, B):
    """``A @ B.T`` for 3x3 matrices."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[j, 0] + A[i, 1] * B[j, 1] + A[i, 2] * B[j, 2]
    return out


@njit(**JIT)
def hat(w):
    """The hat map R^3 -> so(3): ``hat(w) @ y == w x y`` (paper, Notation)."""
    out = np.zeros((3, 3))
    out[0, 1] = -w[2]
    out[0, 2] = w[1]
    out[1, 0] = w[2]
    out[1, 2] = -w[0]
    out[2, 0] = -w[1]
    out[2, 1] = w[0]
    return out


@njit(**JIT)
def vee(S):
    """The vee map so(3) -> R^3, inverse of :func:`hat` (reads the skew part)."""
    out = np.empty(3)
    out[0] = 0.5 * (S[2, 1] - S[1, 2])
    out[1] = 0.5 * (S[0, 2] - S[2, 0])
    out[2] = 0.5 * (S[1, 0] - S[0, 1])
    return out


@njit(**JIT)
def skew_vee(A):
    """``skew(A)^vee`` with ``skew(A) = (A - A^T)/2`` (paper, Notation)."""
    return vee(A)  # vee already takes the antisymmetric part


@njit(**JIT)
def normalize(a):
    """``a / |a|``."""
    n = norm(a)
    out = np.empty(3)
    out[0] = a[0] / n
    out[1] = a[1] / n
    out[2] = a[2] / n
    return out


@njit(**JIT)
def expm_so3(w):
    """Exponential map so(3) -> SO(3), ``expm(hat(w))`` (Rodrigues' formula; :func:`.vec3.expm`)."""
    return vec3.arr33(vec3.expm(vec3.t3(w)))


@njit(**JIT)
def logm_so3(R):
    """Logarithm SO(3) -> R^3: the rotation vector ``w`` with ``expm_so3(w) == R``.

    Returns the principal value, ``|w| <= pi``. Near ``pi`` the axis is read
    from the symmetric part of ``R`` (robust to round-off).
    """
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    th = math.atan2(norm(vee(R)), c)  # accurate at 0 and near pi, unlike acos(c)
    out = np.empty(3)
    if th < 1e-6:
        v = vee(R)  # R - R^T ~ 2 hat(w)
        s = 1.0 + th * th / 6.0
        out[0] = v[0] * s
        out[1] = v[1] * s
        out[2] = v[2] * s
        return out
    if th < math.pi - 1e-4:
        v = vee(R)
        k = th / math.sin(th)
        out[0] = v[0] * k
        out[1] = v[1] * k
        out[2] = v[2] * k
        return out
    # th ~ pi: R = I + 2 hat(u)^2 ... use R + I = 2 u u^T (+ O(pi - th))
    i = 0
    if R[1, 1] > R[i, i]:
        i = 1
    if R[2, 2] > R[i, i]:
        i = 2
    u = np.empty(3)
    for k in range(3):
        u[k] = 0.5 * (R[k, i] + R[i, k])
    u[i] = R[i, i] + 1.0
    u = normalize(u)
    # fix the sign from the (small) antisymmetric part
    v = vee(R)
    if dot(u, v) < 0.0:
        u[0] = -u[0]
        u[1] = -u[1]
        u[2] = -u[2]
    out[0] = u[0] * th
    out[1] = u[1] * th
    out[2] = u[2] * th
    return out


@njit(**JIT)
def rot_x(a):
    """``R_e1(a)``: rotation by ``a`` [rad] about x."""
    c, s = math.cos(a), math.sin(a)
    out = np.zeros((3, 3))
    out[0, 0] = 1.0
    out[1, 1] = c
    out[1, 2] = -s
    out[2, 1] = s
    out[2, 2] = c
    return out


@njit(**JIT)
def rot_y(a):
    """``R_e2(a)``: rotation by ``a`` [rad] about y."""
    c, s = math.cos(a), math.sin(a)
    out = np.zeros((3, 3))
    out[1, 1] = 1.0
    out[0, 0] = c
    out[0, 2] = s
    out[2, 0] = -s
    out[2, 2] = c
    return out


@njit(**JIT)
def rot_z(a):
    """``R_e3(a)``: rotation by ``a`` [rad] about z."""
    c, s = math.cos(a), math.sin(a)
    out = np.zeros((3, 3))
    out[2, 2] = 1.0
    out[0, 0] = c
    out[0, 1] = -s
    out[1, 0] = s
    out[1, 1] = c
    return out


@njit(**JIT)
def quat_wxyz_to_matrix(q_wxyz):
    """Rotation matrix of a Hamilton quaternion ``(w, x, y, z)``.

    The quaternion is normalised first; ``q`` and ``-q`` give the same matrix.
    ``q_world_body`` gives ``R_world_body``.
    """
    w, x, y, z = q_wxyz[0], q_wxyz[1], q_wxyz[2], q_wxyz[3]
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w /= n
    x /= n
    y /= n
    z /= n
    out = np.empty((3, 3))
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - w * z)
    out[0, 2] = 2.0 * (x * z + w * y)
    out[1, 0] = 2.0 * (x * y + w * z)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - w * x)
    out[2, 0] = 2.0 * (x * z - w * y)
    out[2, 1] = 2.0 * (y * z + w * x)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return out


@njit(**JIT)
def matrix_to_quat_wxyz(R):
    """Hamilton quaternion ``(w, x, y, z)`` of a rotation matrix, with ``w >= 0``.

    Shepperd's method: the largest of the four squared components is taken
    first, so the result is accurate for every rotation, including 180 deg.
    """
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    q = np.empty(4)
    if tr >= R[0, 0] and tr >= R[1, 1] and tr >= R[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + tr, 0.0))
        q[0] = 0.25 * s
        q[1] = (R[2, 1] - R[1, 2]) / s
        q[2] = (R[0, 2] - R[2, 0]) / s
        q[3] = (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + R[0, 0] - R[1, 1] - R[2, 2], 0.0))
        q[0] = (R[2, 1] - R[1, 2]) / s
        q[1] = 0.25 * s
        q[2] = (R[0, 1] + R[1, 0]) / s
        q[3] = (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] >= R[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + R[1, 1] - R[0, 0] - R[2, 2], 0.0))
        q[0] = (R[0, 2] - R[2, 0]) / s
        q[1] = (R[0, 1] + R[1, 0]) / s
        q[2] = 0.25 * s
        q[3] = (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 + R[2, 2] - R[0, 0] - R[1, 1], 0.0))
        q[0] = (R[1, 0] - R[0, 1]) / s
        q[1] = (R[0, 2] + R[2, 0]) / s
        q[2] = (R[1, 2] + R[2, 1]) / s
        q[3] = 0.25 * s
    if q[0] < 0.0:
        for i in range(4):
            q[i] = -q[i]
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= n
    return q


@njit(**JIT)
def angle_between(a, b):
    """Angle [rad] between two non-zero 3-vectors, accurate at 0 and pi."""
    return math.atan2(norm(cross(a, b)), dot(a, b))


@njit(**JIT)
def rotation_angle(R):
    """Rotation angle [rad] of ``R`` in [0, pi]."""
    v = vee(R)
    s = norm(v)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    return math.atan2(s, c)


@njit(**JIT)
def psi_distance(R):
    """Normalised distance ``Psi(R) = sqrt(tr(I - R)/4) = sin(theta/2)`` in [0, 1] (paper, Notation).

    Computed from the rotation angle, which keeps it accurate for tiny angles.
    """
    return math.sin(0.5 * rotation_angle(R))


@njit(**JIT)
def project_to_so3(R):
    """Nearest rotation to an almost-orthogonal ``R`` (one Newton step of the polar factor).

    ``R <- (R + R^-T)/2`` computed as ``R (3I - R^T R)/2``, accurate to second
    order in the orthogonality error; used to keep integrated attitudes on SO(3).
    """
    return vec3.arr33(vec3.project(vec3.m33(R)))
