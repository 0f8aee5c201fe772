"""PX4 ULog files into the project's ENU/FLU MCAP topics, streamed (bounded memory)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from ..link import frames
from .mcapfile import McapRecorder, quat_xyzw
from .report import ReadReport
from .ulogstream import UlogRecord, UlogStats, iter_ulog

__all__ = ["ulog_records", "ulog2mcap", "ULOG_TOPICS"]

ULOG_TOPICS = (
    "vehicle_attitude",
    "vehicle_local_position",
    "vehicle_attitude_setpoint",
    "vehicle_rates_setpoint",
    "actuator_outputs",
    "vehicle_thrust_setpoint",
    "vehicle_torque_setpoint",
    "vehicle_attitude_groundtruth",
    "vehicle_local_position_groundtruth",
)
"""The topics the log tools convert."""


def ulog_records(path, rep: ReadReport, topics: Iterable[str] | None = None) -> Iterator[UlogRecord]:
    """The data records of a ULog, one at a time (:func:`~offboard_vtol.logs.ulogstream.iter_ulog`);
    ``rep`` gets the counts, the bad messages and dropouts, and where and why reading stopped."""
    st = UlogStats()
    try:
        for r in iter_ulog(path, topics=topics, stats=st):
            if r.kind == "data":
                rep.records += 1
                yield r
    except OSError as e:
        st.stopped, st.offset = f"cannot read: {e.strerror or e}", 0
    finally:
        rep.bad += st.bad + st.dropouts
        if st.stopped:
            rep.stopped, rep.offset = st.stopped, st.offset


def _q(f: dict, name: str):
    q = [f.get(f"{name}[{k}]", math.nan) for k in range(4)]
    return q if np.all(np.isfinite(q)) and np.linalg.norm(q) > 0.5 else None


def ulog2mcap(src, dst) -> ReadReport:
    """PX4's attitude, local position, setpoints and actuator outputs as ENU topics, in one pass
    (the pose's position is the latest local position at or before each attitude sample)."""
    rep = ReadReport(str(src))
    rec = McapRecorder(
        dst,
        source=f"vtol-log ulog2mcap {Path(src).name}",
        extra_metadata={"log_time": "the ULog timestamp (PX4 boot time) [ns]"},
    )
    x = np.zeros(3)
    x_gt = np.zeros(3)
    try:
        for r in ulog_records(src, rep, ULOG_TOPICS):
            f, t_ns = r.fields, int(r.timestamp) * 1000
            if r.topic == "actuator_outputs":  # every instance: PX4 logs one per output driver
                n = int(f.get("noutputs", 16))
                out = [float(f[f"output[{k}]"]) for k in range(n) if f"output[{k}]" in f]
                topic = "/px4/actuator_outputs" + (f"/{r.multi_id}" if r.multi_id else "")
                rec.write(topic, "offboard_vtol.ActuatorOutputs", t_ns, {"output": out}, schema=_AO_SCHEMA)
                continue
            if r.multi_id != 0:
                continue
            if r.topic in ("vehicle_thrust_setpoint", "vehicle_torque_setpoint"):
                key = "thrust" if r.topic == "vehicle_thrust_setpoint" else "torque"
                xyz = frames.flu_from_frd([f.get(f"xyz[{k}]", math.nan) for k in range(3)])
                obj: dict = {f"{key}_flu": [float(a) if math.isfinite(a) else None for a in xyz]}
                rec.write(f"/px4/{key}_setpoint", f"offboard_vtol.{key.title()}Setpoint", t_ns, obj,
                          schema=_VEC_SCHEMAS[key])  # fmt: skip
                continue
            if r.topic == "vehicle_local_position_groundtruth":
                x_gt = frames.enu_from_ned([f["x"], f["y"], f["z"]])
                v = frames.enu_from_ned([f["vx"], f["vy"], f["vz"]])
                pv = {"position": [float(a) for a in x_gt], "velocity": [float(a) for a in v]}
                rec.write("/px4/groundtruth/local_position_enu", "offboard_vtol.PositionVelocity", t_ns, pv,
                          schema=_PV_SCHEMA)  # fmt: skip
                continue
            if r.topic == "vehicle_attitude_groundtruth":  # SIH logs: the simulator's truth
                q = _q(f, "q")
                if q is not None:
                    rec.pose("/px4/groundtruth/pose", t_ns, x_gt, frames.R_enu_flu_from_q_ned_frd(q))
                continue
            if r.topic == "vehicle_local_position":
                x = frames.enu_from_ned([f["x"], f["y"], f["z"]])
                v = frames.enu_from_ned([f["vx"], f["vy"], f["vz"]])
                pv = {"position": [float(a) for a in x], "velocity": [float(a) for a in v]}
                rec.write("/px4/local_position_enu", "offboard_vtol.PositionVelocity", t_ns, pv, schema=_PV_SCHEMA)
            elif r.topic == "vehicle_attitude":
                q = _q(f, "q")
                if q is not None:
                    rec.vehicle(t_ns, x, frames.R_enu_flu_from_q_ned_frd(q))
            elif r.topic == "vehicle_attitude_setpoint":
                tb = [float(f.get(f"thrust_body[{k}]", 0.0)) for k in range(3)]
                obj = {"thrust_body_flu": [float(a) for a in frames.flu_from_frd(tb)]}
                q_d = _q(f, "q_d")
                if q_d is not None:
                    obj["q_enu_flu"] = quat_xyzw(frames.R_enu_flu_from_q_ned_frd(q_d))
                rec.write("/px4/attitude_setpoint", "offboard_vtol.AttitudeSetpoint", t_ns, obj, schema=_SP_SCHEMA)
            elif r.topic == "vehicle_rates_setpoint":
                w = frames.flu_from_frd([f["roll"], f["pitch"], f["yaw"]])
                obj = {"omega_flu": [float(a) if math.isfinite(a) else None for a in w]}
                rec.write("/px4/rates_setpoint", "offboard_vtol.RatesSetpoint", t_ns, obj, schema=_RS_SCHEMA)
    finally:
        rec.close()
        rep.written = rec.messages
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
_VEC_SCHEMAS = {
    k: {"title": f"offboard_vtol.{k.title()}Setpoint", "type": "object", "properties": {f"{k}_flu": {"type": "array"}}}
    for k in ("thrust", "torque")
}
_AO_SCHEMA = {"title": "offboard_vtol.ActuatorOutputs", "type": "object", "properties": {"output": {"type": "array"}}}
