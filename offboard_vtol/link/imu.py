"""The measured world acceleration for the law's ``e_v_dot`` (``e_v_dot: measured``), from HIGHRES_IMU.

HIGHRES_IMU carries the specific force in body FRD [m/s^2]; the world acceleration is
``a = R (FLU of it) - g e3`` (ENU). A raw IMU is noisy, and a plain low-pass of ``a``
lags the acceleration by about its time constant. The estimate here is complementary
instead: the design model's acceleration from the force being applied (the last
setpoint's ``f_c``, and the force the law already models, ``b = f_ff + zeta``) plus a
low-pass of the measured residual::

    a_model = (R f_c_prev - b) / m - g e3
    r_f    += alpha (a_meas - a_model - r_f),  alpha = dt / (tau + dt)   (per new IMU sample)
    a_hat   = a_model + r_f

so the filter's lag falls on the residual (the unmodelled force, which varies slowly),
not on the acceleration the commands make. ``tau = 0`` gives the raw measurement.
Pure: messages and numbers in, an estimate out; the caller says when.
"""

from __future__ import annotations

import math

import numpy as np

from . import frames

__all__ = ["MeasuredAcceleration"]


class MeasuredAcceleration:
    """Feed it HIGHRES_IMU (:meth:`on_imu`); ask :meth:`estimate` at each control step."""

    def __init__(self, mass: float, g: float = 9.81, tau_s: float = 0.02, max_age_s: float = 0.05):
        if not (tau_s >= 0.0 and math.isfinite(tau_s)):
            raise ValueError(f"tau_s must be finite and >= 0, not {tau_s!r}")
        self.mass, self.g, self.tau_s, self.max_age_us = float(mass), float(g), float(tau_s), int(max_age_s * 1e6)
        self.f_frd: np.ndarray | None = None  # m/s^2, the last specific force, body FRD
        self.t_us = 0  # us, its autopilot time
        self._t_used_us = 0
        self.r_f = np.zeros(3)  # m/s^2, the filtered residual (world ENU)
        self._started = False
        self.samples = 0
        self.rejected = 0  # non-finite or without the accelerometer bits

    def on_imu(self, msg) -> bool:
        """Take a HIGHRES_IMU; False (and counted) when it has no usable accelerometer reading."""
        f = np.array([msg.xacc, msg.yacc, msg.zacc], dtype=float)
        fields = getattr(msg, "fields_updated", 0x7)
        if not np.all(np.isfinite(f)) or not (fields & 0x7):
            self.rejected += 1
            return False
        t_us = int(msg.time_usec)
        if self.f_frd is not None and t_us <= self.t_us:
            return False  # repeated or reordered
        self.f_frd, self.t_us = f, t_us
        self.samples += 1
        return True

    def measured(self, R_enu_flu: np.ndarray) -> np.ndarray:
        """``a = R flu(f_frd) - g e3`` [m/s^2, ENU] of the last sample (with the attitude given)."""
        assert self.f_frd is not None
        a = R_enu_flu @ frames.flu_from_frd(self.f_frd)
        a[2] -= self.g
        return a

    def estimate(self, t_us: int, R_enu_flu: np.ndarray, f_c_prev_flu, b_world) -> np.ndarray | None:
        """``a_hat`` [m/s^2, ENU] at state time ``t_us``; None when no IMU sample is recent enough."""
        if self.f_frd is None or t_us - self.t_us > self.max_age_us:
            return None
        R = np.asarray(R_enu_flu, dtype=float)
        a_model = (R @ np.asarray(f_c_prev_flu, dtype=float) - np.asarray(b_world, dtype=float)) / self.mass
        a_model[2] -= self.g
        if self.t_us != self._t_used_us:  # a new IMU sample: filter the residual
            r = self.measured(R) - a_model
            if not self._started or self.tau_s == 0.0:
                self.r_f[:] = r
                self._started = True
            else:
                dt = (self.t_us - self._t_used_us) * 1e-6
                self.r_f += dt / (self.tau_s + dt) * (r - self.r_f)
            self._t_used_us = self.t_us
        return a_model + self.r_f
