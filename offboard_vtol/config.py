"""YAML configuration: vehicles, controller gains, scenarios.

Each file is loaded once into frozen dataclasses and validated there:
unknown keys, wrong shapes and out-of-range values are a :class:`ConfigError`
whose message names the file, the key and the value. Units are SI; keys with a
non-SI unit carry it as a suffix (``tilt_deg``).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = ["ConfigError", "Gains", "Rotors", "Aero", "Vehicle", "TrajectorySpec", "FlySettings",
           "Scenario", "load_gains", "load_vehicle", "load_scenario", "build_trajectory"]


class ConfigError(ValueError):
    """A configuration error: ``file: key = value: reason``."""

    def __init__(self, file, key: str, value: Any, reason: str):
        self.file, self.key, self.value, self.reason = str(file), key, value, reason
        super().__init__(f"{file}: {key} = {value!r}: {reason}")


# ----------------------------------------------------------------------------- helpers
class _Section:
    """A mapping being read: tracks the keys used so that unknown keys are errors."""

    def __init__(self, data: Any, file, prefix: str = ""):
        self.file, self.prefix = file, prefix
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(file, prefix.rstrip(".") or "<root>", data, "expected a mapping")
        self.data = data
        self.used: set[str] = set()

    def key(self, k: str) -> str:
        return f"{self.prefix}{k}"

    def error(self, k: str, reason: str) -> ConfigError:
        return ConfigError(self.file, self.key(k), self.data.get(k), reason)

    def has(self, k: str) -> bool:
        return k in self.data

    def raw(self, k: str, default: Any = ...) -> Any:
        self.used.add(k)
        if k not in self.data:
            if default is ...:
                raise ConfigError(self.file, self.key(k), None, "required key is missing")
            return default
        return self.data[k]

    def number(self, k: str, default: Any = ..., *, gt=None, ge=None, lt=None, le=None) -> float:
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise self.error(k, "expected a finite number")
        v = float(v)
        for bound, ok, word in ((gt, lambda a, b: a > b, ">"), (ge, lambda a, b: a >= b, ">="),
                                (lt, lambda a, b: a < b, "<"), (le, lambda a, b: a <= b, "<=")):
            if bound is not None and not ok(v, bound):
                raise self.error(k, f"must be {word} {bound}")
        return v

    def integer(self, k: str, default: Any = ..., *, ge=None) -> int:
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(k, "expected an integer")
        if ge is not None and v < ge:
            raise self.error(k, f"must be >= {ge}")
        return v

    def string(self, k: str, default: Any = ..., *, choices=None) -> str:
        v = self.raw(k, default)
        if not isinstance(v, str):
            raise self.error(k, "expected a string")
        if choices is not None and v not in choices:
            raise self.error(k, f"must be one of {', '.join(choices)}")
        return v

    def vector(self, k: str, n: int, default: Any = ...) -> tuple[float, ...]:
        v = self.raw(k, default)
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise self.error(k, f"expected a list of {n} numbers") from None
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise self.error(k, f"expected a list of {n} finite numbers")
        return tuple(float(x) for x in a)

    def matrix3(self, k: str, default: Any = ...) -> np.ndarray:
        """A 3x3 matrix given as a 3-list (its diagonal) or a nested 3x3 list."""
        v = self.raw(k, default)
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise self.error(k, "expected a 3-list (diagonal) or a 3x3 nested list") from None
        if a.shape == (3,):
            a = np.diag(a)
        if a.shape != (3, 3) or not np.all(np.isfinite(a)):
            raise self.error(k, "expected a 3-list (diagonal) or a 3x3 nested list of finite numbers")
        return a

    def section(self, k: str, default: Any = ...) -> "_Section":
        return _Section(self.raw(k, default), self.file, f"{self.key(k)}.")

    def finish(self) -> None:
        unknown = [k for k in self.data if k not in self.used]
        if unknown:
            k = unknown[0]
            raise ConfigError(self.file, self.key(k), self.data[k], "unknown key")


def _read_yaml(path) -> Any:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ConfigError(path, "<file>", str(path), f"cannot read: {e.strerror or e}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(path, "<file>", str(path), f"not valid YAML: {e}") from None


def _frozen_array(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _check_symmetric(sec: _Section, k: str, A: np.ndarray) -> None:
    if not np.allclose(A, A.T, atol=1e-12):
        raise sec.error(k, "must be symmetric")


# ----------------------------------------------------------------------------- gains
@dataclass(frozen=True)
class Gains:
    """The control law's gains (paper Section VI for the values of ``paper.yaml``)."""

    K_R: np.ndarray        # N m, (3,3) symmetric, tr(K_R) I - K_R > 0 (eq:KR)
    K_omega: np.ndarray    # N m s/rad, (3,3) symmetric positive definite
    ell: float             # -, scaling parameter, > 2 (prop:scaling_funct)
    k_d: float             # 1/s, planner attitude gain (eq:omega_r_des)
    lambda_1: float        # m/s, inner saturation level (eq:betadef)
    lambda_2: float        # N, outer saturation level
    k_1: float             # 1/s
    k_2: float             # N s/m
    eps: float             # -, projection band parameter in (0, 1)
    eta: float = 0.01      # rad/s, half-width of the smooth ramp h in Proj_G (ours)
    planner: str = "auto"  # static | dynamic | auto (dynamic iff theta_M > 0)
    f_min: float = 0.1     # N, |f_d| below this makes the output invalid (ours)
    source: str = ""


