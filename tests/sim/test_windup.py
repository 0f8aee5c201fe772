"""Windup: the rotors saturated for 2 s, then released (docs/law.md §9.3).

Simulation A's vehicle and circle with the tracking gains; from t = 10 s to 12 s every
rotor is capped at 55 % of its speed (30 % of its thrust, less than the weight), so every
command saturates and the vehicle sinks about 2 m. Stated and checked: the held integral
does not move while the rotors saturate; the free one stays in its box; after the release
the vehicle climbs back without overshooting the reference by more than 1 cm (measured:
none with the integral, held or free; the nested saturation limits the climb to lambda_1
and its velocity error unwinds the integral on the way), and is back within 10 cm by
16 s (measured 9 cm free, less held).
"""

import dataclasses

import numpy as np
import pytest

import sim_bridge.tracking as tracking
from offboard_vtol.config import load_scenario
from offboard_vtol.config.gains import load_gains
from tests.conftest import CONFIGS, SCEN_A

T_SAT = (10.0, 12.0)


def _disturbance(t):
    return np.zeros(3), (0.55 if T_SAT[0] <= t < T_SAT[1] else 1.0)


def _fly(gains, monkeypatch):
    sc = load_scenario(SCEN_A)
    log = []
    update = tracking.Controller.update

    def spy(self, t, x, *a, **k):
        o = update(self, t, x, *a, **k)
        log.append((t, x[2], self.zeta[2]))
        return o

    monkeypatch.setattr(tracking.Controller, "update", spy)
    r = tracking.fly_tracking(sc, gains=gains, duration=20.0, disturbance=_disturbance)
    t, z, zeta = (np.array(c) for c in zip(*log, strict=True))
    traj = sc.build_trajectory()
    e = z - np.array([traj.sample(s).x_d[2] for s in t])
    return r, t, e, zeta


@pytest.fixture(scope="module")
def gains():
    return load_gains(CONFIGS / "controllers" / "tracking.yaml")


@pytest.mark.parametrize("hold", [True, False])
def test_rotors_saturated_for_two_seconds(gains, hold, monkeypatch):
    integral = dataclasses.replace(gains.terms.integral, hold_on_saturation=hold)
    g = dataclasses.replace(gains, terms=dataclasses.replace(gains.terms, integral=integral))
    r, t, e, zeta = _fly(g, monkeypatch)
    assert r.status == "completed"
    sat = (t >= T_SAT[0]) & (t < T_SAT[1])
    assert r.clip_steps >= 0.99 * sat.sum()  # GIVEN every command saturated
    assert e[sat].min() < -1.5  # GIVEN the vehicle sank
    D = integral.bound[2]
    if hold:
        assert r.integral_held_steps >= 0.99 * sat.sum()
        during = zeta[sat]
        assert np.ptp(during[1:]) == 0.0  # held: not one step of integration
    else:
        assert r.integral_held_steps == 0 and np.abs(zeta).max() > 0.9 * D  # it winds up to its box...
    assert np.abs(zeta).max() <= D  # ...and no further
    after = t >= T_SAT[1]
    assert e[after].max() <= 0.01  # overshoot above the reference after the release
    assert np.abs(e[t >= 16.0]).max() <= 0.1
