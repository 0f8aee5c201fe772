"""Simulator settings: the ``sim:`` section of a scenario, validated once.

Every mismatch the paper's conclusions claim robustness to is a knob, off by
default::

    sim:
      plant: full                 # full | ideal (the design model dyn4cont1-4)
      physics_rate_hz: 1000       # RK4 step
      controller_rate_hz: 500     # the law, zero-order hold in between
      seed: 0
      e_v_dot: model              # model | measured (the plant's true acceleration)
      mismatch:
        mass_scale: 1.0           # true mass = scale x nominal
        inertia_scale: 1.0        # true inertia = scale x nominal
        com_offset: [0, 0, 0]     # m, centre of mass from the geometric centre (body)
        wind: [0, 0, 0]           # m/s, constant wind (world ENU)
        gust_std: 0.0             # m/s, std of each gust component (first-order Gauss-Markov)
        gust_tau: 2.0             # s, correlation time of the gusts
        torque_disturbance: [0, 0, 0]   # N m, constant (body)
        rotor_tau_scale: 1.0      # true rotor time constant = scale x nominal
        noise:                    # std of the noise on the state the controller sees
          position: 0.0           # m
          velocity: 0.0           # m/s
          attitude: 0.0           # rad (a random rotation vector)
          rate: 0.0               # rad/s
        sensors:                  # the sensors PX4 reads in vtol-sim hil (std of white noise, constant biases)
          accel: 0.0              # m/s^2
          gyro: 0.0               # rad/s
          mag: 0.0                # gauss
          baro: 0.0               # m of pressure altitude
          gps_position: 0.0       # m
          gps_velocity: 0.0       # m/s
          accel_bias: [0, 0, 0]   # m/s^2, body FRD
          gyro_bias: [0, 0, 0]    # rad/s, body FRD
"""

from __future__ import annotations

from dataclasses import dataclass, field

from offboard_vtol.config import ConfigError, Section
from offboard_vtol.config.limits import MAX_RATE_HZ

__all__ = ["Noise", "SensorNoise", "Mismatch", "SimSettings", "sim_settings", "sim_settings_from"]


@dataclass(frozen=True)
class Noise:
    position: float = 0.0  # m
    velocity: float = 0.0  # m/s
    attitude: float = 0.0  # rad
    rate: float = 0.0  # rad/s

    @property
    def any(self) -> bool:
        return any((self.position, self.velocity, self.attitude, self.rate))


@dataclass(frozen=True)
class SensorNoise:
    """Noise and biases of the sensors served to PX4 (``vtol-sim hil``); all off by default."""

    accel: float = 0.0  # m/s^2, std
    gyro: float = 0.0  # rad/s, std
    mag: float = 0.0  # gauss, std
    baro: float = 0.0  # m, std of the pressure altitude
    gps_position: float = 0.0  # m, std
    gps_velocity: float = 0.0  # m/s, std
    accel_bias: tuple = (0.0, 0.0, 0.0)  # m/s^2, body FRD
    gyro_bias: tuple = (0.0, 0.0, 0.0)  # rad/s, body FRD

    @property
    def any(self) -> bool:
        return any((self.accel, self.gyro, self.mag, self.baro, self.gps_position, self.gps_velocity)) or any(
            self.accel_bias + self.gyro_bias
        )


@dataclass(frozen=True)
class Mismatch:
    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    com_offset: tuple = (0.0, 0.0, 0.0)  # m, body
    wind: tuple = (0.0, 0.0, 0.0)  # m/s, world
    gust_std: float = 0.0  # m/s
    gust_tau: float = 2.0  # s
    torque_disturbance: tuple = (0.0, 0.0, 0.0)  # N m, body
    rotor_tau_scale: float = 1.0
    noise: Noise = field(default_factory=Noise)
    sensors: SensorNoise = field(default_factory=SensorNoise)