def _gains_from(sec: _Section) -> Gains:
    K_R = sec.matrix3("K_R")
    _check_symmetric(sec, "K_R", K_R)
    if np.linalg.eigvalsh(np.trace(K_R) * np.eye(3) - K_R).min() <= 0:
        raise sec.error("K_R", "tr(K_R) I - K_R must be positive definite (eq:KR)")
    K_omega = sec.matrix3("K_omega")
    _check_symmetric(sec, "K_omega", K_omega)
    if np.linalg.eigvalsh(K_omega).min() <= 0:
        raise sec.error("K_omega", "must be positive definite")
    g = Gains(
        K_R=_frozen_array(K_R), K_omega=_frozen_array(K_omega),
        ell=sec.number("ell", gt=2.0),
        k_d=sec.number("k_d", gt=0.0),
        lambda_1=sec.number("lambda_1", gt=0.0),
        lambda_2=sec.number("lambda_2", gt=0.0),
        k_1=sec.number("k_1", gt=0.0),
        k_2=sec.number("k_2", gt=0.0),
        eps=sec.number("eps", gt=0.0, lt=1.0),
        eta=sec.number("eta", 0.01, gt=0.0),
        planner=sec.string("planner", "auto", choices=("auto", "static", "dynamic")),
        f_min=sec.number("f_min", 0.1, gt=0.0),
        source=str(sec.file),
    )
    sec.finish()
    return g


def load_gains(path) -> Gains:
    return _gains_from(_Section(_read_yaml(path), path))


# ----------------------------------------------------------------------------- vehicle
@dataclass(frozen=True)
class Rotors:
    """Rotor geometry and aerodynamics (paper Section VI; values marked ours in the YAML)."""

    count: int                 # -, 6 for the paper's hexacopter
    arm_length: float          # m
    tilt: tuple                # rad, alpha_i per rotor (signed, about the local x axis)
    k_f: float                 # N/(rad/s)^2
    k_tau: float               # N m/(rad/s)^2
    omega_max: float           # rad/s
    time_constant: float       # s, first-order lag tau_p
    spin: tuple                # +1/-1 per rotor, the sign of -(-1)^i in the mixer


@dataclass(frozen=True)
class Aero:
    D_a: tuple = (0.0, 0.0, 0.0)   # N m s/rad, rotational damping diagonal
    c_d: float = 0.0               # kg/m, body drag (eq:drag)
    c_I: float = 0.0               # sqrt(kg) / s ... induced drag coefficient (eq:drag)


@dataclass(frozen=True)
class Vehicle:
    name: str
    mass: float                # kg
    J: np.ndarray              # kg m^2, (3,3)
    theta_M: float             # rad, half-angle of the force cone (0: coplanar)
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
        return float(r.k_f * r.omega_max ** 2 * np.sum(np.cos(r.tilt)))


