"""The simulated vehicle: plant state, rotor allocation, mismatches. No clock, no I/O.

:class:`Hexacopter` owns the true parameters (nominal values times the
mismatch knobs), the state vector of :mod:`sim_bridge.plant`, the nominal
allocation (what a flight controller would use: it knows neither the mass
error nor the centre-of-mass offset) and the gust and noise generators.
Time moves only when :meth:`advance` is called.
"""

from __future__ import annotations

import math

import numpy as np

from offboard_vtol.law.geometry import expm_so3, rot_z
from offboard_vtol.vehicle import RotorGeometry, allocate

from .plant import (
    N_BASE,
    PLANT_PARAMS,
    PP_CD,
    PP_CI,
    PP_G,
    PP_KF,
    PP_KT,
    PP_M,
    PP_TAU,
    S_R,
    S_V,
    S_W,
    S_X,
    advance_full,
    advance_ideal,
    deriv_full,
    deriv_ideal,
    state_finite,
)
from .settings import SimSettings

__all__ = ["Hexacopter"]


class Hexacopter:
    """The paper's multirotor (any rotor count of the vehicle file), in the paper's frame."""

    def __init__(self, vehicle, settings: SimSettings | None = None, g: float = 9.81):
        self.vehicle = vehicle
        self.settings = settings or SimSettings()
        mm = self.settings.mismatch
        self.ideal = self.settings.plant == "ideal"
        self.g = g
        self.n = vehicle.rotors.count
        self.nominal = RotorGeometry(vehicle.rotors)  # what the allocator knows
        self.true_geo = RotorGeometry(vehicle.rotors, mm.com_offset)  # what the air sees
        self.mass = vehicle.mass * mm.mass_scale
        self.J = np.ascontiguousarray(np.array(vehicle.J) * mm.inertia_scale)
        self.Jinv = np.ascontiguousarray(np.linalg.inv(self.J))
        prm = np.zeros(PLANT_PARAMS)
        prm[PP_M], prm[PP_G] = self.mass, g
        prm[PP_CD], prm[PP_CI] = vehicle.aero.c_d, vehicle.aero.c_I
        prm[PP_KF], prm[PP_KT] = vehicle.rotors.k_f, vehicle.rotors.k_tau
        prm[PP_TAU] = vehicle.rotors.time_constant * mm.rotor_tau_scale
        self.prm = prm
        self.D_a = np.array(vehicle.aero.D_a, dtype=float)
        self.p = np.ascontiguousarray(self.true_geo.p)
        self.u = np.ascontiguousarray(self.true_geo.u)
        self.spin = np.ascontiguousarray(self.true_geo.spin)
        self.wind_const = np.array(mm.wind, dtype=float)
        self.wind = self.wind_const.copy()
        self.gust = np.zeros(3)
        self.f_ext = np.zeros(3)
        self.tau_ext = np.array(mm.torque_disturbance, dtype=float)
        self.s = np.zeros(N_BASE + self.n)
        self.w_cmd = np.zeros(self.n)
        self.f_c = np.zeros(3)
        self.tau_c = np.zeros(3)
        self.clip_mask = 0
        self.clip_steps = 0  # allocations with at least one rotor clipped
        self.clip_count = 0  # rotor clips, summed over rotors and allocations
        self.t = 0.0  # s, simulated time
        self.rng = np.random.default_rng(self.settings.seed)
        self._ds = np.zeros_like(self.s)
        self.ground = False  # a flat ground at z = 0 (the MAVLink server turns it on)
        self.on_ground = False

    # -- state ---------------------------------------------------------------------
    def reset(self, x=(0.0, 0.0, 0.0), psi: float = 0.0, t: float = 0.0) -> None:
        """Hover at ``x`` with heading ``psi`` [rad], rotors at the nominal hover speed."""
        self.s[:] = 0.0
        self.s[S_X : S_X + 3] = x
        self.s[S_R : S_R + 9] = rot_z(psi).ravel()
        self.t = t
        hover = np.zeros(self.n)
        allocate(
            self.nominal.A, np.array([0.0, 0.0, self.vehicle.mass * self.g]), np.zeros(3), self.nominal.omega_max, hover
        )
        self.s[N_BASE:] = hover
        self.w_cmd[:] = hover
        self.f_c[:] = [0.0, 0.0, self.vehicle.mass * self.g]
        self.tau_c[:] = 0.0
        self.gust[:] = 0.0
        self.wind[:] = self.wind_const
        self.clip_mask = self.clip_steps = self.clip_count = 0
        self.on_ground = self.ground and self.s[S_X + 2] <= 0.0

    def park(self, x=(0.0, 0.0, 0.0), psi: float = 0.0) -> None:
        """On the flat ground at ``x`` with heading ``psi`` [rad], disarmed: the rotors stand still."""
        self.ground = True
        self.reset(x, psi)
        self.s[N_BASE:] = 0.0
        self.w_cmd[:] = 0.0

    @property
    def x(self):
        return self.s[S_X : S_X + 3]

    @property
    def v(self):
        return self.s[S_V : S_V + 3]

    @property
    def R(self):
        return self.s[S_R : S_R + 9].reshape(3, 3)

    @property
    def omega(self):
        return self.s[S_W : S_W + 3]

    def finite(self) -> bool:
        """The state is finite (no NaN, no infinity anywhere)."""
        return state_finite(self.s)

    @property
    def rotor_speeds(self):
        return self.s[N_BASE:]

    def acceleration(self) -> np.ndarray:
        """The true world acceleration ``v_dot`` [m/s^2] at the current state and command."""
        if self.ideal:
            deriv_ideal(
                self.s, self.f_c, self.tau_c, self.mass, self.g, self.J, self.Jinv, self.f_ext, self.tau_ext, self._ds
            )
        else:
            deriv_full(
                self.s,
                self.w_cmd,
                self.prm,
                self.J,
                self.Jinv,
                self.D_a,
                self.p,
                self.u,
                self.spin,
                self.wind,
                self.f_ext,
                self.tau_ext,
                self._ds,
            )
        a = self._ds[S_V : S_V + 3].copy()
        if self.on_ground and a[2] <= 0.0:
            a[:] = 0.0  # resting on the ground: the contact force cancels the rest
        return a

    def measured(self):
        """``(x, v, R, omega)`` as a sensor sees them (the noise knobs of the mismatch)."""
        nz = self.settings.mismatch.noise
        x, v, R, w = self.x.copy(), self.v.copy(), self.R.copy(), self.omega.copy()
        if nz.any:
            r = self.rng
            x += r.normal(scale=nz.position, size=3) if nz.position else 0.0
            v += r.normal(scale=nz.velocity, size=3) if nz.velocity else 0.0
            if nz.attitude:
                R = R @ expm_so3(r.normal(scale=nz.attitude, size=3))
            w += r.normal(scale=nz.rate, size=3) if nz.rate else 0.0
        return x, v, R, w

    # -- inputs --------------------------------------------------------------------
    def command_wrench(self, f_c, tau_c) -> int:
        """Allocate ``(f_c, tau_c)`` [N, N m, body] to rotor speeds; returns the clip bitmask."""
        self.f_c[:] = f_c
        self.tau_c[:] = tau_c
        mask = allocate(self.nominal.A, self.f_c, self.tau_c, self.nominal.omega_max, self.w_cmd)
        self.count_clips(mask)
        return mask

    def command_rotors(self, w_cmd) -> int:
        """Rotor speed commands [rad/s], clipped to ``[0, omega_max]``; returns the clip bitmask."""
        w = np.asarray(w_cmd, dtype=float)
        mask = 0
        for i in range(self.n):
            wi = w[i]
            if not (wi >= 0.0):
                wi, mask = 0.0, mask | (1 << i)
            elif wi > self.nominal.omega_max:
                wi, mask = self.nominal.omega_max, mask | (1 << i)
            self.w_cmd[i] = wi
        # the wrench these speeds give on the nominal geometry (for the ideal plant and logs)
        wc = self.nominal.M @ (self.w_cmd**2)
        self.f_c[:], self.tau_c[:] = wc[:3], wc[3:]
        self.count_clips(mask)
        return mask

    def count_clips(self, mask: int) -> None:
        """Count an allocation's clip bitmask (a caller that allocated into ``w_cmd``, ``f_c`` and
        ``tau_c`` itself: the autopilot's compiled attitude loop)."""
        self.clip_mask = mask
        if mask and not self.ideal:  # the design model delivers any wrench
            self.clip_steps += 1
            self.clip_count += bin(mask).count("1")

    # -- time ----------------------------------------------------------------------
    def advance(self, duration: float, dt: float) -> None:
        """Integrate ``duration`` [s] in RK4 steps of ``dt`` with the inputs held."""
        n = max(1, int(round(duration / dt)))
        mm = self.settings.mismatch
        if mm.gust_std > 0.0:
            # first-order Gauss-Markov gust, exact discretisation over the hold
            a = math.exp(-n * dt / mm.gust_tau)
            self.gust = a * self.gust + math.sqrt(1.0 - a * a) * mm.gust_std * self.rng.normal(size=3)
            self.wind = self.wind_const + self.gust
        if self.ideal:
            advance_ideal(
                self.s, n, dt, self.f_c, self.tau_c, self.mass, self.g, self.J, self.Jinv, self.f_ext, self.tau_ext
            )
        else:
            advance_full(
                self.s,
                n,
                dt,
                self.w_cmd,
                self.prm,
                self.J,
                self.Jinv,
                self.D_a,
                self.p,
                self.u,
                self.spin,
                self.wind,
                self.f_ext,
                self.tau_ext,
            )
        self.t += n * dt
        if self.ground:
            self._contact()

    def _contact(self) -> None:
        """Ground at z = 0: no penetration; on contact the body stops, sits level, keeps its heading."""
        s = self.s
        z = s[S_X + 2]
        if z > 0.0:
            self.on_ground = z < 1e-3 and self.on_ground
            return
        R = self.R
        yaw = math.atan2(R[1, 0], R[0, 0])
        s[S_X + 2] = 0.0
        s[S_V : S_V + 3] = 0.0
        s[S_R : S_R + 9] = rot_z(yaw).ravel()
        s[S_W : S_W + 3] = 0.0
        self.on_ground = True
