"""Flight records: the time series of a flight and its summary, from any source.

:class:`FlightLogger` is fed one controller step at a time by whoever flies (the
in-process runner :mod:`sim_bridge.runner`, the offboard daemon
:mod:`offboard_vtol.app.session`): it keeps a row per 10 ms (``LOG_DT``) with the
columns of :func:`columns`, the largest cone angle of the force, and optionally
writes the MCAP control topics at its own period. :meth:`FlightLogger.record`
closes the flight into a :class:`FlightRecord`; :func:`summarize` and
:func:`write_outputs` turn a record into ``summary.json``, ``timeseries.csv`` and the
paper's figures.
"""

from __future__ import annotations

import json
import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from ..law.controller import OFFSETS, OUT_SIZE, ControllerOutput
from ..law.jit import JIT
from ..law.reference import REF_SIZE, REF_X
from ..law.trackability import infeasibility_level, theta_n_of, windows_above

__all__ = [
    "LOG_DT",
    "SAMPLE_PARTS",
    "columns",
    "Row",
    "theta_v_of",
    "FlightLogger",
    "FlightRecord",
    "summarize",
    "write_outputs",
]

LOG_DT = 0.01  # s, one row of timeseries.csv per 10 ms
SAMPLE_PARTS = 5  # an MCAP control sample's messages at most (McapRecorder.control_step_parts: one part each)


def columns(n_rotors: int) -> list[str]:
    """The columns of ``timeseries.csv`` for a vehicle with ``n_rotors`` rotors."""
    return (
        [
            "t",
            "x",
            "y",
            "z",
            "x_d",
            "y_d",
            "z_d",
            "e_x_x",
            "e_x_y",
            "e_x_z",
            "ex_norm",
            "theta_v_deg",
            "psi_deg",
            "theta_n_deg",
            "theta_c_deg",
            "Omega_d",
            "c",
            "f_c_x",
            "f_c_y",
            "f_c_z",
            "tau_c_x",
            "tau_c_y",
            "tau_c_z",
            "omega_p_x",
            "omega_p_y",
            "omega_p_z",
            "proj_w",
        ]
        + [f"w_{i + 1}" for i in range(n_rotors)]
        + [f"clip_{i + 1}" for i in range(n_rotors)]
    )


class Row:
    """Offsets of the row buffer by column: ``Row(n).x`` is the offset of column ``x`` (vectors: the first)."""

    def __init__(self, n_rotors: int):
        self.names = columns(n_rotors)
        ix = {c: i for i, c in enumerate(self.names)}
        self.n = n_rotors
        self.t, self.x, self.x_d, self.e_x, self.ex_norm = ix["t"], ix["x"], ix["x_d"], ix["e_x_x"], ix["ex_norm"]
        self.theta_v, self.psi, self.theta_n, self.theta_c = (
            ix["theta_v_deg"],
            ix["psi_deg"],
            ix["theta_n_deg"],
            ix["theta_c_deg"],
        )
        self.Omega_d, self.c, self.f_c, self.tau_c = ix["Omega_d"], ix["c"], ix["f_c_x"], ix["tau_c_x"]
        self.omega_p, self.proj_w, self.w, self.clip = ix["omega_p_x"], ix["proj_w"], ix["w_1"], ix["clip_1"]
        self.size = len(self.names)

    def numbers_cols(self) -> np.ndarray:
        """The offsets :func:`_fill_numbers` writes at (``COL_*`` order), and the rotor count last."""
        return np.array([self.t, self.x, self.x_d, self.e_x, self.ex_norm, self.c, self.f_c, self.tau_c,
                         self.omega_p, self.proj_w, self.w, self.clip, self.n], dtype=np.int64)  # fmt: skip


# _fill_numbers' column offsets (Row.numbers_cols), and the law's output fields it copies
(
    COL_T,
    COL_X,
    COL_X_D,
    COL_E_X,
    COL_EX_NORM,
    COL_C,
    COL_F_C,
    COL_TAU_C,
    COL_OMEGA_P,
    COL_PROJ_W,
    COL_W,
    COL_CLIP,
    COL_N,
) = range(13)
_O_C, _O_F_C, _O_TAU_C = OFFSETS["c"][0], OFFSETS["f_c"][0], OFFSETS["tau_c"][0]
_O_OMEGA_P, _O_PROJ_W = OFFSETS["omega_p"][0], OFFSETS["proj_w"][0]


