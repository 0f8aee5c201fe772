"""Vehicle files (``vehicles:``): mass, inertia, force cone, rotors, aerodynamics."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .limits import MAX_ROTORS, MIN_ROTORS
from .schema import Section, check_symmetric, frozen_array, read_yaml

__all__ = ["Rotors", "Aero", "Vehicle", "vehicle_from", "load_vehicle"]


@dataclass(frozen=True)
class Rotors:
    """Rotor geometry and aerodynamics (paper Section VI; values marked ours in the YAML)."""

    count: int  # -, 6 for the paper's hexacopter
    arm_length: float  # m
    tilt: tuple  # rad, alpha_i per rotor (signed, about the local x axis)
    k_f: float  # N/(rad/s)^2
    k_tau: float  # N m/(rad/s)^2
    omega_max: float  # rad/s
    time_constant: float  # s, first-order lag tau_p
    spin: tuple  # +1/-1 per rotor, the sign of -(-1)^i in the mixer
    phase: float = 0.0  # rad, azimuth of the first arm from body x (ours; 0: the paper's layout)


@dataclass(frozen=True)
class Aero:
    D_a: tuple = (0.0, 0.0, 0.0)  # N m s/rad, rotational damping diagonal
    c_d: float = 0.0  # kg/m, body drag (eq:drag)
    c_I: float = 0.0  # sqrt(kg) / s ... induced drag coefficient (eq:drag)


@dataclass(frozen=True)
class Vehicle:
    name: str
    mass: float  # kg
    J: np.ndarray  # kg m^2, (3,3)
    theta_M: float  # rad, half-angle of the force cone (0: coplanar)
    rotors: Rotors
    aero: Aero
    source: str = ""

    @property
    def coplanar(self) -> bool:
        return self.theta_M == 0.0

    @property
    def thrust_max(self) -> float:
        """Largest force along body z [N]: every rotor at ``omega_max``."""
        r = self.rotors
        return float(r.k_f * r.omega_max**2 * np.sum(np.cos(r.tilt)))


def vehicle_from(sec: Section) -> Vehicle:
    name = sec.string("name")
    mass = sec.number("mass", gt=0.0)
    J = sec.matrix3("inertia")
    check_symmetric(sec, "inertia", J)
    if np.linalg.eigvalsh(J).min() <= 0:
        raise sec.error("inertia", "must be positive definite")
    theta_M = math.radians(sec.number("theta_M_deg", ge=0.0, lt=90.0))
    rs = sec.section("rotors")
    count = rs.integer("count", ge=MIN_ROTORS, le=MAX_ROTORS)
    tilt_deg = rs.number("tilt_deg", 0.0, ge=0.0, lt=90.0)
    pattern = rs.raw("tilt_pattern", "alternating")
    if pattern == "alternating":
        signs = [(-1.0) ** i for i in range(count)]  # alpha_i = (-1)^(i+1) alpha, i = 1..n
    elif pattern == "same":
        signs = [1.0] * count
    elif isinstance(pattern, list) and len(pattern) == count and all(p in (-1, 1) for p in pattern):
        signs = [float(p) for p in pattern]
    else:
        raise rs.error("tilt_pattern", f"must be 'alternating', 'same' or a list of {count} signs (+1/-1)")
    spin = rs.raw("spin", None)
    if spin is None:
        spin_t = tuple(-((-1.0) ** i) for i in range(1, count + 1))  # -(-1)^i, i = 1..n
    elif isinstance(spin, list) and len(spin) == count and all(s in (-1, 1) for s in spin):
        spin_t = tuple(float(s) for s in spin)
    else:
        raise rs.error("spin", f"must be a list of {count} signs (+1/-1)")
    rotors = Rotors(
        count=count,
        arm_length=rs.number("arm_length", gt=0.0),
        tilt=tuple(math.radians(tilt_deg) * s for s in signs),
        k_f=rs.number("k_f", gt=0.0),
        k_tau=rs.number("k_tau", ge=0.0),
        omega_max=rs.number("omega_max", gt=0.0),
        time_constant=rs.number("time_constant", gt=0.0),
        spin=spin_t,
        phase=math.radians(rs.number("phase_deg", 0.0, ge=-360.0, le=360.0)),
    )
    rs.finish()
    aero = Aero()
    if sec.has("aero"):
        a = sec.section("aero")
        aero = Aero(
            D_a=a.vector("D_a", 3, (0.0, 0.0, 0.0)), c_d=a.number("c_d", 0.0, ge=0.0), c_I=a.number("c_I", 0.0, ge=0.0)
        )
        a.finish()
    else:
        sec.raw("aero", None)
    if theta_M > 0 and tilt_deg == 0:
        raise sec.error("theta_M_deg", "a force cone needs tilted rotors (rotors.tilt_deg > 0)")
    if theta_M > math.radians(tilt_deg) + 1e-12:
        raise sec.error("theta_M_deg", f"must be <= rotors.tilt_deg = {tilt_deg} (theta_M = sigma alpha, sigma <= 1)")
    v = Vehicle(
        name=name, mass=mass, J=frozen_array(J), theta_M=theta_M, rotors=rotors, aero=aero, source=str(sec.file)
    )
    sec.finish()
    return v


def load_vehicle(path) -> Vehicle:
    return vehicle_from(Section(read_yaml(path), path))
