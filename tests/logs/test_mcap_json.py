"""The MCAP's JSON (``mcapfile._dumps``, orjson): every number reads back to the same bits as the
Python number it was written from (a float32 as the double it is, numpy scalars and arrays as their
``item()`` and ``tolist()``), NaN and infinities as null, over grids of odd values; and each
standard topic's message holds exactly the numbers its method was given."""

import itertools
import json
import math

import numpy as np
import pytest

from offboard_vtol.law.controller import OFFSETS, OUT_SIZE, REASONS, ControllerOutput
from offboard_vtol.law.geometry import expm_so3
from offboard_vtol.logs.mcapfile import McapRecorder, _dumps, _quat_numbers

NAN, INF = math.nan, math.inf
ODD = [0.0, -0.0, 1.0, -2.5, 1e-7, 1e-05, 1e16, 1e22, 1e-310, 5e-324, 1.7976931348623157e308, 0.1 + 0.2]
ODD += [123456.789, 2.0**53 + 2, NAN, INF, -INF]
RNG = np.random.default_rng(7)
ROTATIONS = [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])] + [
    expm_so3(RNG.normal(size=3) * s) for s in (0.1, 1.0, 3.0) for _ in range(4)
]


def _expected(v):
    """What the JSON must read back as: Python numbers, non-finite floats as None."""
    if isinstance(v, dict):
        return {k: _expected(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_expected(x) for x in v]
    if isinstance(v, np.ndarray):
        return _expected(v.tolist())
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return _expected(v.item())
    if isinstance(v, bytes):
        return v.decode(errors="replace")
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, float):
        return float(v)
    return v


def _same(a, b) -> bool:
    """Equal to the bit: floats by ``repr`` (which tells -0.0 from 0.0), ints not taken for floats."""
    if isinstance(a, dict):
        return isinstance(b, dict) and list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same, a, b))
    return type(a) is type(b) and repr(a) == repr(b)


def test_numbers_read_back_to_the_same_bits():
    values = ODD + [float(RNG.normal() * 10.0 ** RNG.integers(-300, 300)) for _ in range(2000)]
    raw = [struct_double(int(b)) for b in RNG.integers(0, 2**63, size=2000, dtype=np.int64)]
    for v in values + raw:
        for form in (v, np.float64(v), [v, -v], {"v": v}):
            assert _same(json.loads(_dumps(form)), _expected(form)), v


def struct_double(bits: int) -> float:
    return np.array([bits], dtype=np.int64).view(np.float64)[0].item()


def test_numpy_types_and_others():
    msg = {
        "f32": np.float32(0.1),
        "f32_array": np.array([0.1, -0.0, np.nan], dtype=np.float32),
        "f64_array": np.array([[1e-7, 2.0], [np.inf, 5e-324]]),
        "ints": np.arange(3),
        "i64": np.int64(-(2**62)),
        "bool": True,
        "np_bool": np.bool_(False),
        "none": None,
        "text": 'é \u2028 "q" \\',
        "bytes": b"abc\xff",
        "nested": [{"a": [np.float64(-0.0)]}],
    }
    back = json.loads(_dumps(msg))
    assert _same(back, _expected(msg))
    assert back["f32"] == float(np.float32(0.1)) != 0.1  # the double a float32 is, not its shortest text
    odd_keys = {1: "a", 2.5: "b", None: "c"}
    assert json.loads(_dumps(odd_keys)) == json.loads(json.dumps(odd_keys))
    with pytest.raises(TypeError):
        _dumps({"x": object()})


class _Capture(McapRecorder):
    """A recorder that keeps what it would write (topic, object read back from the JSON)."""

    def __init__(self):
        super().__init__(None, source="test")
        self.got: list = []

    def write(self, topic, schema_name, log_time_ns, msg, publish_time_ns=None, schema=None):
        self.got.append((topic, json.loads(_dumps(msg))))