def warm_up(n_rotors: int) -> None:
    """Compile :func:`_fill_numbers` now (the daemon's rows are filled in flight: a first call there
    costs tens of milliseconds, seconds with no cache)."""
    row = Row(n_rotors)
    _fill_numbers(np.zeros(row.size), 0.0, np.zeros(3), np.zeros(REF_SIZE), np.zeros(OUT_SIZE), np.zeros(n_rotors), 0,
                  row.numbers_cols())  # fmt: skip


@njit(**JIT)
def _fill_numbers(r, t, x, ref, out, rotor_speeds, clip_mask, cols):
    """A row's columns other than its angles and ``Omega_d`` (:meth:`FlightLogger._fill`'s): time,
    position, reference, the error and its norm, the law's ``c``, ``f_c``, ``tau_c``, ``omega_p``,
    ``proj_w``, the rotor speeds and clip bits; the same operations as on arrays, the same bits."""
    r[cols[COL_T]] = t
    xc, dc, ec = cols[COL_X], cols[COL_X_D], cols[COL_E_X]
    for i in range(3):
        r[xc + i] = x[i]
        r[dc + i] = ref[REF_X + i]
        r[ec + i] = x[i] - ref[REF_X + i]
    e0, e1, e2 = r[ec], r[ec + 1], r[ec + 2]
    r[cols[COL_EX_NORM]] = math.sqrt(e0**2 + e1**2 + e2**2)
    r[cols[COL_C]] = out[_O_C]
    for i in range(3):
        r[cols[COL_F_C] + i] = out[_O_F_C + i]
        r[cols[COL_TAU_C] + i] = out[_O_TAU_C + i]
        r[cols[COL_OMEGA_P] + i] = out[_O_OMEGA_P + i]
    r[cols[COL_PROJ_W]] = out[_O_PROJ_W]
    for i in range(cols[COL_N]):
        r[cols[COL_W] + i] = rotor_speeds[i]
        r[cols[COL_CLIP] + i] = (clip_mask >> i) & 1


# a row's snapshot (FlightLogger defer_rows): what _fill computes the row's columns from
SNAP_T = 0  # trajectory time [s]
SNAP_X = 1  # position (3) [m, ENU]
SNAP_R = 4  # R_world_body (9), row-major
SNAP_REF = 13  # the reference buffer (REF_SIZE)
SNAP_OUT = SNAP_REF + REF_SIZE  # the law's output buffer (OUT_SIZE)
SNAP_W = SNAP_OUT + OUT_SIZE  # rotor speeds (n) [rad/s], then the clip bits


def theta_v_of(R) -> float:
    """Inclination ``theta_v = angle(b3, e3)`` [rad] of ``R_world_body``."""
    return math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2])


@dataclass
class FlightRecord:
    """A flight: rows of :func:`columns` and the counters the summary reports."""

    status: str  # completed | diverged | aborted
    reason: str
    t_end: float  # s, trajectory time reached
    columns: list
    rows: np.ndarray  # (N, len(columns))
    max_theta_c: float  # rad, over every controller step
    steps: int  # physics steps (in process) or controller steps (daemon)
    controller_steps: int
    clip_steps: int
    clip_count: int
    projection_clamps: int
    wall_s: float
    meta: dict = field(default_factory=dict)  # merged into the summary (plant, rates, e_v_dot, ...)

    def col(self, name: str) -> np.ndarray:
        return self.rows[:, self.columns.index(name)]

    def as_columns(self) -> dict:
        return {c: self.rows[:, i] for i, c in enumerate(self.columns)}