def _vehicle_from(sec: _Section) -> Vehicle:
    name = sec.string("name")
    mass = sec.number("mass", gt=0.0)
    J = sec.matrix3("inertia")
    _check_symmetric(sec, "inertia", J)
    if np.linalg.eigvalsh(J).min() <= 0:
        raise sec.error("inertia", "must be positive definite")
    theta_M = math.radians(sec.number("theta_M_deg", ge=0.0, lt=90.0))
    rs = sec.section("rotors")
    count = rs.integer("count", ge=4)
    tilt_deg = rs.number("tilt_deg", 0.0, ge=0.0, lt=90.0)
    pattern = rs.raw("tilt_pattern", "alternating")
    if pattern == "alternating":
        signs = [(-1.0) ** i for i in range(count)]          # alpha_i = (-1)^(i+1) alpha, i = 1..n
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
    )
    rs.finish()
    aero = Aero()
    if sec.has("aero"):
        a = sec.section("aero")
        aero = Aero(D_a=a.vector("D_a", 3, (0.0, 0.0, 0.0)), c_d=a.number("c_d", 0.0, ge=0.0),
                    c_I=a.number("c_I", 0.0, ge=0.0))
        a.finish()
    else:
        sec.raw("aero", None)
    if theta_M > 0 and tilt_deg == 0:
        raise sec.error("theta_M_deg", "a force cone needs tilted rotors (rotors.tilt_deg > 0)")
    if theta_M > math.radians(tilt_deg) + 1e-12:
        raise sec.error("theta_M_deg", f"must be <= rotors.tilt_deg = {tilt_deg} (theta_M = sigma alpha, sigma <= 1)")
    v = Vehicle(name=name, mass=mass, J=_frozen_array(J), theta_M=theta_M, rotors=rotors,
                aero=aero, source=str(sec.file))
    sec.finish()
    return v


def load_vehicle(path) -> Vehicle:
    return _vehicle_from(_Section(_read_yaml(path), path))


# ----------------------------------------------------------------------------- trajectory
@dataclass(frozen=True)
class TrajectorySpec:
    """The trajectory section of a scenario, kept as validated keyword arguments."""

    kind: str
    params: dict = field(default_factory=dict)


_TRAJ_KEYS = {
    "hover": {"position": ("vector", 3), "yaw_deg": ("number",), "roll_deg": ("number",),
              "pitch_deg": ("number",)},
    "circle": {"center": ("vector", 3), "radius": ("positive",), "omega_1": ("number",),
               "omega_2": ("number",), "t_s": ("number",), "T_r": ("positive",),
               "phase": ("phase",), "yaw_deg": ("number",), "roll_deg": ("number",),
               "pitch_deg": ("number",)},
    "lemniscate": {"center": ("vector", 3), "size": ("positive",), "omega_1": ("number",),
                   "omega_2": ("number",), "t_s": ("number",), "T_r": ("positive",),
                   "phase": ("phase",), "yaw_deg": ("number",), "roll_deg": ("number",),
                   "pitch_deg": ("number",)},
    "minsnap": {"waypoints": ("raw",), "durations": ("raw",), "t0": ("number",),
                "roll_deg": ("number",), "pitch_deg": ("number",)},
}


def _trajectory_from(sec: _Section) -> TrajectorySpec:
    kind = sec.string("type", choices=tuple(_TRAJ_KEYS))
    params: dict = {}
    for k, spec in _TRAJ_KEYS[kind].items():
        if not sec.has(k):
            continue
        if spec[0] == "vector":
            params[k] = sec.vector(k, spec[1])
        elif spec[0] == "number":
            params[k] = sec.number(k)
        elif spec[0] == "positive":
            params[k] = sec.number(k, gt=0.0)
        elif spec[0] == "phase":
            params[k] = sec.string(k, choices=("product", "integral"))
        else:
            params[k] = sec.raw(k)
    sec.finish()
    spec = TrajectorySpec(kind, params)
    try:
        build_trajectory(spec)
    except ValueError as e:
        raise ConfigError(sec.file, sec.prefix.rstrip("."), sec.data, str(e)) from None
    return spec


def build_trajectory(spec: TrajectorySpec, offset=(0.0, 0.0, 0.0)):
    """The trajectory object of a spec, translated by ``offset`` [m, world ENU]."""
    from . import trajectories as tr

    cls = {"hover": tr.Hover, "circle": tr.Circle, "lemniscate": tr.Lemniscate,
           "minsnap": tr.MinSnap}[spec.kind]
    params = dict(spec.params)
    off = np.asarray(offset, dtype=float)
    if np.any(off != 0.0):
        if spec.kind == "hover":
            params["position"] = tuple(np.asarray(params.get("position", (0.0, 0.0, 1.0))) + off)
        elif spec.kind in ("circle", "lemniscate"):
            default = (0.0, 0.0, 0.0) if spec.kind == "circle" else (0.0, 0.0, 1.0)
            params["center"] = tuple(np.asarray(params.get("center", default)) + off)
        else:
            W = np.array(params["waypoints"], dtype=float)
            W[:, :3] += off
            params["waypoints"] = W.tolist()
    return cls(**params)


