"""PX4's view of the rotors: the effectiveness matrix in newtons and the per-axis thrust scale.

PX4's control allocator maps a normalised body thrust and torque to relative
rotor thrusts with the pseudo-inverse of an effectiveness matrix built from the
``CA_ROTORn_*`` parameters (positions, axes, ``CT``, ``KM``, all in body FRD).
The daemon turns the law's force in newtons into PX4's normalised
``thrust_body`` with the same numbers, and the simulator turns them back, so the
two agree by construction (``docs/mavlink.md``, "Thrust in newtons").
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..link.frames import frd_from_flu
from .mixer import RotorGeometry

__all__ = ["RotorParams", "ca_rotor_params", "effectiveness_frd", "px4_thrust_scale"]


class RotorParams(NamedTuple):
    """One rotor as PX4's ``CA_ROTORn_*`` parameters describe it (body FRD)."""

    PX: float  # m, position
    PY: float
    PZ: float
    AX: float  # -, unit thrust axis
    AY: float
    AZ: float
    CT: float  # N, thrust at full command (k_f omega_max^2)
    KM: float  # m, moment coefficient: moment = -CT KM axis (PX4's sign)


def ca_rotor_params(geo: RotorGeometry) -> list[RotorParams]:
    """``CA_ROTORn_*`` of every rotor: FRD positions and axes, ``CT`` and ``KM = -s_i k_tau/k_f``."""
    out = []
    for i in range(geo.n):
        p, u = frd_from_flu(geo.p[i]), frd_from_flu(geo.u[i])
        out.append(
            RotorParams(
                float(p[0]),
                float(p[1]),
                float(p[2]),
                float(u[0]),
                float(u[1]),
                float(u[2]),
                float(geo.k_f * geo.omega_max**2),
                float(-geo.spin[i] * geo.k_tau / geo.k_f),
            )
        )
    return out


def effectiveness_frd(geo: RotorGeometry) -> np.ndarray:
    """PX4's effectiveness ``E`` (6, n) from :func:`ca_rotor_params`, body FRD.

    Rows: torque x, y, z [N m], then thrust x, y, z [N], per unit of relative
    rotor thrust (``ActuatorEffectivenessRotors::computeEffectivenessMatrix``):
    ``thrust = CT a``, ``moment = CT (p x a) - CT KM a``.
    """
    rows = ca_rotor_params(geo)
    E = np.zeros((6, len(rows)))
    for i, r in enumerate(rows):
        p, a = np.array([r.PX, r.PY, r.PZ]), np.array([r.AX, r.AY, r.AZ])
        E[3:, i] = r.CT * a
        E[:3, i] = r.CT * np.cross(p, a) - r.CT * r.KM * a
    return E


def px4_thrust_scale(geo: RotorGeometry) -> np.ndarray:
    """Newtons per unit of PX4's normalised body thrust, per FRD axis ``(x, y, z)``.

    PX4's allocator (``ControlAllocationPseudoInverse::updateControlAllocationMatrixScale``,
    v1.14; ``docs/mavlink.md``) divides each thrust column of the
    pseudo-inverse of the effectiveness ``E`` by the mean absolute entry over the
    rotors with a non-zero entry, separately for z, y and x; an axis with no
    effectiveness reuses the z scale. With ``E`` in newtons (``CA_ROTORn_CT`` =
    ``k_f omega_max^2``, actuator ``u_i`` = relative thrust), a normalised thrust
    ``c`` on axis ``a`` is the force ``N_a c`` with ``N_a = 1 / scale_a``: for six
    coplanar rotors ``N_z`` is six times one rotor's maximum, as PX4 says (z = -1 is
    every motor at 100 %). Newer PX4 ``main`` uses one scale for the three axes (the
    mean norm of the rotors' thrust rows); the axes then differ from these.
    """
    mix = np.linalg.pinv(effectiveness_frd(geo))
    scale = np.zeros(3)
    for a in (2, 1, 0):
        col = np.abs(mix[:, 3 + a])
        nz = col > 1e-3 * max(col.max(), 1e-300) if col.max() > 1e-12 else np.zeros(geo.n, bool)
        scale[a] = col[nz].mean() if nz.any() else scale[2]
    return 1.0 / scale
