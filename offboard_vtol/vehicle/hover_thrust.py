"""The thrust map's gain, estimated in flight: after PX4's hover thrust estimator.

PX4's ``mc_hover_thrust_estimator`` runs a one-state Kalman filter on the normalised hover
thrust, fed by the vertical acceleration, with a random-walk process noise
(``HTE_HT_NOISE``), innovation gating (``HTE_ACC_GATE``, 3 sigma) and no update while
climbing or sinking fast (``HTE_VZ_THR``). Here the state is the gain ``G`` between the
force the vehicle delivers and the force the nominal thrust map promises for the command
sent (``G < 1``: a heavier vehicle or weaker rotors than the vehicle file says); the
measurement is the vertical specific force ``y = a_z + g`` [m/s^2] (the IMU's, rotated to
the world), modelled as ``y = G u`` with ``u = (R f_sent)_z / m`` the nominal map's force
per kilogram. The daemon divides its commands by ``G``. Pure: numbers in, an estimate out.
"""

from __future__ import annotations

import math

__all__ = ["HoverThrustEstimator"]


class HoverThrustEstimator:
    def __init__(
        self,
        G0: float = 1.0,
        sigma0: float = 0.1,  # -, initial standard deviation of G
        process: float = 0.01,  # 1/sqrt(s), random walk of G (PX4 HTE_HT_NOISE 0.0036 of a ~0.4 hover thrust)
        noise: float = 0.5,  # m/s^2, standard deviation of y
        gate: float = 3.0,  # sigma, innovation gate (HTE_ACC_GATE)
        vz_max: float = 2.0,  # m/s, no update beyond this vertical speed (HTE_VZ_THR)
        bounds: tuple = (0.5, 2.0),
    ):
        self.G, self.P = float(G0), sigma0**2
        self.q, self.r, self.gate, self.vz_max = process**2, noise**2, gate, vz_max
        self.bounds = bounds
        self.updates = 0
        self.rejected = 0  # gated out

    def reset(self, G: float, sigma: float = 0.03) -> None:
        """Restart from ``G`` (a one-shot estimate) with standard deviation ``sigma``."""
        self.G, self.P = float(G), sigma**2

    def update(self, u: float, y: float, dt: float, v_z: float = 0.0) -> bool:
        """One step: predict over ``dt`` [s], correct with ``y = G u``; False when skipped or gated."""
        if not (math.isfinite(u) and math.isfinite(y) and math.isfinite(dt)) or dt <= 0.0:
            return False
        self.P += self.q * dt
        if abs(v_z) > self.vz_max or u < 1.0:  # climbing/sinking fast, or no thrust to learn from
            return False
        innov = y - self.G * u
        S = u * u * self.P + self.r
        if innov * innov > self.gate**2 * S:
            self.rejected += 1
            return False
        K = self.P * u / S
        self.G = min(max(self.G + K * innov, self.bounds[0]), self.bounds[1])
        self.P *= 1.0 - K * u
        self.updates += 1
        return True

    @property
    def sigma(self) -> float:
        return math.sqrt(self.P)
