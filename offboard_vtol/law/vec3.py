"""3-vectors and 3x3 matrices as tuples of floats: the allocation-free algebra of the hot path.

A vector is ``(a0, a1, a2)``; a matrix is the tuple of its rows, ``M[i][j]``. Compiled,
these live in registers: no heap allocation and no reference counting, which for 3-sized
arrays costs more than the arithmetic. The law's kernels (:mod:`.controller`) run on these;
the array functions of :mod:`.geometry` and of each equation's module are thin wrappers that
convert at the edge, so each equation has one implementation.

Every function here evaluates each sum in the same order as its array counterpart in
:mod:`.geometry` (``A[i][0] B[0][j] + A[i][1] B[1][j] + A[i][2] B[2][j]``), so both give
the same bits.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import JIT

__all__ = [
    "t3",
    "m33",
    "m33_at",
    "arr3",
    "arr33",
    "put3",
    "put33",
    "add",
    "sub",
    "scale",
    "div",
    "neg",
    "dot",
    "cross",
    "norm",
    "mv",
    "mtv",
    "mm",
    "mmt",
    "mtm",
    "col",
    "vee",
    "hat",
    "expm",
    "project",
    "finite3",
    "finite33",
]


@njit(**JIT)
def t3(a):
    """The first three entries of an array (or tuple) as a tuple."""
    return (a[0], a[1], a[2])


@njit(**JIT)
def m33(A):
    """A 3x3 array as the tuple of its rows."""
    return ((A[0, 0], A[0, 1], A[0, 2]), (A[1, 0], A[1, 1], A[1, 2]), (A[2, 0], A[2, 1], A[2, 2]))


@njit(**JIT)
def m33_at(buf, o):
    """The row-major 3x3 matrix stored at ``buf[o : o + 9]``."""
    return (
        (buf[o], buf[o + 1], buf[o + 2]),
        (buf[o + 3], buf[o + 4], buf[o + 5]),
        (buf[o + 6], buf[o + 7], buf[o + 8]),
    )


@njit(**JIT)
def arr3(a):
    out = np.empty(3)
    out[0], out[1], out[2] = a[0], a[1], a[2]
    return out


@njit(**JIT)
def arr33(M):
    out = np.empty((3, 3))
    for i in range(3):
        r = M[i]
        out[i, 0], out[i, 1], out[i, 2] = r[0], r[1], r[2]
    return out


@njit(**JIT)
def put3(out, o, a):
    """``out[o : o + 3] = a``."""
    out[o], out[o + 1], out[o + 2] = a[0], a[1], a[2]


@njit(**JIT)
def put33(out, o, M):
    """``out[o : o + 9] = M`` row-major."""
    for i in range(3):
        r = M[i]
        out[o + 3 * i], out[o + 3 * i + 1], out[o + 3 * i + 2] = r[0], r[1], r[2]


@njit(**JIT)
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**JIT)
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**JIT)
def scale(k, a):
    """``k a`` (as numpy's ``k * a``)."""
    return (k * a[0], k * a[1], k * a[2])


@njit(**JIT)
def div(a, k):
    """``a / k`` (as numpy's ``a / k``, not ``a * (1/k)``)."""
    return (a[0] / k, a[1] / k, a[2] / k)


@njit(**JIT)
def neg(a):
    return (-a[0], -a[1], -a[2])


@njit(**JIT)
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**JIT)
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**JIT)
def norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@njit(**JIT)
def mv(A, v):
    """``A v``."""
    return (
        A[0][0] * v[0] + A[0][1] * v[1] + A[0][2] * v[2],
        A[1][0] * v[0] + A[1][1] * v[1] + A[1][2] * v[2],
        A[2][0] * v[0] + A[2][1] * v[1] + A[2][2] * v[2],
    )


@njit(**JIT)
def mtv(A, v):
    """``A^T v``."""
    return (
        A[0][0] * v[0] + A[1][0] * v[1] + A[2][0] * v[2],
        A[0][1] * v[0] + A[1][1] * v[1] + A[2][1] * v[2],
        A[0][2] * v[0] + A[1][2] * v[1] + A[2][2] * v[2],
    )


@njit(**JIT)
def mm(A, B):
    """``A B``."""

    def e(i, j):
        return A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j]

    return ((e(0, 0), e(0, 1), e(0, 2)), (e(1, 0), e(1, 1), e(1, 2)), (e(2, 0), e(2, 1), e(2, 2)))


@njit(**JIT)
def mmt(A, B):
    """``A B^T``."""

    def e(i, j):
        return A[i][0] * B[j][0] + A[i][1] * B[j][1] + A[i][2] * B[j][2]

    return ((e(0, 0), e(0, 1), e(0, 2)), (e(1, 0), e(1, 1), e(1, 2)), (e(2, 0), e(2, 1), e(2, 2)))


@njit(**JIT)
def mtm(A, B):
    """``A^T B``."""

    def e(i, j):
        return A[0][i] * B[0][j] + A[1][i] * B[1][j] + A[2][i] * B[2][j]

    return ((e(0, 0), e(0, 1), e(0, 2)), (e(1, 0), e(1, 1), e(1, 2)), (e(2, 0), e(2, 1), e(2, 2)))


@njit(**JIT)
def col(A, j):
    """Column ``j`` of ``A``."""
    return (A[0][j], A[1][j], A[2][j])


@njit(**JIT)
def vee(S):
    """The vee map (reads the skew part), as :func:`.geometry.vee`."""
    return (0.5 * (S[2][1] - S[1][2]), 0.5 * (S[0][2] - S[2][0]), 0.5 * (S[1][0] - S[0][1]))


@njit(**JIT)
def hat(w):
    """``hat(w) y == w x y``."""
    return ((0.0, -w[2], w[1]), (w[2], 0.0, -w[0]), (-w[1], w[0], 0.0))


@njit(**JIT)
def expm(w):
    """``expm(hat(w))`` by Rodrigues' formula, as :func:`.geometry.expm_so3`."""
    th2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    th = math.sqrt(th2)
    if th < 1e-6:
        a = 1.0 - th2 / 6.0
        b = 0.5 - th2 / 24.0
    else:
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / th2
    W = hat(w)
    W2 = mm(W, W)

    def e(i, j):
        v = a * W[i][j] + b * W2[i][j]
        return v + 1.0 if i == j else v

    return ((e(0, 0), e(0, 1), e(0, 2)), (e(1, 0), e(1, 1), e(1, 2)), (e(2, 0), e(2, 1), e(2, 2)))


@njit(**JIT)
def project(R):
    """The nearest rotation to an almost-orthogonal ``R``, as :func:`.geometry.project_to_so3`."""
    RtR = mtm(R, R)

    def e(i, j):
        s = 0.0
        for k in range(3):
            m = -RtR[k][j]
            if k == j:
                m += 3.0
            s += R[i][k] * m
        return 0.5 * s

    return ((e(0, 0), e(0, 1), e(0, 2)), (e(1, 0), e(1, 1), e(1, 2)), (e(2, 0), e(2, 1), e(2, 2)))


@njit(**JIT)
def finite3(a):
    return math.isfinite(a[0]) and math.isfinite(a[1]) and math.isfinite(a[2])


@njit(**JIT)
def finite33(A):
    return finite3(A[0]) and finite3(A[1]) and finite3(A[2])
