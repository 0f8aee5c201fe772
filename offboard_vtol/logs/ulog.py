"""PX4 ULog files (through pyulog) into the project's ENU/FLU MCAP topics."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..link import frames
from .mcapfile import McapRecorder, quat_xyzw
from .report import LogError, ReadReport

__all__ = ["open_ulog", "ulog2mcap"]


def open_ulog(path, rep: ReadReport):
    try:
        from pyulog import ULog
    except ImportError:
        raise LogError("pyulog is not installed (pip install pyulog)") from None
    try:
        return ULog(str(path))
    except Exception as e:
        rep.stopped, rep.offset = f"not a readable ULog: {type(e).__name__}: {e}", 0
        return None


def ulog2mcap(src, dst) -> ReadReport:
    """PX4's attitude, local position, setpoints and actuator outputs as ENU topics."""
    rep = ReadReport(str(src))
    ulog = open_ulog(src, rep)
    rec = McapRecorder(
        dst,
        source=f"vtol-log ulog2mcap {Path(src).name}",
        extra_metadata={"log_time": "the ULog timestamp (PX4 boot time) [ns]"},
    )
    try:
        if ulog is None:
            return rep
        if ulog.dropouts:
            rep.bad += len(ulog.dropouts)
        ds = {d.name: d for d in ulog.data_list if d.multi_id == 0}
        att, lpos = ds.get("vehicle_attitude"), ds.get("vehicle_local_position")
        if att is not None:
            pos_t = lpos.data["timestamp"] if lpos is not None else None
            for i, t_us in enumerate(att.data["timestamp"]):
                q = [att.data[f"q[{k}]"][i] for k in range(4)]
                if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 0.5:
                    continue
                R = frames.R_enu_flu_from_q_ned_frd(q)
                if lpos is not None and pos_t is not None and len(pos_t):
                    j = min(max(int(np.searchsorted(pos_t, t_us)), 0), len(pos_t) - 1)
                    x = frames.enu_from_ned([lpos.data["x"][j], lpos.data["y"][j], lpos.data["z"][j]])
                else:
                    x = np.zeros(3)
                rec.vehicle(int(t_us) * 1000, x, R)
                rep.records += 1
        if lpos is not None:
            for i, t_us in enumerate(lpos.data["timestamp"]):
                p = frames.enu_from_ned([lpos.data["x"][i], lpos.data["y"][i], lpos.data["z"][i]])
                v = frames.enu_from_ned([lpos.data["vx"][i], lpos.data["vy"][i], lpos.data["vz"][i]])
                rec.write(
                    "/px4/local_position_enu",
                    "offboard_vtol.PositionVelocity",
                    int(t_us) * 1000,
                    {"position": [float(a) for a in p], "velocity": [float(a) for a in v]},
                    schema=_PV_SCHEMA,
                )
                rep.records += 1
        sp = ds.get("vehicle_attitude_setpoint")
        if sp is not None:
            for i, t_us in enumerate(sp.data["timestamp"]):
                q_d = [sp.data[f"q_d[{k}]"][i] for k in range(4)] if "q_d[0]" in sp.data else None
                tb = [sp.data.get(f"thrust_body[{k}]", np.zeros(len(sp.data["timestamp"])))[i] for k in range(3)]
                obj: dict = {"thrust_body_flu": [float(a) for a in frames.flu_from_frd(tb)]}
                if q_d is not None and np.all(np.isfinite(q_d)) and np.linalg.norm(q_d) > 0.5:
                    obj["q_enu_flu"] = quat_xyzw(frames.R_enu_flu_from_q_ned_frd(q_d))
                rec.write(
                    "/px4/attitude_setpoint", "offboard_vtol.AttitudeSetpoint", int(t_us) * 1000, obj, schema=_SP_SCHEMA
                )
                rep.records += 1
        rs = ds.get("vehicle_rates_setpoint")
        if rs is not None:
            for i, t_us in enumerate(rs.data["timestamp"]):
                w = frames.flu_from_frd([rs.data["roll"][i], rs.data["pitch"][i], rs.data["yaw"][i]])
                rec.write(
                    "/px4/rates_setpoint",
                    "offboard_vtol.RatesSetpoint",
                    int(t_us) * 1000,
                    {"omega_flu": [float(a) if math.isfinite(a) else None for a in w]},
                    schema=_RS_SCHEMA,
                )
                rep.records += 1
        ao = ds.get("actuator_outputs")
        if ao is not None:
            n = int(np.max(ao.data["noutputs"])) if "noutputs" in ao.data else 16
            for i, t_us in enumerate(ao.data["timestamp"]):
                rec.write(
                    "/px4/actuator_outputs",
                    "offboard_vtol.ActuatorOutputs",
                    int(t_us) * 1000,
                    {"output": [float(ao.data[f"output[{k}]"][i]) for k in range(n) if f"output[{k}]" in ao.data]},
                    schema=_AO_SCHEMA,
                )
                rep.records += 1
    finally:
        rec.close()
    return rep


_PV_SCHEMA = {
    "title": "offboard_vtol.PositionVelocity",
    "type": "object",
    "properties": {"position": {"type": "array"}, "velocity": {"type": "array"}},
}
_SP_SCHEMA = {
    "title": "offboard_vtol.AttitudeSetpoint",
    "type": "object",
    "properties": {"q_enu_flu": {"type": "object"}, "thrust_body_flu": {"type": "array"}},
}
_RS_SCHEMA = {"title": "offboard_vtol.RatesSetpoint", "type": "object", "properties": {"omega_flu": {"type": "array"}}}
_AO_SCHEMA = {"title": "offboard_vtol.ActuatorOutputs", "type": "object", "properties": {"output": {"type": "array"}}}