@dataclass(frozen=True)
class FlySettings:
    """The ``fly:`` section of a scenario: how the daemon flies it on a real vehicle."""

    offset: tuple = (0.0, 0.0, 0.0)   # m, ENU from the autopilot's local origin (home); the trajectory is flown there
    takeoff_speed: float = 1.0        # m/s, peak speed of the take-off and approach to the start
    settle_s: float = 3.0             # s, hover at the start before the trajectory begins
    settle_tol_m: float = 0.15        # m, the start is reached within this distance
    hover_s: float = 3.0              # s, hover at the end before landing
    min_altitude: float = 0.5         # m, the trajectory must stay above this height
    phase_timeout_s: float = 60.0     # s of autopilot time for take-off, settle and landing, each


def _fly_from(sec: _Section) -> FlySettings:
    f = FlySettings(offset=sec.vector("offset", 3, (0.0, 0.0, 0.0)),
                    takeoff_speed=sec.number("takeoff_speed", 1.0, gt=0.0),
                    settle_s=sec.number("settle_s", 3.0, ge=0.0),
                    settle_tol_m=sec.number("settle_tol_m", 0.15, gt=0.0),
                    hover_s=sec.number("hover_s", 3.0, ge=0.0),
                    min_altitude=sec.number("min_altitude", 0.5, ge=0.0),
                    phase_timeout_s=sec.number("phase_timeout_s", 60.0, gt=0.0))
    sec.finish()
    return f


# ----------------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class Scenario:
    name: str
    vehicle: Vehicle
    gains: Gains
    trajectory: TrajectorySpec
    duration: float            # s
    g: float = 9.81            # m/s^2
    e_v_dot: str = "model"     # model | measured: the source of e_v_dot in f_d_dot (NOTES 2)
    description: str = ""
    source: str = ""
    sim: dict = field(default_factory=dict)   # simulator settings (sim_bridge reads them)
    fly: FlySettings = field(default_factory=lambda: FlySettings())   # the daemon's settings

    @property
    def planner(self) -> str:
        if self.gains.planner != "auto":
            return self.gains.planner
        return "dynamic" if self.vehicle.theta_M > 0 else "static"

    def build_trajectory(self, offset=(0.0, 0.0, 0.0)):
        return build_trajectory(self.trajectory, offset)


def _resolve(base: Path, p: str) -> Path:
    q = Path(os.path.expanduser(p))
    return Path(os.path.normpath(q if q.is_absolute() else (base.parent / q)))


def load_scenario(path, *, check_prop2: bool = True) -> Scenario:
    """Load and validate a scenario file (vehicle and controller files by relative path)."""
    path = Path(path)
    sec = _Section(_read_yaml(path), path)
    name = sec.string("name", path.stem)
    description = sec.string("description", "")
    vref = sec.raw("vehicle")
    if isinstance(vref, str):
        vehicle = load_vehicle(_resolve(path, vref))
    elif isinstance(vref, dict):
        vehicle = _vehicle_from(_Section(vref, path, "vehicle."))
    else:
        raise sec.error("vehicle", "expected a file path or a mapping")
    cref = sec.raw("controller")
    if isinstance(cref, str):
        gains = load_gains(_resolve(path, cref))
    elif isinstance(cref, dict):
        gains = _gains_from(_Section(cref, path, "controller."))
    else:
        raise sec.error("controller", "expected a file path or a mapping")
    traj = _trajectory_from(sec.section("trajectory"))
    duration = sec.number("duration", gt=0.0)
    g = sec.number("g", 9.81, gt=0.0)
    e_v_dot = sec.string("e_v_dot", "model", choices=("model", "measured"))
    sim = sec.raw("sim", {})
    if not isinstance(sim, dict):
        raise sec.error("sim", "expected a mapping")
    fly = _fly_from(sec.section("fly", {}))
    sec.finish()
    if gains.planner == "dynamic" and vehicle.theta_M == 0:
        raise ConfigError(gains.source, "planner", "dynamic",
                          f"the dynamic planner needs a force cone, but {vehicle.source} has theta_M_deg = 0")
    sc = Scenario(name=name, vehicle=vehicle, gains=gains, trajectory=traj, duration=duration,
                  g=g, e_v_dot=e_v_dot, description=description, source=str(path), sim=sim, fly=fly)
    if check_prop2:
        from .trackability import prop2_bound

        bound = prop2_bound(sc.build_trajectory(), vehicle.mass, duration, g)
        if gains.lambda_2 >= bound:
            raise ConfigError(gains.source, "lambda_2", gains.lambda_2,
                              f"must be below the Prop 2 bound inf_t m|g + v_d_dot_3| = {bound:.4f} N "
                              f"of the trajectory of {path} (prop:goodR_c)")
    return sc
