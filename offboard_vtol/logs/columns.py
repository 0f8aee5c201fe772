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
        # every series on the log time: the vehicle's (the daemon's flight.mcap, vtol-sim's run.mcap);
        # the internals' own ``t`` restarts at the trajectory and would run back in time
        for topic, _s, log_ns, _p, o in read_mcap(path, rep):
            t = log_ns * 1e-9
            if topic == "/control/internals":
                for k, key in (("e_x", "e_x"), ("f_c", "f_c"), ("omega_p", "omega_p")):
                    for i, ax in enumerate("xyz"):
                        if o.get(key) and o[key][i] is not None:
                            put(f"{k}_{ax}", t, o[key][i])
                for k in ("theta_c", "theta_n"):
                    if o.get(k) is not None:
                        put(f"{k}_deg", t, math.degrees(o[k]))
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
        _tlog_columns(path, rep, put)
        note = "tlog"
    elif kind == "ulog":
        topics = ("vehicle_local_position", "vehicle_attitude", "vehicle_rates_setpoint",
                  "vehicle_local_position_groundtruth", "vehicle_attitude_groundtruth")  # fmt: skip
        for ur in ulog_records(path, rep, topics):
            if ur.multi_id != 0:
                continue
            f, t = ur.fields, ur.timestamp * 1e-6
            true = "_true" if ur.topic.endswith("_groundtruth") else ""
            if ur.topic.startswith("vehicle_local_position"):
                p = frames.enu_from_ned([f["x"], f["y"], f["z"]])
                put(f"x{true}", t, p[0])
                put(f"y{true}", t, p[1])
                put(f"z{true}", t, p[2])
            elif ur.topic.startswith("vehicle_attitude"):
                th, psi = _angles(frames.R_enu_flu_from_q_ned_frd([f[f"q[{k}]"] for k in range(4)]))
                put(f"theta_v{true}_deg", t, th)
                put(f"psi{true}_deg", t, psi)
            elif ur.topic == "vehicle_rates_setpoint":  # PX4's rate setpoint, not the planner's omega_p
                w = frames.flu_from_frd([f["roll"], f["pitch"], f["yaw"]])
                put("rate_sp_x", t, w[0])
                put("rate_sp_y", t, w[1])
                put("rate_sp_z", t, w[2])
        note = "ulog"
    # resample every series onto the time base of the first attitude or position series
    base_name = next((n for n in ("theta_v_deg", "x") if n in cols), None)
    if base_name is None:
        return {}, rep, note
    t = np.array([a for a, _ in cols[base_name]])
    out = {"t": t - t[0]}
    for name, series in cols.items():
        ts = np.array([a for a, _ in series])
        vs = np.array([np.nan if b is None else b for _, b in series], dtype=float)
        order = np.argsort(ts, kind="stable")
        out[name] = np.interp(t, ts[order], vs[order]) if len(ts) > 1 else np.full(len(t), vs[0] if len(vs) else np.nan)
    if all(k in out for k in ("x", "x_d")) and "e_x_x" not in out:
        for ax in "xyz":
            out[f"e_x_{ax}"] = out[ax] - out[f"{ax}_d"]
    return out, rep, note


def message_time(msg, t_record: float) -> float:
    """The message's own time [s]: ``time_usec`` or ``time_boot_ms`` (the sender's clock) where the
    message has one, else the recorder's ``t_record``."""
    if hasattr(msg, "time_usec"):
        return msg.time_usec * 1e-6
    if hasattr(msg, "time_boot_ms"):
        return msg.time_boot_ms * 1e-3
    return t_record


GCS_LIKE = (6, 18, 26, 27)  # MAV_TYPE: GCS, onboard controller, gimbal, ADS-B: not the vehicle


def _tlog_columns(path, rep, put) -> None:
    """One vehicle's series from a tlog, on the vehicle's own clock (each message's ``time_boot_ms``
    or ``time_usec``; the record time only for messages without one): the first autopilot heartbeat
    picks the system and component; its state from ODOMETRY, ATTITUDE_QUATERNION or, without a
    quaternion (ArduPilot's ATTITUDE), the Euler angles; its position from ODOMETRY,
    LOCAL_POSITION_NED or, without one, GLOBAL_POSITION_INT around the first fix; the rates of the
    SET_ATTITUDE_TARGET sent to it that it uses (the ones not ignored by the type_mask)."""
    who: tuple[int, int] | None = None
    have_quat = have_local = False
    first_fix: dict = {}
    for t_rec, msg in read_tlog(path, rep):
        name = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if name == "GLOBAL_POSITION_INT" and src not in first_fix:  # "around the first fix", as tlog2mcap
            first_fix[src] = (msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3)
        if who is None:
            if name == "HEARTBEAT" and msg.autopilot != 8 and msg.type not in GCS_LIKE:
                who = src
            continue
        if name == "SET_ATTITUDE_TARGET":
            if msg.target_system != who[0]:
                continue
            t = msg.time_boot_ms * 1e-3  # the time of the sample it answers
            w = frames.flu_from_frd([msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate])
            for i, (ax, bit) in enumerate(zip("xyz", (1, 2, 4))):
                if not msg.type_mask & bit:
                    put(f"omega_p_{ax}", t, w[i] if bit != 4 else w[2])
            continue
        if src != who:
            continue
        t = message_time(msg, t_rec)
        if name in ("ODOMETRY", "ATTITUDE_QUATERNION"):
            q = list(msg.q) if name == "ODOMETRY" else [msg.q1, msg.q2, msg.q3, msg.q4]
            if not all(math.isfinite(a) for a in q) or np.linalg.norm(q) < 0.5:
                continue
            have_quat = True
            th, psi = _angles(frames.R_enu_flu_from_q_ned_frd(q))
            put("theta_v_deg", t, th)
            put("psi_deg", t, psi)
        elif name == "ATTITUDE" and not have_quat:
            th, psi = _angles(
                frames.R_enu_flu_from_q_ned_frd(frames.quat_ned_frd_from_euler(msg.roll, msg.pitch, msg.yaw))
            )
            put("theta_v_deg", t, th)
            put("psi_deg", t, psi)
        if name in ("ODOMETRY", "LOCAL_POSITION_NED"):
            have_local = True
            p = frames.enu_from_ned([msg.x, msg.y, msg.z])
        elif name == "GLOBAL_POSITION_INT" and not have_local:
            p = frames.enu_from_geodetic(first_fix[src], msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3)
        else:
            continue
        put("x", t, p[0])
        put("y", t, p[1])
        put("z", t, p[2])
