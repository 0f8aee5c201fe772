"""A campaign file: a base scenario, the knobs to vary, how many runs, the pass criteria. No I/O but the read.

::

    name: paper_robustness
    scenario: ../scenarios/paper_sim_b.yaml   # the base (its vehicle and controller files read in)
    duration: 40.0                # s, optional (default: the scenario's)
    settle_s: 5.0                 # s, the metrics count from here
    runs: 10000                   # random draws (per grid point when there are grids)
    seed: 1                       # of the draws; each run's simulator seed is drawn from it too
    chunk: 25                     # runs per Dask task
    parameters:                   # YAML paths into the scenario document
      sim.mismatch.mass_scale: {uniform: [0.7, 1.3]}
      vehicle.rotors.tilt_deg: {grid: [10, 15, 20, 25]}
      trajectory.omega_2: {linspace: [0.8, 1.6, 9]}
      sim.mismatch.wind[0]: {normal: [0.0, 1.0], clip: [-3, 3]}
      sim.mismatch.rotor_tau_scale: {log_uniform: [0.5, 2.0]}
    pass:                         # a run passes when it completes and every metric is at or below
      max_ex_m: 0.5
      max_theta_c_deg: 10.5

A path names a key of the scenario document with its vehicle and controller files read in
(``vehicle.mass``, ``controller.lambda_2``, ``trajectory.omega_2``, ``sim.mismatch.wind[0]``);
a key the scenario does not have yet may be set under ``sim`` (the simulator's defaults apply
otherwise). Every path and every distribution is checked before any run: each parameter at
the ends of its range (the others at the base) must give a valid scenario (Prop 2 included).
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from offboard_vtol.config import ConfigError
from offboard_vtol.config.scenario import _resolve, load_scenario, scenario_document
from offboard_vtol.config.schema import Section, read_yaml

from ..settings import sim_settings

__all__ = ["Parameter", "Campaign", "load_campaign", "apply", "METRICS", "MAX_RUNS"]

MAX_RUNS = 1_000_000  # a campaign is refused above this many runs (the table stays bounded)
METRICS = (
    "max_ex_m",
    "rms_ex_m",
    "peak_theta_v_deg",
    "max_theta_c_deg",
    "rotor_clip_steps",
    "rotor_clip_count",
    "projection_clamps",
    "integral_held_steps",
    "t_end_s",
)
_KINDS = ("grid", "linspace", "uniform", "log_uniform", "normal")
_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


@dataclass(frozen=True)
class Parameter:
    path: str  # YAML path, e.g. sim.mismatch.wind[0]
    kind: str  # grid | linspace | uniform | log_uniform | normal
    args: tuple  # the values (grid), (a, b, n) (linspace), (lo, hi) or (mean, std)
    clip: tuple | None = None  # (lo, hi) for normal

    @property
    def is_grid(self) -> bool:
        return self.kind in ("grid", "linspace")

    def grid_values(self) -> list[float]:
        if self.kind == "grid":
            return [float(v) for v in self.args]
        a, b, n = self.args
        return [float(v) for v in np.linspace(a, b, int(n))]

    def extremes(self) -> tuple[float, float]:
        """The ends of the range the draws can reach (a normal: 4 std, or its clip)."""
        if self.is_grid:
            vals = self.grid_values()
            return min(vals), max(vals)
        if self.kind == "normal":
            mean, std = self.args
            lo, hi = mean - 4.0 * std, mean + 4.0 * std
            if self.clip is not None:
                lo, hi = max(lo, self.clip[0]), min(hi, self.clip[1])
            return lo, hi
        return float(self.args[0]), float(self.args[1])

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self.kind == "uniform":
            return rng.uniform(self.args[0], self.args[1], n)
        if self.kind == "log_uniform":
            return np.exp(rng.uniform(math.log(self.args[0]), math.log(self.args[1]), n))
        v = rng.normal(self.args[0], self.args[1], n)
        return np.clip(v, *self.clip) if self.clip is not None else v


@dataclass(frozen=True)
class Campaign:
    name: str
    source: str  # the campaign file
    scenario_path: str
    base: dict  # the scenario document, vehicle and controller read in
    duration: float  # s
    settle: float  # s
    runs: int  # draws per grid point
    seed: int
    chunk: int
    parameters: tuple[Parameter, ...]
    passes: dict  # metric -> upper bound

    @property
    def total(self) -> int:
        n = self.runs
        for p in self.parameters:
            if p.is_grid:
                n *= len(p.grid_values())
        return n

    def table(self) -> list[dict]:
        """Every run: ``{"run": id, "seed": simulator seed, path: value, ...}``, in run order.

        Grids combine as a Cartesian product (the first parameter slowest); at every grid point
        ``runs`` draws of the random parameters, all from one generator seeded with ``seed``.
        """
        grids = [p for p in self.parameters if p.is_grid]
        rand = [p for p in self.parameters if not p.is_grid]
        points = list(itertools.product(*[p.grid_values() for p in grids])) or [()]
        n = len(points) * self.runs
        rng = np.random.default_rng(self.seed)
        draws = {p.path: p.draw(rng, n) for p in rand}
        seeds = rng.integers(0, 2**31 - 1, n)
        out = []
        for i in range(n):
            row: dict[str, Any] = {"run": i, "seed": int(seeds[i])}
            for p, v in zip(grids, points[i // self.runs]):
                row[p.path] = float(v)
            for p in rand:
                row[p.path] = float(draws[p.path][i])
            out.append(row)
        return out

    def document(self, values: dict) -> dict:
        """The scenario document of one run: the base with ``values`` (path -> value) applied."""
        doc = copy.deepcopy(self.base)
        doc["duration"] = self.duration
        for path, v in values.items():
            if path in ("run", "seed"):
                continue
            apply(doc, path, v, self.source)
        if "seed" in values:
            apply(doc, "sim.seed", int(values["seed"]), self.source)
        return doc

    def scenario(self, values: dict, *, check_prop2: bool = False):
        """The scenario and simulator settings of one run (validated as any scenario file)."""
        sc = load_scenario(self.scenario_path, doc=self.document(values), check_prop2=check_prop2)
        return sc, sim_settings(sc)


def _steps(path: str, source) -> list[tuple[str, int | None]]:
    out = []
    for part in path.split("."):
        m = _STEP.match(part)
        if not m:
            raise ConfigError(source, f"parameters.{path}", None, f"not a YAML path ({part!r} is not a key)")
        out.append((m.group(1), int(m.group(2)) if m.group(2) is not None else None))
    return out


def apply(doc: dict, path: str, value, source="<campaign>") -> None:
    """Set ``doc`` at ``path`` (``a.b.c`` or ``a.b[i]``). The path must exist in the scenario, but
    under ``sim`` (whose keys all have defaults) missing mappings are created."""
    steps = _steps(path, source)
    node: Any = doc
    for depth, (key, index) in enumerate(steps):
        last = depth == len(steps) - 1
        if not isinstance(node, dict):
            raise ConfigError(source, f"parameters.{path}", value, f"{key!r} is not under a mapping")
        creatable = steps[0][0] == "sim"
        if key not in node:
            if not creatable:
                raise ConfigError(source, f"parameters.{path}", value, f"the scenario has no key {key!r} there")
            if index is not None:
                node[key] = _sim_vector_default(path, key, source, value)
            else:
                node[key] = value if last else {}
        if index is None:
            if last:
                node[key] = value
            else:
                node = node[key]
            continue
        seq = node[key]
        if not isinstance(seq, list) or index >= len(seq):
            raise ConfigError(source, f"parameters.{path}", value, f"{key!r} has no element {index}")
        if last:
            seq[index] = value
        else:
            node = seq[index]


def _sim_vector_default(path, key, source, value) -> list:
    if key in ("wind", "com_offset", "torque_disturbance", "accel_bias", "gyro_bias"):
        return [0.0, 0.0, 0.0]
    raise ConfigError(source, f"parameters.{path}", value, f"{key!r} is not a vector of the sim section")


def _parameter(sec: Section, path: str) -> Parameter:
    spec = sec.section(path)
    kinds = [k for k in _KINDS if spec.has(k)]
    if len(kinds) != 1:
        raise sec.error(path, f"give exactly one of {', '.join(_KINDS)}")
    kind = kinds[0]
    raw = spec.raw(kind)
    key = spec.key(kind)
    clip = None
    if kind == "grid":
        if not isinstance(raw, list) or not raw:
            raise ConfigError(sec.file, key, raw, "an empty range: give a non-empty list of numbers")
        vals = []
        for v in raw:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
                raise ConfigError(sec.file, key, raw, "expected a list of finite numbers")
            vals.append(float(v))
        args: tuple = tuple(vals)
    elif kind == "linspace":
        a, b, n = _numbers(sec.file, key, raw, 3)
        if n != int(n) or n < 1:
            raise ConfigError(sec.file, key, raw, "the count (third number) must be a positive integer")
        if n > 1 and a == b:
            raise ConfigError(sec.file, key, raw, "an empty range: the ends are equal")
        args = (a, b, int(n))
    else:
        a, b = _numbers(sec.file, key, raw, 2)
        if kind in ("uniform", "log_uniform") and not a < b:
            raise ConfigError(sec.file, key, raw, "an empty range: the low end must be below the high end")
        if kind == "log_uniform" and a <= 0.0:
            raise ConfigError(sec.file, key, raw, "log_uniform needs a positive low end")
        if kind == "normal" and not b > 0.0:
            raise ConfigError(sec.file, key, raw, "normal needs [mean, std] with std > 0")
        args = (a, b)
        if kind == "normal" and spec.has("clip"):
            clip = _numbers(sec.file, spec.key("clip"), spec.raw("clip"), 2)
            if not clip[0] < clip[1]:
                raise ConfigError(sec.file, spec.key("clip"), list(clip), "an empty range")
    spec.finish()
    return Parameter(path, kind, args, clip)


def _numbers(file, key, raw, n) -> tuple:
    if not isinstance(raw, list) or len(raw) != n:
        raise ConfigError(file, key, raw, f"expected a list of {n} numbers")
    out = []
    for v in raw:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise ConfigError(file, key, raw, f"expected a list of {n} finite numbers")
        out.append(float(v))
    return tuple(out)


def load_campaign(path, *, runs: int | None = None) -> Campaign:
    """Read and check a campaign file; ``runs`` overrides its ``runs`` (draws per grid point).

    Refused (a :class:`ConfigError` naming the campaign file, the key and the value) before
    any run: an unknown parameter path, an empty range, a distribution whose ends leave the
    admissible set (the scenario loader's checks, Prop 2 and ``ell <= 2`` among them), an
    unknown metric in ``pass``.
    """
    path = Path(path)
    sec = Section(read_yaml(path), path)
    name = sec.string("name", path.stem)
    sec.string("description", "")
    scen_path = _resolve(path, sec.string("scenario"))
    try:
        base = scenario_document(scen_path)
        sc0 = load_scenario(scen_path, doc=copy.deepcopy(base))
    except (OSError, ConfigError) as e:
        raise sec.error("scenario", f"the base scenario does not load: {e}") from None
    duration = sec.number("duration", sc0.duration, gt=0.0, le=3600.0)
    settle = sec.number("settle_s", 5.0, ge=0.0)
    if settle >= duration:
        raise sec.error("settle_s", f"must be below the duration {duration:g} s")
    n_runs = sec.integer("runs", 1, ge=1, le=MAX_RUNS)
    if runs is not None:
        n_runs = int(runs)
    seed = sec.integer("seed", 0, ge=0)
    chunk = sec.integer("chunk", 25, ge=1, le=100_000)
    psec = sec.section("parameters")
    params = tuple(_parameter(psec, p) for p in list(psec.data))
    psec.finish()
    if not params:
        raise sec.error("parameters", "an empty campaign: name at least one parameter")
    passes: dict = {}
    if sec.has("pass"):
        ps = sec.section("pass")
        for k in list(ps.data):
            if k not in METRICS:
                raise ps.error(k, f"unknown metric (one of {', '.join(METRICS)})")
            passes[k] = ps.number(k)
        ps.finish()
    sec.finish()
    c = Campaign(name, str(path), str(scen_path), base, duration, settle, n_runs, seed, chunk, params, passes)
    if c.total > MAX_RUNS:
        raise sec.error("runs", f"{c.total} runs in all: at most {MAX_RUNS}")
    for p in params:  # every parameter at both ends, the others at the base
        for v in p.extremes():
            try:
                c.scenario({p.path: v}, check_prop2=True)
            except ConfigError as e:
                key = f"parameters.{p.path}" if not e.key.startswith("parameters.") else e.key
                raise ConfigError(path, key, v, f"leaves the admissible set at this end of its range: {e}") from None
    return c
