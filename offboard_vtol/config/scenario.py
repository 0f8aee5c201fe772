"""Scenario files: a vehicle, gains, a trajectory, a duration, and the simulator's and daemon's settings."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .gains import Gains, gains_from, load_gains
from .limits import MAX_DURATION_S
from .schema import ConfigError, Section, read_yaml
from .vehicle import Vehicle, load_vehicle, vehicle_from

__all__ = [
    "TrajectorySpec",
    "FlySettings",
    "Scenario",
    "trajectory_from",
    "build_trajectory",
    "fly_from",
    "load_scenario",
    "scenario_document",
    "integral_rate_condition",
]


@dataclass(frozen=True)
class TrajectorySpec:
    """The trajectory section of a scenario, kept as validated keyword arguments."""

    kind: str
    params: dict = field(default_factory=dict)


_ATTITUDE_KEYS = {"yaw_deg": ("number",), "roll_deg": ("number",), "pitch_deg": ("number",)}
_PHASE_KEYS = {
    "omega_1": ("number",),
    "omega_2": ("number",),
    "t_s": ("number",),
    "T_r": ("positive",),
    "phase": ("phase",),
}
_TRAJ_KEYS: dict[str, dict[str, tuple]] = {
    "hover": {"position": ("vector", 3), **_ATTITUDE_KEYS},
    "circle": {"center": ("vector", 3), "radius": ("positive",), **_PHASE_KEYS, **_ATTITUDE_KEYS},
    "lemniscate": {"center": ("vector", 3), "size": ("positive",), **_PHASE_KEYS, **_ATTITUDE_KEYS},
    "minsnap": {
        "waypoints": ("raw",),
        "durations": ("raw",),
        "t0": ("number",),
        "roll_deg": ("number",),
        "pitch_deg": ("number",),
    },
}
"""Trajectory type -> its keys and how each is read (``vector`` n, ``number``, ``positive``, ``phase``, ``raw``)."""


def trajectory_from(sec: Section) -> TrajectorySpec:
    kind = sec.string("type", choices=tuple(_TRAJ_KEYS))
    params: dict = {}
    for k, how in _TRAJ_KEYS[kind].items():
        if not sec.has(k):
            continue
        if how[0] == "vector":
            params[k] = sec.vector(k, how[1])
        elif how[0] == "number":
            params[k] = sec.number(k)
        elif how[0] == "positive":
            params[k] = sec.number(k, gt=0.0)
        elif how[0] == "phase":
            params[k] = sec.string(k, choices=("product", "integral"))
        else:
            params[k] = sec.raw(k)
            if isinstance(params[k], list) and len(params[k]) > 1000:
                raise sec.error(k, f"{len(params[k])} entries: at most 1000")
    sec.finish()
    spec = TrajectorySpec(kind, params)
    try:
        build_trajectory(spec)
    except ValueError as e:
        raise ConfigError(sec.file, sec.prefix.rstrip("."), sec.data, str(e)) from None
    return spec


def build_trajectory(spec: TrajectorySpec, offset=(0.0, 0.0, 0.0)):
    """The trajectory object of a spec, translated by ``offset`` [m, world ENU]."""
    from ..law import trajectories as tr

    cls = {"hover": tr.Hover, "circle": tr.Circle, "lemniscate": tr.Lemniscate, "minsnap": tr.MinSnap}[spec.kind]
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
class VerdictLimits:
    """``fly.verdict``: what a flight must meet to end ``completed`` rather than ``degraded``.

    The tracking error is judged from 5 s into the trajectory (as the summary's
    ``max_ex_after_5s_m``): against ``error_ratio`` times the expected maximum when one is known
    (``expected_max_error_m``, or ``offboard-vtol fly --expect SUMMARY.json`` from ``vtol-sim
    run``), else against ``max_error_m``. A ``None`` limit is not judged."""

    max_error_m: float | None = 1.0  # m, absolute bound on |e_x| after 5 s
    error_ratio: float = 2.0  # x the expected max |e_x| after 5 s, when one is known
    expected_max_error_m: float | None = None  # m, the prediction (vtol-sim run's max_ex_after_5s_m)
    min_processed: float | None = 0.9  # fraction of the state stream the law ran on
    max_setpoint_gap_s: float | None = 0.1  # s of autopilot time between two setpoints
    max_latency_p99_ms: float | None = 50.0  # ms of wall time, state sample in to setpoint out

    def describe(self) -> dict:
        return dataclasses.asdict(self)


def verdict_from(sec: Section) -> VerdictLimits:
    def opt(k: str, default: float | None, **bounds) -> float | None:
        """A limit that may be ``null`` (not judged)."""
        if sec.data.get(k, default) is None:
            sec.used.add(k)
            return None
        return sec.number(k, default, **bounds)

    v = VerdictLimits(
        max_error_m=opt("max_error_m", 1.0, gt=0.0),
        error_ratio=sec.number("error_ratio", 2.0, ge=1.0),
        expected_max_error_m=opt("expected_max_error_m", None, gt=0.0),
        min_processed=opt("min_processed", 0.9, ge=0.0, le=1.0),
        max_setpoint_gap_s=opt("max_setpoint_gap_s", 0.1, gt=0.0, le=MAX_DURATION_S),
        max_latency_p99_ms=opt("max_latency_p99_ms", 50.0, gt=0.0),
    )
    sec.finish()
    return v


@dataclass(frozen=True)
class FlySettings:
    """The ``fly:`` section of a scenario: how the daemon flies it on a real vehicle."""

    offset: tuple = (0.0, 0.0, 0.0)  # m, ENU from the autopilot's local origin (home); the trajectory is flown there
    takeoff_speed: float = 1.0  # m/s, peak speed of the take-off and approach to the start
    settle_s: float = 3.0  # s, hover at the start before the trajectory begins
    settle_tol_m: float = 0.15  # m, the start is reached within this distance
    hover_s: float = 3.0  # s, hover at the end before landing
    min_altitude: float = 0.5  # m, the trajectory must stay above this height
    phase_timeout_s: float = 60.0  # s of autopilot time for take-off, settle and landing, each
    verdict: VerdictLimits = VerdictLimits()


def fly_from(sec: Section) -> FlySettings:
    f = FlySettings(
        offset=sec.vector("offset", 3, (0.0, 0.0, 0.0)),
        takeoff_speed=sec.number("takeoff_speed", 1.0, gt=0.0),
        settle_s=sec.number("settle_s", 3.0, ge=0.0, le=MAX_DURATION_S),
        settle_tol_m=sec.number("settle_tol_m", 0.15, gt=0.0),
        hover_s=sec.number("hover_s", 3.0, ge=0.0, le=MAX_DURATION_S),
        min_altitude=sec.number("min_altitude", 0.5, ge=0.0),
        phase_timeout_s=sec.number("phase_timeout_s", 60.0, gt=0.0, le=MAX_DURATION_S),
        verdict=verdict_from(sec.section("verdict", {})),
    )
    sec.finish()
    return f


# ----------------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class Scenario:
    name: str
    vehicle: Vehicle
    gains: Gains
    trajectory: TrajectorySpec
    duration: float  # s
    g: float = 9.81  # m/s^2
    e_v_dot: str = "model"  # model | measured: the source of e_v_dot in f_d_dot (docs/law.md §2)
    description: str = ""
    source: str = ""
    sim: dict = field(default_factory=dict)  # simulator settings (sim_bridge reads them)
    paper_metrics: bool = False  # summaries add the paper's own metrics (theta_v at 21 s, ...): Simulations A, B
    fly: FlySettings = field(default_factory=lambda: FlySettings())  # the daemon's settings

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


def load_scenario(path, *, check_prop2: bool = True, doc: dict | None = None) -> Scenario:
    """Load and validate a scenario file (vehicle and controller files by relative path).

    ``doc``: the scenario's document already read (and perhaps changed, as a campaign does);
    errors still name ``path``.
    """
    path = Path(path)
    sec = Section(read_yaml(path) if doc is None else doc, path)
    name = sec.string("name", path.stem)
    description = sec.string("description", "")
    vref = sec.raw("vehicle")
    if isinstance(vref, str):
        vehicle = load_vehicle(_resolve(path, vref))
    elif isinstance(vref, dict):
        vehicle = vehicle_from(Section(vref, path, "vehicle."))
    else:
        raise sec.error("vehicle", "expected a file path or a mapping")
    cref = sec.raw("controller")
    if isinstance(cref, str):
        gains = load_gains(_resolve(path, cref))
    elif isinstance(cref, dict):
        gains = gains_from(Section(cref, path, "controller."))
    else:
        raise sec.error("controller", "expected a file path or a mapping")
    traj = trajectory_from(sec.section("trajectory"))
    duration = sec.number("duration", gt=0.0, le=MAX_DURATION_S)
    g = sec.number("g", 9.81, gt=0.0)
    e_v_dot = sec.string("e_v_dot", "model", choices=("model", "measured"))
    sim = sec.raw("sim", {})
    if not isinstance(sim, dict):
        raise sec.error("sim", "expected a mapping")
    fly = fly_from(sec.section("fly", {}))
    paper_metrics = sec.boolean("paper_metrics", False)
    sec.finish()
    if gains.planner == "dynamic" and vehicle.theta_M == 0:
        raise ConfigError(
            gains.source,
            "planner",
            "dynamic",
            f"the dynamic planner needs a force cone, but {vehicle.source} has theta_M_deg = 0",
        )
    sc = Scenario(
        name=name,
        vehicle=vehicle,
        gains=gains,
        trajectory=traj,
        duration=duration,
        g=g,
        e_v_dot=e_v_dot,
        description=description,
        source=str(path),
        sim=sim,
        fly=fly,
        paper_metrics=paper_metrics,
    )
    if check_prop2:
        from ..law.trackability import prop2_bound, prop2_bound_terms

        bound = prop2_bound(sc.build_trajectory(), vehicle.mass, duration, g)
        if gains.lambda_2 >= bound:
            raise ConfigError(
                gains.source,
                "lambda_2",
                gains.lambda_2,
                f"must be below the Prop 2 bound inf_t m|g + v_d_dot_3| = {bound:.4f} N "
                f"of the trajectory of {path} (prop:goodR_c)",
            )
        integral = gains.terms.integral
        if integral is not None:
            b_t = prop2_bound_terms(sc.build_trajectory(), vehicle, gains.terms, duration, g)
            if gains.lambda_2 + integral.bound[2] >= b_t:
                raise ConfigError(
                    gains.source,
                    "terms.integral.bound",
                    list(integral.bound),
                    f"lambda_2 + D_z = {gains.lambda_2 + integral.bound[2]:.4f} N must be below "
                    f"inf_t (m (g + v_d_dot_3) + f_ff_3) = {b_t:.4f} N of the trajectory of {path} "
                    "(Prop 2 with the integral at its bound, docs/law.md §9)",
                )
    integral = gains.terms.integral
    if integral is not None:
        ok, limit = integral_rate_condition(vehicle.mass, gains.k_1, gains.k_2, integral.rate)
        if not ok:
            raise ConfigError(
                gains.source,
                "terms.integral.rate",
                integral.rate,
                f"must be below k_2 k_1 / (m k_1 - k_2) = {limit:.4f} 1/s for m = {vehicle.mass:g} kg "
                "(the linearisation's Routh-Hurwitz condition, docs/law.md §9)",
            )
    return sc


def scenario_document(path) -> dict:
    """The scenario file's document with its vehicle and controller files read in place (mappings),
    so that every knob has one YAML path (``vehicle.mass``, ``controller.lambda_2``, ``sim.seed``)."""
    path = Path(path)
    doc = read_yaml(path)
    if not isinstance(doc, dict):
        raise ConfigError(path, "<root>", doc, "expected a mapping")
    for key in ("vehicle", "controller"):
        ref = doc.get(key)
        if isinstance(ref, str):
            inner = read_yaml(_resolve(path, ref))
            if not isinstance(inner, dict):
                raise ConfigError(_resolve(path, ref), "<root>", inner, "expected a mapping")
            doc[key] = inner
    return doc


def integral_rate_condition(mass: float, k_1: float, k_2: float, kappa: float) -> tuple[bool, float]:
    """Routh-Hurwitz of ``m s^3 + k_2 s^2 + k_2 (k_1 + kappa) s + kappa k_2 k_1`` (docs/law.md §9).

    Returns ``(ok, limit)``: any ``kappa > 0`` when ``m k_1 <= k_2`` (limit ``inf``), else
    ``kappa < k_2 k_1 / (m k_1 - k_2)``.
    """
    den = mass * k_1 - k_2
    if den <= 0.0:
        return True, float("inf")
    limit = k_2 * k_1 / den
    return kappa < limit, limit