@dataclass(frozen=True)
class SimSettings:
    plant: str = "full"  # full | ideal
    physics_rate_hz: float = 1000.0
    controller_rate_hz: float = 500.0
    seed: int = 0
    e_v_dot: str | None = None  # None: the scenario's e_v_dot
    mismatch: Mismatch = field(default_factory=Mismatch)

    @property
    def substeps(self) -> int:
        return int(round(self.physics_rate_hz / self.controller_rate_hz))


def sim_settings(sc, **overrides) -> SimSettings:
    """Read ``sc.sim`` (a scenario's ``sim:`` mapping) and apply command-line overrides."""
    return sim_settings_from(dict(sc.sim), sc.source, sc.e_v_dot, **overrides)


def sim_settings_from(sim: dict, source, e_v_dot_default: str = "model", **overrides) -> SimSettings:
    """Read a ``sim:`` mapping from file ``source`` and apply command-line overrides."""
    sec = Section(sim, source, "sim.")
    plant = sec.string("plant", "full", choices=("full", "ideal"))
    phys = sec.number("physics_rate_hz", 1000.0, gt=0.0, le=MAX_RATE_HZ)
    ctrl = sec.number("controller_rate_hz", 500.0, gt=0.0, le=MAX_RATE_HZ)
    seed = sec.integer("seed", 0, ge=0)
    e_v_dot = sec.string("e_v_dot", e_v_dot_default, choices=("model", "measured"))
    mm = Mismatch()
    if sec.has("mismatch"):
        m = sec.section("mismatch")
        noise = Noise()
        if m.has("noise"):
            ns = m.section("noise")
            noise = Noise(
                position=ns.number("position", 0.0, ge=0.0),
                velocity=ns.number("velocity", 0.0, ge=0.0),
                attitude=ns.number("attitude", 0.0, ge=0.0),
                rate=ns.number("rate", 0.0, ge=0.0),
            )
            ns.finish()
        sensors = SensorNoise()
        if m.has("sensors"):
            ss = m.section("sensors")
            sensors = SensorNoise(
                accel=ss.number("accel", 0.0, ge=0.0),
                gyro=ss.number("gyro", 0.0, ge=0.0),
                mag=ss.number("mag", 0.0, ge=0.0),
                baro=ss.number("baro", 0.0, ge=0.0),
                gps_position=ss.number("gps_position", 0.0, ge=0.0),
                gps_velocity=ss.number("gps_velocity", 0.0, ge=0.0),
                accel_bias=ss.vector("accel_bias", 3, (0.0, 0.0, 0.0)),
                gyro_bias=ss.vector("gyro_bias", 3, (0.0, 0.0, 0.0)),
            )
            ss.finish()
        mm = Mismatch(
            mass_scale=m.number("mass_scale", 1.0, gt=0.0),
            inertia_scale=m.number("inertia_scale", 1.0, gt=0.0),
            com_offset=m.vector("com_offset", 3, (0.0, 0.0, 0.0)),
            wind=m.vector("wind", 3, (0.0, 0.0, 0.0)),
            gust_std=m.number("gust_std", 0.0, ge=0.0),
            gust_tau=m.number("gust_tau", 2.0, gt=0.0),
            torque_disturbance=m.vector("torque_disturbance", 3, (0.0, 0.0, 0.0)),
            rotor_tau_scale=m.number("rotor_tau_scale", 1.0, gt=0.0),
            noise=noise,
            sensors=sensors,
        )
        m.finish()
    sec.finish()
    s: dict = dict(plant=plant, physics_rate_hz=phys, controller_rate_hz=ctrl, seed=seed, e_v_dot=e_v_dot, mismatch=mm)
    for k, v in overrides.items():
        if v is not None:
            s[k] = v
    out = SimSettings(**s)
    ratio = out.physics_rate_hz / out.controller_rate_hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ConfigError(
            source,
            "sim.controller_rate_hz",
            out.controller_rate_hz,
            f"must divide physics_rate_hz = {out.physics_rate_hz:g}",
        )
    return out
