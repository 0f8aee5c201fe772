"""Controller gains (``controller:`` files, e.g. ``configs/controllers/paper.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .schema import Section, check_symmetric, frozen_array, read_yaml

__all__ = ["Gains", "IntegralTerm", "Terms", "gains_from", "load_gains", "terms_from"]


@dataclass(frozen=True)
class IntegralTerm:
    """Bounded integral action of the position stabilizer (``docs/law.md`` §9, eq:int_dyn)."""

    rate: float  # 1/s, kappa
    bound: tuple  # N, D per world ENU axis: |zeta_i| <= D_i (D_3 checked against Prop 2)
    leak_from: float = 0.8  # -, rho: the smooth leak acts on rho D < |zeta_i| <= D
    hold_on_saturation: bool = True  # held while a rotor is saturated (where the caller knows)


@dataclass(frozen=True)
class Terms:
    """Terms beyond the paper (``terms:``); all off by default: the paper's law bit for bit."""

    integral: IntegralTerm | None = None
    drag_feedforward: bool = False  # f_ff from the vehicle's c_d, c_I (eq:drag_ff)

    @property
    def any(self) -> bool:
        return self.integral is not None or self.drag_feedforward

    def describe(self) -> str:
        parts = []
        if self.integral is not None:
            i = self.integral
            parts.append(f"integral(kappa={i.rate:g}/s, D={list(i.bound)}N)")
        if self.drag_feedforward:
            parts.append("drag_ff")
        return "+".join(parts) or "none"


def terms_from(sec: Section) -> Terms:
    integral = None
    if sec.has("integral"):
        s = sec.section("integral")
        integral = IntegralTerm(
            rate=s.number("rate", gt=0.0),
            bound=s.vector("bound", 3),
            leak_from=s.number("leak_from", 0.8, ge=0.0, lt=1.0),
            hold_on_saturation=s.boolean("hold_on_saturation", True),
        )
        if min(integral.bound) <= 0.0:
            raise s.error("bound", "every component must be > 0 N")
        s.finish()
    t = Terms(integral=integral, drag_feedforward=sec.boolean("drag_feedforward", False))
    sec.finish()
    return t


@dataclass(frozen=True)
class Gains:
    """The control law's gains (paper Section VI for the values of ``paper.yaml``)."""

    K_R: np.ndarray  # N m, (3,3) symmetric, tr(K_R) I - K_R > 0 (eq:KR)
    K_omega: np.ndarray  # N m s/rad, (3,3) symmetric positive definite
    ell: float  # -, scaling parameter, > 2 (prop:scaling_funct)
    k_d: float  # 1/s, planner attitude gain (eq:omega_r_des)
    lambda_1: float  # m/s, inner saturation level (eq:betadef)
    lambda_2: float  # N, outer saturation level
    k_1: float  # 1/s
    k_2: float  # N s/m
    eps: float  # -, projection band parameter in (0, 1)
    eta: float = 0.01  # rad/s, half-width of the smooth ramp h in Proj_G (ours)
    planner: str = "auto"  # static | dynamic | auto (dynamic iff theta_M > 0)
    f_min: float = 0.1  # N, |f_d| below this makes the output invalid (ours)
    terms: Terms = Terms()  # beyond the paper (docs/law.md §9): off unless the file has terms:
    source: str = ""


def gains_from(sec: Section) -> Gains:
    K_R = sec.matrix3("K_R")
    check_symmetric(sec, "K_R", K_R)
    if np.linalg.eigvalsh(np.trace(K_R) * np.eye(3) - K_R).min() <= 0:
        raise sec.error("K_R", "tr(K_R) I - K_R must be positive definite (eq:KR)")
    K_omega = sec.matrix3("K_omega")
    check_symmetric(sec, "K_omega", K_omega)
    if np.linalg.eigvalsh(K_omega).min() <= 0:
        raise sec.error("K_omega", "must be positive definite")
    g = Gains(
        K_R=frozen_array(K_R),
        K_omega=frozen_array(K_omega),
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
        terms=terms_from(sec.section("terms", {})),
        source=str(sec.file),
    )
    sec.finish()
    return g


def load_gains(path) -> Gains:
    return gains_from(Section(read_yaml(path), path))