class FlightLogger:
    """Rows every ``LOG_DT`` of trajectory time, the cone angle at every step, MCAP every ``mcap_dt``.

    Parameters
    ----------
    traj : the trajectory flown (for ``Omega_d`` in the rows).
    n_rotors : int
    duration : float
        s; rows are allocated for this much trajectory time (and no more are kept).
    g : float
        m/s^2, for ``theta_n``.
    mcap : McapRecorder or None
        receives the control topics at most every ``mcap_dt`` seconds of vehicle time.
    defer_mcap : bool
        keep each MCAP sample's writes (its numbers, copied; one part a message) for
        :meth:`write_deferred` and :meth:`background` instead of writing them in :meth:`step`: the
        daemon writes them after its setpoint is out, while its link waits for the next sample
        (35-70 us a sample in a loop on this project's test machine, a few microseconds a message,
        so that a sample that arrives meanwhile waits for one message at most). At most
        ``MAX_DEFERRED`` parts wait; more are written at once.
    defer_rows : bool
        keep each row's inputs (a snapshot: the state, the reference and the law's output
        buffers) and compute its columns later (:meth:`background`, or :meth:`record`), with the
        same code and so the same numbers. Rows have no reader before :meth:`record` (the MCAP is
        the live log), so they wait for idle time as long as the ring holds them: ``ROW_RING`` rows
        (the flight's, when it has fewer); the oldest is computed at once beyond that.
    """

    MAX_DEFERRED = 8 * SAMPLE_PARTS  # MCAP messages kept for write_deferred (eight samples): memory stays bounded
    # rows whose columns may wait for background or record (defer_rows): 82 s of trajectory, 8.6 MB of
    # snapshots with six rotors at most (the flight's rows, when fewer): memory stays bounded
    ROW_RING = 8192

    def __init__(
        self,
        traj,
        n_rotors: int,
        duration: float,
        g: float = 9.81,
        mcap=None,
        mcap_dt: float = LOG_DT,
        defer_mcap: bool = False,
        defer_rows: bool = False,
    ):
        self.traj, self.g, self.mcap, self.mcap_dt = traj, g, mcap, mcap_dt
        self.defer_mcap, self.defer_rows = defer_mcap, defer_rows
        self._mcap_parts: deque = deque()  # deferred MCAP writes, oldest first
        self.row = Row(n_rotors)
        self._cols = self.row.numbers_cols()
        self.rows = np.full((int(duration / LOG_DT) + 2, self.row.size), np.nan)
        self.nrow = 0
        self.filled = 0  # rows whose columns are computed (defer_rows: the rest wait as snapshots)
        self.row_ring = min(self.ROW_RING, self.rows.shape[0]) if defer_rows else 0  # snapshots kept at most
        self._snaps = np.empty((self.row_ring, SNAP_W + n_rotors + 1))
        self.max_theta_c = 0.0
        self._next_row = 0.0
        self._next_mcap = -math.inf

    def step(
        self,
        t: float,
        x,
        R,
        ref,
        o,
        rotor_speeds,
        clip_mask: int = 0,
        *,
        t_ns: int | None = None,
        rotor_commands=None,
        keep_row: bool = True,
    ) -> None:
        """One controller step at trajectory time ``t`` [s]: state ``(x, R)`` (ENU, R_world_body),
        the reference buffer ``ref``, the (valid) controller output ``o``, rotor speeds [rad/s], clip bits.

        ``t_ns`` is the vehicle time of the step for the MCAP (default ``t``);
        ``keep_row=False`` logs only the MCAP (the daemon's take-off and hover phases, which
        are not part of the flight's record and its cone maximum).
        """
        if keep_row:
            theta_c = o.theta_c
            if theta_c > self.max_theta_c:
                self.max_theta_c = theta_c
        if keep_row and t >= self._next_row - 1e-9 and self.nrow < self.rows.shape[0]:
            if self.defer_rows:
                self._snap(t, x, R, ref, o, rotor_speeds, clip_mask)
            else:
                self._fill(self.rows[self.nrow], t, x, R, ref, o, rotor_speeds, clip_mask)
                self.filled += 1
            self.nrow += 1
            self._next_row += LOG_DT
        if self.mcap is not None:
            ns = int(round(t * 1e9)) if t_ns is None else t_ns
            tv = ns * 1e-9
            if tv >= self._next_mcap - 1e-9:
                self._next_mcap = (
                    self._next_mcap + self.mcap_dt if tv < self._next_mcap + self.mcap_dt else tv + self.mcap_dt
                )
                args = (ns, t, x, R, ref, o, self.g, rotor_speeds if rotor_commands is None else rotor_commands)
                if self.defer_mcap:
                    self._mcap_parts.extend(self.mcap.control_step_parts(*args))
                    if len(self._mcap_parts) > self.MAX_DEFERRED:
                        self.write_deferred()
                else:
                    self.mcap.control_step(*args)

    def write_deferred(self, n: int | None = None) -> None:
        """Run up to ``n`` (None: all) of the MCAP writes that :meth:`step` deferred, oldest first."""
        q = self._mcap_parts
        for _ in range(len(q) if n is None else min(n, len(q))):
            q.popleft()()

    def background(self, pieces: int = 1) -> bool:
        """Up to ``pieces`` pieces of the deferred work, oldest first, each an MCAP message, else a
        row's columns. True if there was one (a link that waits for its next datagram runs these
        one at a time between its reads)."""
        q, done = self._mcap_parts, 0
        while done < pieces:
            if q:
                q.popleft()()
            elif self.filled < self.nrow:
                self._fill_snap(self.filled)
            else:
                break
            done += 1
        return done > 0

    def fill_rows(self) -> None:
        """Compute the columns of every row still waiting as a snapshot (defer_rows)."""
        while self.filled < self.nrow:
            self._fill_snap(self.filled)

    def _snap(self, t, x, R, ref, o, rotor_speeds, clip_mask) -> None:
        """Keep row ``nrow``'s inputs (copies: the caller's buffers are rewritten by the next step)."""
        k = self.nrow
        if k - self.filled >= self.row_ring:
            self._fill_snap(self.filled)  # the ring is full: the oldest row now
        s, n = self._snaps[k % self.row_ring], self.row.n
        s[SNAP_T] = t
        s[SNAP_X : SNAP_X + 3] = x
        s[SNAP_R : SNAP_R + 9] = np.ravel(R)
        s[SNAP_REF:SNAP_OUT] = ref
        s[SNAP_OUT:SNAP_W] = o.buffer
        s[SNAP_W : SNAP_W + n] = rotor_speeds
        s[SNAP_W + n] = clip_mask
        self.rows[k, self.row.t] = t  # t_last's

    def _fill_snap(self, k: int) -> None:
        """Row ``k``'s columns from its snapshot (the oldest waiting one)."""
        s, n = self._snaps[k % self.row_ring], self.row.n
        o = ControllerOutput(s[SNAP_OUT:SNAP_W], lazy=True)
        R = s[SNAP_R : SNAP_R + 9].reshape(3, 3)
        self._fill(self.rows[k], float(s[SNAP_T]), s[SNAP_X : SNAP_X + 3], R, s[SNAP_REF:SNAP_OUT], o,
                   s[SNAP_W : SNAP_W + n], int(s[SNAP_W + n]))  # fmt: skip
        self.filled = k + 1

    def _fill(self, r, t, x, R, ref, o, rotor_speeds, clip_mask) -> None:
        """Row ``r``'s columns: the numbers in one compiled call (:func:`_fill_numbers`), the angles
        and ``Omega_d`` here (CPython's ``math``: ``math.hypot`` is not the C library's)."""
        L = self.row
        _fill_numbers(r, float(t), np.asarray(x, dtype=float), ref, o.buffer,
                      np.asarray(rotor_speeds, dtype=float), int(clip_mask), self._cols)  # fmt: skip
        r[L.theta_v] = math.degrees(theta_v_of(R))
        r[L.psi] = math.degrees(math.atan2(R[1, 0], R[0, 0]))
        r[L.theta_n] = math.degrees(theta_n_of(ref, self.g))
        r[L.theta_c] = math.degrees(o.theta_c)
        r[L.Omega_d] = float(self.traj.Omega_d(t))

    @property
    def t_last(self) -> float:
        """Trajectory time of the last row [s] (0 before the first)."""
        return float(self.rows[self.nrow - 1, self.row.t]) if self.nrow else 0.0

    def record(
        self,
        status: str,
        reason: str,
        t_end: float,
        *,
        steps: int,
        controller_steps: int,
        clip_steps: int = 0,
        clip_count: int = 0,
        projection_clamps: int = 0,
        wall_s: float = 0.0,
        meta: dict | None = None,
    ) -> FlightRecord:
        self.fill_rows()
        return FlightRecord(
            status=status,
            reason=reason,
            t_end=t_end,
            columns=list(self.row.names),
            rows=self.rows[: self.nrow],
            max_theta_c=self.max_theta_c,
            steps=steps,
            controller_steps=controller_steps,
            clip_steps=clip_steps,
            clip_count=clip_count,
            projection_clamps=projection_clamps,
            wall_s=wall_s,
            meta=dict(meta or {}),
        )


