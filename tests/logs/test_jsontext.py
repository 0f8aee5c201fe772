"""The control topics written from templates (logs/jsontext.py) are the bytes the dicts' JSON is:
each recorder method run twice, once with the templates and once with them refused (the dict's
way), over grids of values with signed zeros, denormals, huge numbers, NaN and infinities (the
dict's encoder refuses those, and must still be the one that refuses them)."""

import itertools
import math

import numpy as np
import pytest

from offboard_vtol.law.controller import OFFSETS, OUT_SIZE, REASONS, ControllerOutput
from offboard_vtol.law.geometry import expm_so3
from offboard_vtol.logs import jsontext
from offboard_vtol.logs.mcapfile import McapRecorder, _pose_numbers

NAN, INF = math.nan, math.inf
ODD = [0.0, -0.0, 1.0, -2.5, 1e-310, 5e-324, 1.7976931348623157e308, 0.1 + 0.2, 123456.789, NAN, INF, -INF]
RNG = np.random.default_rng(7)
ROTATIONS = [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])] + [
    expm_so3(RNG.normal(size=3) * s) for s in (0.1, 1.0, 3.0) for _ in range(4)
]


_REC: list = []


def _recorder() -> McapRecorder:
    """One recorder for every call (its writes are captured, never written)."""
    if not _REC:
        _REC.append(McapRecorder(None, source="test"))
    return _REC[0]


def _texts(monkeypatch, call) -> list:
    """What ``call(recorder)`` writes (topic, schema, time, JSON text), or the exception it raises."""
    out: list = []
    rec = _recorder()
    monkeypatch.setattr(rec, "write_json", lambda topic, schema, t, text, *a, **k: out.append((topic, schema, t, text)))
    try:
        call(rec)
    except Exception as e:  # the dict's encoder refusing NaN: the same refusal both ways
        return [type(e).__name__, str(e)]
    return out


def _both(monkeypatch, call):
    fast = _texts(monkeypatch, call)
    with monkeypatch.context() as m:
        for name in ("tf_json", "pose_json", "force_json", "internals_json"):
            m.setattr(jsontext, name, lambda *a, **k: None)  # refused: the dict's way
        slow = _texts(monkeypatch, call)
    return fast, slow


def test_poses_and_transforms(monkeypatch):
    positions = [list(p) for p in itertools.product(ODD, repeat=3) if RNG.random() < 0.05]
    positions += [np.array([1.0, 2.0, 3.0]), [1, 2, 3], np.array([0.5, -0.25, 1e-20], dtype=np.float32)]
    refused = templated = 0
    for x in positions:
        for R in ROTATIONS[:: 1 + int(RNG.integers(0, 3))]:
            for t_ns in (0, 4_000_000, 61_234_567_891, 2**62):
                for method in ("vehicle", "reference"):
                    fast, slow = _both(monkeypatch, lambda r, m=method, t=t_ns, x=x, R=R: getattr(r, m)(t, x, R))
                    assert fast == slow, (x, R, t_ns)
                    refused += isinstance(fast[0], str)
                templated += jsontext.pose_json(t_ns, _pose_numbers(x, R)) is not None
    assert refused > 0 and templated > 100  # both ways: NaN and infinities refused the same way
    bad_R = np.full((3, 3), NAN)
    assert _both(monkeypatch, lambda r: r.vehicle(0, [0.0, 0.0, 0.0], bad_R))[0][0] == "ValueError"


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # |f|^2 of 1e308: inf, both ways
def test_force_arrows(monkeypatch):
    forces = [
        [0.0, 0.0, 0.0],
        [1e-12, 0.0, 0.0],
        [3.0, 0.0, 0.0],
        [-3.0, 0.0, 0.0],
        [0.0, 0.0, 11.0],
        [0.0, -0.0, 1e-300],
    ]
    forces += [list(RNG.normal(size=3) * s) for s in (0.01, 1.0, 30.0) for _ in range(30)]
    forces += [[NAN, 0.0, 1.0], [INF, 1.0, 1.0], [1e308, 1e308, 0.0], [5e-324, 0.0, 5e-324]]
    for f in forces:
        for scale in (0.05, 1e-9, 2.0):
            fast, slow = _both(monkeypatch, lambda r, f=f, scale=scale: r.force(4_000_000, f, scale))
            assert fast == slow, (f, scale)


def _output(valid: bool, reason: int, rng) -> ControllerOutput:
    buf = rng.normal(size=OUT_SIZE) * 10.0 ** rng.integers(-3, 4, size=OUT_SIZE)
    if rng.random() < 0.3:
        buf[rng.integers(0, OUT_SIZE, size=3)] = rng.choice([NAN, INF, -INF, -0.0, 5e-324])
    o = ControllerOutput(buf)
    buf[OFFSETS["valid"][0]] = 1.0 if valid else 0.0
    buf[OFFSETS["reason"][0]] = reason
    R = expm_so3(rng.normal(size=3))
    o.R_p[:] = R if valid or rng.random() < 0.5 else np.full((3, 3), NAN)
    return o


def test_control_internals(monkeypatch):
    rng = np.random.default_rng(3)
    times = [0.0, 12.004, np.float64(7.5), -0.0, 3, NAN, np.float32(1.5)]
    thetas = [0.1, np.float64(0.2), 0.0, NAN, INF, 1]
    n_template = 0
    for k in range(400):
        valid = k % 3 != 0
        o = _output(valid, 0 if valid else int(rng.integers(1, len(REASONS))), rng)
        t = times[k % len(times)]
        theta_n, theta_v = thetas[k % len(thetas)], thetas[(k // 7) % len(thetas)]
        rotors = rng.normal(size=6) * 100
        if k % 5 == 0:
            rotors[k % 6] = NAN
        args = (4_000_000 * k, t, o, theta_n, theta_v, rotors)
        fast, slow = _both(monkeypatch, lambda r, args=args: r.internals(*args))
        assert fast == slow, (k, t, theta_n, theta_v)
        n_template += jsontext.internals_json(0, t, o, theta_n, theta_v, rotors, None) is not None
    assert 40 < n_template < 400  # both ways were taken, many times each


def test_a_reason_that_needs_escaping_and_one_that_is_not_text():
    o = _output(False, 1, np.random.default_rng(1))

    class Odd:
        reason = 'a "quoted" \u00e9 \n reason'

        def __getattr__(self, name):
            return getattr(o, name)

    text = jsontext.internals_json(0, 1.0, Odd(), 0.1, 0.2, np.zeros(6), None)
    assert text is not None and '"reason":"a \\"quoted\\" \\u00e9 \\n reason"}' in text
    Odd.reason = None  # type: ignore[assignment]
    assert jsontext.internals_json(0, 1.0, Odd(), 0.1, 0.2, np.zeros(6), None) is None


@pytest.mark.parametrize("values", [[], [1.0], [NAN, -0.0, INF, 2.5e-308]])
def test_array_json_is_json_with_nulls(values):
    import json

    assert jsontext.array_json(values) == json.dumps(
        [v if math.isfinite(v) else None for v in values], separators=(",", ":")
    )
