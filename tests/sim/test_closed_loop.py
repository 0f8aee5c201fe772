"""The compiled closed loop against the per-step Python loop over the public objects (the oracle).

``vtol-sim run`` flies through :mod:`sim_bridge.closed_loop`; ``tests/support/python_loop.py``
is the loop as it was (``Controller.update`` and ``Hexacopter`` once per step). Without noise
the two agree bit for bit, row by row; with noise (NumPy's generator drawn in the same order)
to rounding; the kernel's own metrics equal the summary of the oracle's record.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from offboard_vtol.config import load_scenario
from offboard_vtol.config.scenario import TrajectorySpec
from offboard_vtol.law.controller import KernelArrays
from offboard_vtol.logs.record import summarize
from sim_bridge import closed_loop as cl
from sim_bridge.runner import run_scenario
from sim_bridge.settings import Mismatch, Noise, sim_settings
from tests.conftest import CONFIGS
from tests.support.python_loop import python_loop

SCEN = CONFIGS / "scenarios"
SKIP = ("wall_s", "steps_per_s")


def _same_records(a, b):
    assert (a.status, a.reason, a.t_end, a.steps, a.controller_steps) == (
        b.status,
        b.reason,
        b.t_end,
        b.steps,
        b.controller_steps,
    )
    assert (a.clip_steps, a.clip_count, a.projection_clamps, a.max_theta_c) == (
        b.clip_steps,
        b.clip_count,
        b.projection_clamps,
        b.max_theta_c,
    )
    assert a.rows.shape == b.rows.shape
    assert np.array_equal(a.rows, b.rows, equal_nan=True)


@pytest.mark.parametrize("name", ["paper_sim_a", "paper_sim_b", "tracking_sim_b"])
def test_the_scenarios_fly_bit_for_bit_as_the_python_loop(name):
    sc = load_scenario(SCEN / f"{name}.yaml")
    a, b = run_scenario(sc, duration=30.0), python_loop(sc, duration=30.0)
    _same_records(a, b)
    sa, sb = summarize(sc, a), summarize(sc, b)
    assert {k: v for k, v in sa.items() if k not in SKIP} == {k: v for k, v in sb.items() if k not in SKIP}


def _random_case(rng, k):
    """A scenario and simulator settings drawn from every knob the loop has."""
    base = ["paper_sim_a", "paper_sim_b", "tracking_sim_a", "tracking_sim_b"][k % 4]
    sc = load_scenario(SCEN / f"{base}.yaml")
    kind = ["same", "hover", "lemniscate", "minsnap"][rng.integers(4)]
    if kind == "hover":
        sc = dataclasses.replace(sc, trajectory=TrajectorySpec("hover", {"position": (0.0, 0.0, 1.0), "yaw_deg": 30.0}))
    elif kind == "lemniscate":
        sc = dataclasses.replace(sc, trajectory=TrajectorySpec("lemniscate", {"size": 1.0, "omega_2": 0.6}))
    elif kind == "minsnap":
        spec = {"waypoints": [[0, 0, 1, 0], [1, 0.5, 1.5, 45], [0, 1, 1, 90]], "durations": [3.0, 3.0]}
        sc = dataclasses.replace(sc, trajectory=TrajectorySpec("minsnap", spec))
    noisy = k % 5 == 4
    noise = Noise(0.002, 0.005, 0.001, 0.005) if noisy else Noise()
    mm = Mismatch(
        mass_scale=float(rng.uniform(0.8, 1.2)),
        inertia_scale=float(rng.uniform(0.7, 1.3)),
        com_offset=tuple(rng.uniform(-0.01, 0.01, 3)),
        wind=tuple(rng.uniform(-1.5, 1.5, 3)),
        gust_std=float(rng.choice([0.0, 0.3])),
        torque_disturbance=tuple(rng.uniform(-0.01, 0.01, 3)),
        rotor_tau_scale=float(rng.uniform(0.5, 2.0)),
        noise=noise,
    )
    st = dataclasses.replace(
        sim_settings(sc),
        plant=str(rng.choice(["full", "full", "ideal"])),
        controller_rate_hz=float(rng.choice([250.0, 500.0, 1000.0])),
        seed=int(rng.integers(1000)),
        e_v_dot=str(rng.choice(["model", "measured"])),
        mismatch=mm,
    )
    return sc, st, kind, noisy


@pytest.mark.parametrize("k", range(20))
def test_twenty_random_runs_agree_with_the_python_loop(k):
    """GIVEN a random scenario (planner, trajectory kind, terms), mismatch, gusts, plant, controller
    rate, e_v_dot source and, every fifth, sensor noise WHEN flown by both loops for 8 s THEN the
    records agree (bit for bit without noise) and the kernel's metrics equal the oracle's summary."""
    rng = np.random.default_rng(1000 + k)
    sc, st, _kind, noisy = _random_case(rng, k)
    a, b = run_scenario(sc, st, duration=8.0), python_loop(sc, st, duration=8.0)
    if noisy:
        assert (a.status, a.controller_steps) == (b.status, b.controller_steps)
        assert a.rows.shape == b.rows.shape
        np.testing.assert_allclose(a.rows, b.rows, rtol=1e-7, atol=1e-9)
    else:
        _same_records(a, b)
    m = cl.run_metrics(sc, st, duration=8.0, settle=5.0)
    s = summarize(sc, b)
    assert m["status"] == s["status"] and m["reason"] == s["reason"]
    pairs = {"max_ex_m": "max_ex_after_5s_m", "rms_ex_m": "rms_ex_after_5s_m",
             "peak_theta_v_deg": "peak_theta_v_after_5s_deg", "max_theta_c_deg": "max_theta_c_deg"}  # fmt: skip
    for mine, theirs in pairs.items():
        if s[theirs] is None:
            assert m[mine] is None
        else:
            assert m[mine] == pytest.approx(s[theirs], rel=1e-9 if not noisy else 1e-6, abs=1e-12), mine
    for key in ("rotor_clip_steps", "rotor_clip_count", "projection_clamps", "controller_steps", "t_end_s"):
        assert m[key] == s[key], key


def test_a_diverging_run_ends_with_the_same_time_and_reason():
    """GIVEN rotors 20x slower than the law's model WHEN flown THEN both loops stop at the same step
    with the same reason, the attitude past 90 deg (a row of a campaign, not an error)."""
    sc = load_scenario(SCEN / "paper_sim_b.yaml")
    st = dataclasses.replace(sim_settings(sc), mismatch=Mismatch(rotor_tau_scale=20.0))
    a, b = run_scenario(sc, st, duration=20.0), python_loop(sc, st, duration=20.0)
    assert a.status == "diverged" and "attitude past 90 deg at t = 3.278 s" in a.reason, a.reason
    _same_records(a, b)
    m = cl.run_metrics(sc, st, duration=20.0)
    assert m["status"] == "diverged" and m["reason"] == a.reason and m["t_end_s"] == a.t_end


def test_chunks_do_not_change_the_run():
    """Flown in one call, in 10 ms chunks (paced) or in 0.25 s chunks: the same record."""
    sc = load_scenario(SCEN / "paper_sim_b.yaml")
    seen = []
    a = run_scenario(sc, duration=3.0, pace=seen.append)
    b = run_scenario(sc, duration=3.0)
    _same_records(a, b)
    assert seen[:3] == [0.0, 0.01, 0.02] and len(seen) == 301
    m = cl.run_metrics(sc, sim_settings(sc), duration=3.0, settle=0.0)
    assert m["max_ex_m"] == pytest.approx(float(np.max(a.col("ex_norm"))), rel=1e-12)
    assert math.degrees(a.max_theta_c) == pytest.approx(m["max_theta_c_deg"], rel=1e-12)


def test_the_loop_refuses_a_trajectory_kernel_it_does_not_know():
    class Odd:
        terms = None

        def kernel_arrays(self):
            return KernelArrays(*([None] * 6), object(), (), -1, False, False)

    with pytest.raises(ValueError, match="does not know the trajectory kernel"):
        cl.pack_law(Odd())