def _interp(t, y, at):
    if len(t) == 0 or at < t[0] or at > t[-1]:
        return None
    return float(np.interp(at, t, y))


def _stat(mask, y, fn):
    return float(fn(y[mask])) if np.any(mask) else None


def summarize(sc, rec: FlightRecord) -> dict:
    """The flight's summary (``summary.json``).

    Every flight: status, tracking error after 5 s, the cone, counters. The paper's
    own metrics (``theta_v`` and ``theta_n`` at 21 s, mean ``theta_v`` over 30-40 s)
    only for scenarios that say ``paper_metrics: true`` (Simulations A and B).
    """
    c = rec.as_columns()
    t = c["t"]
    after5 = t >= 5.0
    windows = (
        windows_above(
            sc.build_trajectory(), infeasibility_level(sc.vehicle.theta_M, sc.gains.eps), max(rec.t_end, 1e-3), sc.g
        )
        if rec.t_end > 0
        else []
    )
    out = {"scenario": sc.name, "status": rec.status, "reason": rec.reason, "t_end_s": rec.t_end, "planner": sc.planner}
    out.update(rec.meta)
    out.update(
        {
            "max_ex_after_5s_m": _stat(after5, c["ex_norm"], np.max),
            "rms_ex_after_5s_m": _stat(after5, c["ex_norm"], lambda a: np.sqrt(np.mean(a**2))),
            "peak_theta_v_after_5s_deg": _stat(after5, c["theta_v_deg"], np.max),
            "max_theta_c_deg": math.degrees(rec.max_theta_c),
            "theta_M_deg": math.degrees(sc.vehicle.theta_M),
            "infeasible_windows_s": windows,
        }
    )
    if sc.paper_metrics:
        late = (t >= 30.0) & (t <= 40.0)
        out.update(
            {
                "theta_v_at_21s_deg": _interp(t, c["theta_v_deg"], 21.0),
                "theta_n_at_21s_deg": _interp(t, c["theta_n_deg"], 21.0),
                "mean_theta_v_30_40s_deg": _stat(late, c["theta_v_deg"], np.mean),
            }
        )
    out.update(
        {
            "rotor_clip_steps": rec.clip_steps,
            "rotor_clip_count": rec.clip_count,
            "projection_clamps": rec.projection_clamps,
            "steps": rec.steps,
            "controller_steps": rec.controller_steps,
            "wall_s": rec.wall_s,
            "steps_per_s": rec.steps / rec.wall_s if rec.wall_s > 0 else None,
        }
    )
    return out


