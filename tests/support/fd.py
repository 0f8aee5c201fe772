"""Finite-difference helpers for the derivative checks."""

import numpy as np


def central(f, t, h):
    """Central difference of ``f`` (array-valued) at ``t``, fourth order."""
    return (-f(t + 2 * h) + 8 * f(t + h) - 8 * f(t - h) + f(t - 2 * h)) / (12 * h)


def rel_err(a, b, floor=1e-9):
    """``|a - b| / max(|b|, floor)`` with the Euclidean norm."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), floor))
