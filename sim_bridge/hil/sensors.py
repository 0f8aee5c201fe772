"""What PX4's simulator interface reads: the plant's state as HIL_SENSOR, HIL_GPS and HIL_STATE_QUATERNION.

Everything is converted at this edge, through :mod:`offboard_vtol.link.frames`: the plant
lives in world ENU / body FLU, PX4 reads world NED / body FRD.

- HIL_SENSOR: the accelerometer's specific force ``R^T (a - g)`` [m/s^2], the gyro [rad/s],
  the magnetometer (the World Magnetic Model's field at home, rotated into the body) [gauss],
  the barometer's absolute pressure [hPa], its pressure altitude [m] and temperature [degC]
  (standard atmosphere); ``fields_updated`` says which (accelerometer 0b111, gyro 0b111000,
  magnetometer 0b111000000, barometer 0b1101000000000: no differential pressure);
  ``id`` 0, the IMU PX4's lockstep follows.
- HIL_GPS: a 3-D fix at the true position (azimuthal equidistant about home) and velocity.
- HIL_STATE_QUATERNION: the ground truth PX4 logs beside its estimate.

Noise and biases come from :class:`~sim_bridge.settings.SensorNoise` (all off by default),
drawn from the plant's seeded generator, so a run is repeatable. With the noise off, the
magnetometer and the barometer still alternate by about one least significant bit of their
float32 fields from sample to sample (:data:`DITHER_MAG`, :data:`DITHER_BARO`; 1e-6 gauss, 0.01 Pa,
under a millimetre of altitude): PX4's sensor validator declares a sensor stale when its
readings repeat exactly (``DataValidator``, 100 equal samples), as a hung driver's would, and a
real sensor's never do.
"""

from __future__ import annotations

import math

import numpy as np

from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink

from ..earth import MagneticField, geodetic_from_ned, isa
from ..settings import SensorNoise

__all__ = ["SensorModel", "DITHER_MAG", "DITHER_BARO", "FIELDS_ACCEL", "FIELDS_GYRO", "FIELDS_MAG", "FIELDS_BARO"]

DITHER_MAG = 1e-6  # gauss: alternating, so noise-free readings never repeat exactly
DITHER_BARO = 1e-4  # hPa (0.01 Pa; float32 resolves 6e-5 hPa at 1000 hPa)

FIELDS_ACCEL = 0b111
FIELDS_GYRO = 0b111 << 3
FIELDS_MAG = 0b111 << 6
FIELDS_BARO = 0b1101 << 9  # abs_pressure, pressure_alt, temperature (bit 10, diff_pressure, left out)


def _i16(x: float) -> int:
    return max(-32767, min(32767, int(round(x))))


def _u16(x: float) -> int:
    return max(0, min(65534, int(round(x))))


class SensorModel:
    """The sensors of one vehicle at ``home = (lat [deg], lon [deg], alt AMSL [m])``."""

    def __init__(self, home, noise: SensorNoise | None = None, rng=None, g: float = 9.81):
        self.home = tuple(float(h) for h in home)
        self.noise = noise or SensorNoise()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.g = g
        self.field = MagneticField.at(*self.home)
        self.mag_ned = np.array(self.field.ned)
        self._g_enu = np.array([0.0, 0.0, -g])
        self._sign = 1.0

    def _n(self, std: float, size: int = 3):
        return self.rng.normal(scale=std, size=size) if std > 0.0 else 0.0

    def specific_force_frd(self, R_enu_flu, a_enu) -> np.ndarray:
        """What an ideal accelerometer reads [m/s^2, FRD]: ``R^T (a - g)``; level at rest ``(0, 0, -g)``."""
        return frames.frd_from_flu(R_enu_flu.T @ (np.asarray(a_enu) - self._g_enu))

    def hil_sensor(self, t_us: int, x_enu, R_enu_flu, omega_flu, a_enu):
        nz = self.noise
        f = self.specific_force_frd(R_enu_flu, a_enu) + np.array(nz.accel_bias) + self._n(nz.accel)
        w = frames.frd_from_flu(omega_flu) + np.array(nz.gyro_bias) + self._n(nz.gyro)
        R_ned_frd = frames.R_ned_frd_from_R_enu_flu(R_enu_flu)
        self._sign = -self._sign
        m = R_ned_frd.T @ self.mag_ned + self._n(nz.mag) + self._sign * DITHER_MAG
        alt = self.home[2] + float(x_enu[2]) + float(self._n(nz.baro, 1)[0] if nz.baro else 0.0)
        p_pa, temp_c = isa(alt)
        p_pa += self._sign * DITHER_BARO * 100.0
        return mavlink.MAVLink_hil_sensor_message(
            int(t_us),
            float(f[0]),
            float(f[1]),
            float(f[2]),
            float(w[0]),
            float(w[1]),
            float(w[2]),
            float(m[0]),
            float(m[1]),
            float(m[2]),
            p_pa / 100.0,
            0.0,
            alt,
            temp_c,
            FIELDS_ACCEL | FIELDS_GYRO | FIELDS_MAG | FIELDS_BARO,
            0,
        )

    def hil_gps(self, t_us: int, x_enu, v_enu):
        nz = self.noise
        p = frames.ned_from_enu(x_enu) + self._n(nz.gps_position)
        v = frames.ned_from_enu(v_enu) + self._n(nz.gps_velocity)
        lat, lon, alt = geodetic_from_ned(self.home, p)
        gs = math.hypot(v[0], v[1])
        cog = int(round(math.degrees(math.atan2(v[1], v[0])) % 360.0 * 100)) % 36000 if gs > 0.1 else 65535
        return mavlink.MAVLink_hil_gps_message(
            int(t_us),
            3,
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(round(alt * 1000)),
            30,  # cm, eph (HDOP x 100)
            40,  # cm, epv
            _u16(gs * 100),
            _i16(v[0] * 100),
            _i16(v[1] * 100),
            _i16(v[2] * 100),
            cog,
            16,
            0,
            0,
        )

    def hil_state_quaternion(self, t_us: int, x_enu, v_enu, R_enu_flu, omega_flu, a_enu):
        q = frames.q_ned_frd_from_R_enu_flu(R_enu_flu)
        w = frames.frd_from_flu(omega_flu)
        p, v = frames.ned_from_enu(x_enu), frames.ned_from_enu(v_enu)
        lat, lon, alt = geodetic_from_ned(self.home, p)
        f = self.specific_force_frd(R_enu_flu, a_enu)
        mg = 1000.0 / 9.80665
        speed = _u16(float(np.linalg.norm(v)) * 100)
        return mavlink.MAVLink_hil_state_quaternion_message(
            int(t_us),
            [float(c) for c in q],
            float(w[0]),
            float(w[1]),
            float(w[2]),
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(round(alt * 1000)),
            _i16(v[0] * 100),
            _i16(v[1] * 100),
            _i16(v[2] * 100),
            speed,
            speed,
            _i16(f[0] * mg),
            _i16(f[1] * mg),
            _i16(f[2] * mg),
        )
