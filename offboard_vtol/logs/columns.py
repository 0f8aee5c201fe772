"""Time series by the names of ``timeseries.csv`` from any log the project reads (for ``vtol-log plot``)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..law.geometry import quat_wxyz_to_matrix
from ..link import frames
from .mcapfile import read_mcap
from .report import ReadReport, kind_of
from .tlog import read_tlog
from .ulog import ulog_records

__all__ = ["log_columns"]


def _angles(R) -> tuple[float, float]:
    return (math.degrees(math.atan2(math.hypot(R[0, 2], R[1, 2]), R[2, 2])), math.degrees(math.atan2(R[1, 0], R[0, 0])))


def _quat_R(q):
    return quat_wxyz_to_matrix(np.array([q["w"], q["x"], q["y"], q["z"]], dtype=float))


def log_columns(path) -> tuple[dict, ReadReport, str]:
    """Time series by the names of ``timeseries.csv`` from any log; returns ``(columns, report, note)``."""
    kind = kind_of(path)
    rep = ReadReport(str(path))
    if kind == "csv":
        try:
            Path(path).read_text()
        except UnicodeDecodeError:
            rep.stopped, rep.offset = "not a text file", 0
            return {}, rep, ""
        with open(path, newline="") as fh:
            r = csv.reader(fh)
            try:
                header = next(r)
            except StopIteration:
                rep.stopped, rep.offset = "empty file", 0
                return {}, rep, ""
            rows = []
            for row in r:
                try:
                    rows.append([float(x) if x != "" else math.nan for x in row])
                except ValueError:
                    rep.stopped, rep.offset = f"not a number in row {len(rows) + 2}", None
                    break
        a = np.array(rows) if rows else np.zeros((0, len(header)))
        rep.records = len(rows)
        if a.ndim != 2 or a.shape[1] != len(header):
            rep.stopped = "rows of unequal length"
            return {}, rep, ""
        return {h: a[:, i] for i, h in enumerate(header)}, rep, "timeseries"
    cols: dict[str, list] = {}

    def put(name, t, v):
        cols.setdefault(name, []).append((t, v))

    note = ""
    if kind == "mcap":
        for topic, _s, log_ns, _p, o in read_mcap(path, rep):
            t = log_ns * 1e-9
            if topic == "/control/internals":
                t = o.get("t", t)
                for k, key in (("e_x", "e_x"), ("f_c", "f_c"), ("omega_p", "omega_p")):
                    for i, ax in enumerate("xyz"):
                        if o.get(key) and o[key][i] is not None:
                            put(f"{k}_{ax}", t, o[key][i])
                for k in ("theta_c", "theta_n"):
                    if o.get(k) is not None:
                        put(f"{k}_deg", t, math.degrees(o[k]))
                put("t_internals", t, t)
            elif topic == "/vehicle/pose":
                p, q = o["pose"]["position"], o["pose"]["orientation"]
                th, psi = _angles(_quat_R(q))
                put("x", t, p["x"])
                put("y", t, p["y"])
                put("z", t, p["z"])
                put("theta_v_deg", t, th)
                put("psi_deg", t, psi)
            elif topic == "/reference/pose":
                p = o["pose"]["position"]
                put("x_d", t, p["x"])
                put("y_d", t, p["y"])
                put("z_d", t, p["z"])
        note = "mcap"
    elif kind == "tlog":
        for t, msg in read_tlog(path, rep):
            name = msg.get_type()
            if name == "LOCAL_POSITION_NED":
                p = frames.enu_from_ned([msg.x, msg.y, msg.z])
                put("x", t, p[0])
                put("y", t, p[1])
                put("z", t, p[2])
            elif name == "ATTITUDE_QUATERNION":
                th, psi = _angles(frames.R_enu_flu_from_q_ned_frd([msg.q1, msg.q2, msg.q3, msg.q4]))
                put("theta_v_deg", t, th)
                put("psi_deg", t, psi)
            elif name == "SET_ATTITUDE_TARGET" and not msg.type_mask & 1:
                w = frames.flu_from_frd([msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate])
                put("omega_p_x", t, w[0])
                put("omega_p_y", t, w[1])
                put("omega_p_z", t, w[2])
        note = "tlog"
    elif kind == "ulog":
        for ur in ulog_records(path, rep, ("vehicle_local_position", "vehicle_attitude", "vehicle_rates_setpoint")):
            if ur.multi_id != 0:
                continue
            f, t = ur.fields, ur.timestamp * 1e-6
            if ur.topic == "vehicle_local_position":
                p = frames.enu_from_ned([f["x"], f["y"], f["z"]])
                put("x", t, p[0])
                put("y", t, p[1])
                put("z", t, p[2])
            elif ur.topic == "vehicle_attitude":
                th, psi = _angles(frames.R_enu_flu_from_q_ned_frd([f[f"q[{k}]"] for k in range(4)]))
                put("theta_v_deg", t, th)
                put("psi_deg", t, psi)
            elif ur.topic == "vehicle_rates_setpoint":
                w = frames.flu_from_frd([f["roll"], f["pitch"], f["yaw"]])
                put("omega_p_x", t, w[0])
                put("omega_p_y", t, w[1])
                put("omega_p_z", t, w[2])
        note = "ulog"
    # resample every series onto the time base of the first attitude or position series
    base_name = next((n for n in ("t_internals", "theta_v_deg", "x") if n in cols), None)
    if base_name is None:
        return {}, rep, note
    t = np.array([a for a, _ in cols[base_name]])
    out = {"t": t - (0.0 if base_name == "t_internals" else t[0])}
    for name, series in cols.items():
        if name == "t_internals":
            continue
        ts = np.array([a for a, _ in series])
        vs = np.array([np.nan if b is None else b for _, b in series], dtype=float)
        order = np.argsort(ts, kind="stable")
        out[name] = np.interp(t, ts[order], vs[order]) if len(ts) > 1 else np.full(len(t), vs[0] if len(vs) else np.nan)
    if all(k in out for k in ("x", "x_d")) and "e_x_x" not in out:
        for ax in "xyz":
            out[f"e_x_{ax}"] = out[ax] - out[f"{ax}_d"]
    return out, rep, note