def write_outputs(sc, rec: FlightRecord, out_dir, figures: bool = True) -> tuple[dict, list, list]:
    """Write ``timeseries.csv``, ``summary.json`` and ``figures/*.png``; returns
    ``(summary, written paths, skipped figures)``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    csv = out / "timeseries.csv"
    np.savetxt(csv, rec.rows, delimiter=",", header=",".join(rec.columns), comments="", fmt="%.9g")
    written.append(csv)
    summary = summarize(sc, rec)
    skipped = []
    if figures:
        from .figures import paper_figures

        tilted = sc.vehicle.theta_M > 0
        figs, skipped = paper_figures(
            rec.as_columns(),
            out / "figures",
            theta_M_deg=math.degrees(sc.vehicle.theta_M) if tilted else None,
            title=sc.name,
            # a coplanar vehicle can track no tilt at all: its "window" is the whole flight, not worth a shade
            windows=summary.get("infeasible_windows_s") if tilted else None,
            theta_b_deg=math.degrees(infeasibility_level(sc.vehicle.theta_M, sc.gains.eps)) if tilted else None,
        )
        written.extend(figs)
        summary["figures_skipped"] = [f"{a}: {b}" for a, b in skipped]
    js = out / "summary.json"
    js.write_text(json.dumps(summary, indent=2) + "\n")
    written.append(js)
    return summary, written, skipped