def test_poses_hold_the_numbers_given():
    rec = _Capture()
    positions = [list(p) for p in itertools.product(ODD, repeat=3) if RNG.random() < 0.02]
    positions += [np.array([1.0, 2.0, 3.0]), [1, 2, 3], np.array([0.5, -0.25, 1e-20], dtype=np.float32)]
    for x in positions:
        for R in ROTATIONS[:: 1 + int(RNG.integers(0, 3))]:
            for t_ns in (0, 61_234_567_891, 2**62):
                rec.got.clear()
                rec.vehicle(t_ns, x, R)
                rec.reference(t_ns, x, R)
                want_p = _expected({"x": float(x[0]), "y": float(x[1]), "z": float(x[2])})
                qx, qy, qz, qw = _quat_numbers(R)
                want_q = _expected({"x": qx, "y": qy, "z": qz, "w": qw})
                stamp = {"sec": t_ns // 10**9, "nsec": t_ns % 10**9}
                (t1, tf), (t2, pose), (t3, ref) = rec.got
                assert (t1, t2, t3) == ("/tf", "/vehicle/pose", "/reference/pose")
                assert _same(tf["translation"], want_p) and _same(tf["rotation"], want_q) and tf["timestamp"] == stamp
                for p in (pose, ref):
                    assert _same(p["pose"], {"position": want_p, "orientation": want_q}) and p["timestamp"] == stamp


def _output(valid: bool, reason: int, rng) -> ControllerOutput:
    buf = rng.normal(size=OUT_SIZE) * 10.0 ** rng.integers(-3, 4, size=OUT_SIZE)
    if rng.random() < 0.3:
        buf[rng.integers(0, OUT_SIZE, size=3)] = rng.choice([NAN, INF, -INF, -0.0, 5e-324])
    o = ControllerOutput(buf)
    buf[OFFSETS["valid"][0]] = 1.0 if valid else 0.0
    buf[OFFSETS["reason"][0]] = reason
    o.R_p[:] = expm_so3(rng.normal(size=3)) if valid or rng.random() < 0.5 else np.full((3, 3), NAN)
    return o


def test_control_internals_hold_the_numbers_given():
    rng = np.random.default_rng(3)
    rec = _Capture()
    for k in range(300):
        valid = k % 3 != 0
        o = _output(valid, 0 if valid else int(rng.integers(1, len(REASONS))), rng)
        t, theta_n, theta_v = [0.0, 12.004, np.float64(7.5), NAN][k % 4], [0.1, INF, 1][k % 3], -0.0
        rotors = rng.normal(size=6) * 100
        rotors[k % 6] = NAN if k % 5 == 0 else rotors[k % 6]
        rec.got.clear()
        rec.internals(4_000_000 * k, t, o, theta_n, theta_v, rotors)
        ((topic, m),) = rec.got
        assert topic == "/control/internals"
        for name in ("e_x", "e_v", "f_d", "f_c", "tau_c", "omega_p"):
            assert _same(m[name], _expected(np.asarray(getattr(o, name), dtype=float).ravel().tolist())), name
        for name, attr in (("theta_e", "theta_e"), ("c", "c"), ("theta_c", "theta_c"), ("projection_active", "proj_w")):
            assert _same(m[name], _expected(float(getattr(o, attr)))), name
        assert _same(m["t"], _expected(t)) and _same(m["theta_n"], _expected(theta_n))
        assert _same(m["theta_v"], -0.0)
        assert _same(m["rotor_commands"], _expected(rotors.tolist()))
        assert m["valid"] is bool(o.valid) and m["reason"] == o.reason
        if o.valid:
            qx, qy, qz, qw = _quat_numbers(o.R_p)
            assert _same(m["R_p"], _expected({"x": qx, "y": qy, "z": qz, "w": qw}))
        else:
            assert m["R_p"] == {"x": None, "y": None, "z": None, "w": None}


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # |f|^2 of 1e308: inf
def test_force_arrow_length_and_direction():
    rec = _Capture()
    forces = [[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [-3.0, 0.0, 0.0], [0.0, 0.0, 11.0], [NAN, 0.0, 1.0]]
    forces += [list(RNG.normal(size=3) * s) for s in (0.01, 1.0, 30.0) for _ in range(30)]
    for f in forces:
        rec.got.clear()
        rec.force(4_000_000, f, 0.05)
        ((topic, m),) = rec.got
        arrow = m["entities"][0]["arrows"][0]
        fa = np.asarray(f, dtype=float)
        n = math.sqrt(fa.dot(fa))  # the recorder's own sum
        if not math.isfinite(n):
            assert arrow["shaft_length"] is None  # NaN: null, as JSON has no number for it
            continue
        assert arrow["shaft_length"] == max(n * 0.05, 1e-3)
        q = arrow["pose"]["orientation"]
        if n > 1e-9:  # the arrow's +x rotated by q is f's direction
            w, v = q["w"], np.array([q["x"], q["y"], q["z"]])
            e1 = np.array([1.0, 0.0, 0.0])
            rotated = e1 + 2 * w * np.cross(v, e1) + 2 * np.cross(v, np.cross(v, e1))
            assert np.allclose(rotated, np.asarray(f) / n, atol=1e-12)


class _Bytes(McapRecorder):
    """A recorder that keeps each message as the bytes it would write."""

    def __init__(self):
        super().__init__(None, source="test")
        self.got: list = []

    def _emit(self, topic, schema_name, log_time_ns, data, publish_time_ns=None, schema=None):
        self.got.append((topic, log_time_ns, data))


def test_a_control_steps_sample_is_its_methods_messages_to_the_byte():
    """GIVEN grids of attitudes, references (R_d from the same grid), law outputs (valid and not,
    odd numbers and non-finite ones) and rotor commands WHEN control_step_parts takes a sample, and
    the caller's arrays are then rewritten, THEN its writes are byte for byte the messages of
    vehicle, reference, force (when valid) and internals called with the arrays as they were."""
    from offboard_vtol.law.reference import R_D, REF_SIZE, X_D, R_d_of
    from offboard_vtol.law.trackability import theta_n_of
    from offboard_vtol.logs.record import theta_v_of

    rng = np.random.default_rng(11)
    parts_rec, ref_rec = _Bytes(), _Bytes()
    n = 0
    for k, R in enumerate(ROTATIONS + [-np.eye(3) @ np.diag([1.0, 1.0, -1.0])]):
        for j, R_d in enumerate(ROTATIONS[k % 3 :: 4]):
            valid = (k + j) % 3 != 0
            o = _output(valid, 0 if valid else int(rng.integers(1, len(REASONS))), rng)
            x = rng.normal(size=3) * 10.0 ** rng.integers(-3, 4)
            ref = rng.normal(size=REF_SIZE)
            ref[R_D] = R_d.ravel()
            w = rng.normal(size=6) * 400
            w[(k + j) % 6] = NAN if j % 2 else w[(k + j) % 6]
            t_ns, t, g = 4_000_000 * (k + 1) + j, 0.004 * k, 9.81
            Rv = np.asarray(R, dtype=float).copy()
            parts_rec.got.clear(), ref_rec.got.clear()
            parts = parts_rec.control_step_parts(t_ns, t, x, Rv, ref, o, g, w)
            ref_rec.vehicle(t_ns, x, Rv)
            ref_rec.reference(t_ns, ref[X_D], R_d_of(ref))
            if o.valid:
                ref_rec.force(t_ns, o.f_c)
            ref_rec.internals(t_ns, t, o, theta_n_of(ref, g), theta_v_of(Rv), w)
            for a in (x, Rv, ref, o.buffer, w):  # the caller's next step rewrites them
                a[...] = rng.normal(size=a.shape)
            for i, p in enumerate(parts):
                p()
                assert len(parts_rec.got) == i + 1  # one message a part
            assert parts_rec.got == ref_rec.got and len(ref_rec.got) == (5 if valid else 4)
            n += 1
    assert n > 40
