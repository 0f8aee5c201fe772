"""SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT in OFFBOARD, as PX4 v1.15 flies them.

The decoder against every type_mask (4096 of them, both local frames), PX4's NaN rules of the
position controller for every combination of position / velocity / acceleration per axis
group, and flights in lockstep (simulated time) of what MAVSDK's offboard plugin sends:
``set_position_ned``, ``set_velocity_ned``, ``set_acceleration_ned``, ``set_velocity_body``,
``set_position_velocity_acceleration_ned``, ``set_position_global``, and refusals.
"""

import itertools
import math

import numpy as np
import pytest

from offboard_vtol.link import frames
from offboard_vtol.link.dialect import mavlink as mv
from sim_bridge.autopilot.position_target import IGNORE_BITS, decode_global_int, decode_local_ned
from sim_bridge.earth import geodetic_from_ned
from sim_bridge.lockstep import Lockstep
from sim_bridge.px4_position import Px4PositionControl, setpoint_valid
from tests.sim.test_autopilot import OFFBOARD, POSCTL, VEH
from tests.support.gcs import Gcs

X, Y, Z, VX, VY, VZ, AX, AY, AZ, FORCE, YAW, YAW_RATE = IGNORE_BITS
POS, VEL, ACC = X | Y | Z, VX | VY | VZ, AX | AY | AZ
# MAVSDK 4's offboard plugin (offboard_impl.cpp): what each call leaves unignored
MAVSDK_POSITION_NED = VEL | ACC | YAW_RATE
MAVSDK_VELOCITY_NED = POS | ACC | YAW_RATE
MAVSDK_ACCELERATION_NED = POS | VEL | YAW_RATE
MAVSDK_VELOCITY_BODY = POS | ACC | YAW
MAVSDK_PVA_NED = YAW_RATE


def local(mask, pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0), yaw=0.0, yaw_rate=0.0, frame=1):
    return mv.MAVLink_set_position_target_local_ned_message(0, 1, 1, frame, mask, *pos, *vel, *acc, yaw, yaw_rate)


def global_int(mask, lat, lon, alt, frame=mv.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, vel=(0.0, 0.0, 0.0), yaw=0.0):
    return mv.MAVLink_set_position_target_global_int_message(
        0, 1, 1, frame, mask, int(round(lat * 1e7)), int(round(lon * 1e7)), alt, *vel, 0.0, 0.0, 0.0, yaw, 0.0
    )


# ---------------------------------------------------------------------- the decoder, every type_mask
def _expected(mask):
    """PX4's rules written out: a component is given unless its bit is set; refused with FORCE and an
    acceleration, with nothing given, or with an axis (or x/y pair) the position controller rejects."""
    given = [not mask & b for b in IGNORE_BITS[:9]]
    p, v, a = given[0:3], given[3:6], given[6:9]
    if any(a) and mask & FORCE:
        return "force"
    if not any(given):
        return "invalid"
    if not all(p[i] or v[i] or a[i] for i in range(3)) or p[0] != p[1] or v[0] != v[1] or a[0] != a[1]:
        return "pairs"
    return given


def test_local_ned_every_type_mask():
    for mask in range(4096):
        _check_local(mask)


def _check_local(mask):
    R = frames.R_ned_frd_from_R_enu_flu(np.eye(3))
    ts, why = decode_local_ned(local(mask, (1, 2, 3), (4, 5, 6), (7, 8, 9), 0.5, 0.25), R)
    exp = _expected(mask)
    if isinstance(exp, str):
        assert ts is None and why is not None
        assert {"force": "force not supported", "invalid": "invalid", "pairs": "every axis"}[exp] in why
        return
    assert why is None
    got = np.concatenate([ts.pos, ts.vel, ts.acc])
    for i, (g, e) in enumerate(zip(got, exp)):
        assert (g == i + 1) if e else math.isnan(g), (mask, i)
    assert (ts.yaw == 0.5) != bool(mask & YAW) and (ts.yawspeed == 0.25) != bool(mask & YAW_RATE)
    assert ts.controls == (any(exp[0:3]), any(exp[3:6]), any(exp[6:9]))


def test_body_ned_rotates_velocity_by_yaw_and_acceleration_by_attitude():
    for mask in range(4096):
        _check_body(mask)


def _check_body(mask):
    yaw_ned, roll = 0.7, 0.2
    R = frames.R_ned_frd_from_R_enu_flu(
        frames.R_enu_flu_from_q_ned_frd(frames.quat_ned_frd_from_euler(roll, 0, yaw_ned))
    )
    ts, why = decode_local_ned(local(mask, (1, 2, 3), (1.0, 0.5, -0.2), (0.3, -0.1, 0.2), frame=8), R)
    vel = not mask & VEL  # any velocity bit ignores the whole body velocity (PX4)
    acc = not mask & ACC
    if (acc and mask & FORCE) or not (vel or acc):
        assert ts is None and why
        return
    assert why is None and np.isnan(ts.pos).all()  # no position in the body frame
    if vel:
        c, s = math.cos(yaw_ned), math.sin(yaw_ned)
        np.testing.assert_allclose(ts.vel, [c * 1.0 - s * 0.5, s * 1.0 + c * 0.5, -0.2], atol=1e-12)
    else:
        assert np.isnan(ts.vel).all()
    if acc:
        np.testing.assert_allclose(ts.acc, R @ [0.3, -0.1, 0.2], atol=1e-12)
    else:
        assert np.isnan(ts.acc).all()


def test_local_frames_px4_does_not_take_are_refused():
    R = np.eye(3)
    for frame in (0, 3, 6, 7, 9, 11, 12, 20, 21):
        ts, why = decode_local_ned(local(MAVSDK_POSITION_NED, frame=frame), R)
        assert ts is None and f"coordinate frame {frame} unsupported" in why
    ts, why = decode_local_ned(local(MAVSDK_POSITION_NED, pos=(math.inf, 0, 0)), R)
    assert ts is None and "not finite" in why


def test_global_int_position_in_the_local_frame():
    home = (47.397742, 8.545594, 488.0)
    origin_ned = np.array([0.5, -0.3, 1.5])  # the local origin 1.5 m below home, as PX4's EKF

    def to_local(lat, lon, alt):
        from sim_bridge.earth import ned_from_geodetic

        return ned_from_geodetic(home, lat, lon, alt) - origin_ned

    target_world = np.array([10.0, -5.0, -3.0])  # NED from home
    lat, lon, alt = geodetic_from_ned(home, target_world)
    ts, why = decode_global_int(global_int(VEL | ACC | YAW_RATE, lat, lon, 3.0), to_local, home[2])
    assert why is None
    np.testing.assert_allclose(ts.pos, target_world - origin_ned, atol=0.02)  # 1e-7 deg of lat/lon
    ts, _ = decode_global_int(global_int(VEL | ACC | YAW_RATE, lat, lon, alt, mv.MAV_FRAME_GLOBAL_INT), to_local, 488)
    np.testing.assert_allclose(ts.pos, target_world - origin_ned, atol=0.02)
    ts, why = decode_global_int(
        global_int(VEL | ACC | YAW_RATE, lat, lon, 3.0, frame=mv.MAV_FRAME_LOCAL_NED), to_local, 488
    )
    assert ts is None and "invalid coordinate frame 1" in why
    # velocity only needs no position (and no frame)
    ts, why = decode_global_int(global_int(POS | ACC, 0, 0, 0, frame=99, vel=(1, 2, 3)), to_local, 488)
    assert why is None and np.isnan(ts.pos).all() and list(ts.vel) == [1, 2, 3]


# ---------------------------------------------------------------------- PX4's NaN rules, every combination
GROUP = {"p": (True, False, False), "v": (False, True, False), "a": (False, False, True),
         "pv": (True, True, False), "pa": (True, False, True), "va": (False, True, True),
         "pva": (True, True, True)}  # fmt: skip


@pytest.mark.parametrize("xy,z", list(itertools.product(GROUP, GROUP)))
def test_position_control_takes_each_axis_by_what_it_was_given(xy, z):
    """acc_sp per axis: position P loop + velocity feed-forward into the velocity PID, the velocity
    alone into the PID, the acceleration alone as it is, each feed-forward added (addIfNotNan)."""
    pos, vel = np.array([0.1, -0.2, -2.0]), np.array([0.3, 0.1, -0.1])
    sp = {"p": np.array([1.0, 1.5, -3.0]), "v": np.array([0.5, -0.5, 0.2]), "a": np.array([0.4, 0.2, -0.3])}
    given = [GROUP[xy]] * 2 + [GROUP[z]]
    p_sp, v_sp, a_sp = (
        np.array([sp[k][i] if given[i][j] else math.nan for i in range(3)]) for j, k in enumerate("pva")
    )
    assert setpoint_valid(p_sp, v_sp, a_sp)
    c = Px4PositionControl(1.0, 20.0)
    k = c.k
    thr = c.control_ned(pos, vel, p_sp, v_sp, a_sp, 0.004)
    assert thr is not None and np.all(np.isfinite(thr))
    Pp, Pv = [k.MPC_XY_P, k.MPC_XY_P, k.MPC_Z_P], [k.MPC_XY_VEL_P_ACC, k.MPC_XY_VEL_P_ACC, k.MPC_Z_VEL_P_ACC]
    exp = np.zeros(3)
    for i in range(3):
        gp, gv, ga = given[i]
        if gp or gv:
            v_cmd = (Pp[i] * (p_sp[i] - pos[i]) if gp else 0.0) + (v_sp[i] if gv else 0.0)
            if i == 2:
                v_cmd = min(max(v_cmd, -k.MPC_Z_VEL_MAX_UP), k.MPC_Z_VEL_MAX_DN)
            exp[i] = Pv[i] * (v_cmd - vel[i]) + (a_sp[i] if ga else 0.0)  # the first step: no I, no D
        else:
            exp[i] = a_sp[i]
    # the thrust direction and collective of PX4's _accelerationControl for that acceleration
    np.testing.assert_allclose(thr, c._acceleration_control(exp), atol=1e-12)
    assert np.all(np.isfinite(c.vel_int))


def test_invalid_setpoints_are_not_flown():
    c = Px4PositionControl(1.0, 20.0)
    n = math.nan
    assert (
        c.control_ned(np.zeros(3), np.zeros(3), np.array([1.0, n, n]), np.array([n, 1.0, n]), np.full(3, n), 0.01)
        is None
    )
    assert c.control_ned(np.zeros(3), np.zeros(3), np.array([1.0, 1.0, n]), np.full(3, n), np.full(3, n), 0.01) is None


# ---------------------------------------------------------------------- flights in lockstep
def offboard_with(g: Gcs, make, rate=50.0):
    """Stream ``make(gcs)`` at ``rate``, arm and enter OFFBOARD (as MAVSDK's offboard.start does)."""
    g.every(1.0 / rate, lambda gg: gg.send(make(gg)))
    g.pump(0.5)
    assert g.command(mv.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mv.MAV_RESULT_ACCEPTED
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mv.MAV_RESULT_ACCEPTED
    assert g.recv("HEARTBEAT", 2.0, lambda h: h.custom_mode == OFFBOARD) is not None


def lp(g):
    m = g.latest("LOCAL_POSITION_NED")
    return np.array([m.x, m.y, m.z]), np.array([m.vx, m.vy, m.vz])


def yaw_ned(g):
    return g.latest("ATTITUDE").yaw


def test_set_position_ned_takes_off_and_holds_position_and_yaw():
    g = Gcs(Lockstep(VEH))
    target = [1.0, -0.5, -2.0]
    offboard_with(g, lambda gg: local(MAVSDK_POSITION_NED, target, yaw=math.radians(30)))
    g.pump(12.0)
    p, v = lp(g)
    assert np.linalg.norm(p - target) < 0.05 and np.linalg.norm(v) < 0.05
    assert abs(math.degrees(yaw_ned(g)) - 30.0) < 1.0
    assert g.h.ap.counters["bad_setpoint"] == 0


def test_set_velocity_ned_flies_the_velocity():
    g = Gcs(Lockstep(VEH))
    state = {"v": (0.0, 0.0, -1.0)}  # climb at 1 m/s, then fly north-east level
    offboard_with(g, lambda gg: local(MAVSDK_VELOCITY_NED, vel=state["v"], yaw=0.0))
    g.pump(2.5)
    assert abs(lp(g)[1][2] + 1.0) < 0.05
    state["v"] = (1.0, 0.5, 0.0)
    g.pump(6.0)
    _, v = lp(g)
    np.testing.assert_allclose(v, [1.0, 0.5, 0.0], atol=0.05)


def test_velocity_xy_with_altitude_position():
    g = Gcs(Lockstep(VEH))
    offboard_with(g, lambda gg: local(X | Y | VZ | ACC | YAW_RATE, pos=(0, 0, -1.5), vel=(0.0, 0.8, 0.0)))
    g.pump(8.0)
    p, v = lp(g)
    assert abs(p[2] + 1.5) < 0.05 and abs(v[1] - 0.8) < 0.05 and abs(v[0]) < 0.05


def test_set_acceleration_ned_after_a_hover():
    g = Gcs(Lockstep(VEH))
    state = {"msg": local(MAVSDK_POSITION_NED, (0.0, 0.0, -2.0))}
    offboard_with(g, lambda gg: state["msg"])
    g.pump(8.0)
    _, v0 = lp(g)
    state["msg"] = local(MAVSDK_ACCELERATION_NED, acc=(0.5, 0.0, 0.0))  # open loop: 0.5 m/s^2 north
    g.pump(2.0)
    p, v = lp(g)
    assert 0.55 < v[0] - v0[0] < 1.0  # 0.5 m/s^2 for 2 s, less the attitude's lag and the plant's drag
    at = g.latest("ATTITUDE_TARGET")
    assert at.type_mask == 0 and frames.euler_ned_frd_from_R_enu_flu(frames.R_enu_flu_from_q_ned_frd(at.q))[1] < -0.03
    assert abs(v[2]) < 0.3  # the hover thrust holds the height roughly (no vertical loop)


def test_set_velocity_body_turns_with_the_heading():
    g = Gcs(Lockstep(VEH))
    state = {"msg": local(MAVSDK_POSITION_NED, (0.0, 0.0, -2.0), yaw=math.pi / 2)}  # nose east
    offboard_with(g, lambda gg: state["msg"])
    g.pump(8.0)
    state["msg"] = local(MAVSDK_VELOCITY_BODY, vel=(1.0, 0.0, 0.0), yaw_rate=0.0, frame=mv.MAV_FRAME_BODY_NED)
    g.pump(5.0)
    _, v = lp(g)
    np.testing.assert_allclose(v, [0.0, 1.0, 0.0], atol=0.06)  # forward = east


def _circle_error(mask) -> float:
    """Worst |p - p_d| over 5 s of the circle (r 1 m, 1 rad/s) after 10 s, setpoints at 50 Hz."""
    g = Gcs(Lockstep(VEH))
    r, w = 1.0, 1.0

    def pva(gg):
        t = gg.h.now()
        c, s = math.cos(w * t), math.sin(w * t)
        return local(mask, (r * c, r * s, -2.0), (-r * w * s, r * w * c, 0), (-r * w * w * c, -r * w * w * s, 0))

    offboard_with(g, pva)
    g.pump(10.0)
    worst = 0.0
    for _ in range(100):
        m = g.recv("LOCAL_POSITION_NED", 1.0)
        t = m.time_boot_ms * 1e-3
        worst = max(worst, math.dist((m.x, m.y, m.z), (r * math.cos(w * t), r * math.sin(w * t), -2.0)))
    return worst


def test_position_velocity_acceleration_tracks_a_circle_with_the_feed_forward():
    pva, p_only = _circle_error(MAVSDK_PVA_NED), _circle_error(MAVSDK_POSITION_NED)
    assert pva < 0.3  # PX4's structure with its default gains on the paper's hexacopter
    assert p_only > 2.5 * pva  # the velocity and acceleration feed-forwards are flown


def test_set_position_global_relative_altitude():
    h = Lockstep(VEH)
    g = Gcs(h)
    lat, lon, _ = geodetic_from_ned(h.ap.home, [3.0, 2.0, 0.0])
    offboard_with(g, lambda gg: global_int(VEL | ACC | YAW_RATE, lat, lon, 2.5))
    g.pump(12.0)
    gp = g.latest("GLOBAL_POSITION_INT")
    assert abs(gp.relative_alt / 1e3 - 2.5) < 0.05
    p, _ = lp(g)
    np.testing.assert_allclose(p[:2], [3.0, 2.0], atol=0.05)


def test_refused_setpoints_are_counted_said_and_no_proof_of_life():
    g = Gcs(Lockstep(VEH))
    g.every(0.02, lambda gg: gg.send(local(Y | VEL | ACC | YAW_RATE, (1, 0, -2))))  # x without y
    g.pump(1.0)
    assert g.command(mv.MAV_CMD_DO_SET_MODE, 1, 6, 0) == mv.MAV_RESULT_TEMPORARILY_REJECTED
    assert g.saw_text("Offboard setpoint rejected") and g.h.ap.counters["bad_setpoint"] >= 40
    assert "x and y in pairs" in "".join(g.statustexts)  # the whole reason, in MAVLink 2 chunks
    g.stop_periodic()
    g.every(0.02, lambda gg: gg.send(local(POS | VEL | FORCE | YAW_RATE, acc=(0, 0, 1))))
    g.pump(1.5)
    assert "force not supported" in "".join(g.statustexts)


def test_position_stream_loss_falls_back():
    g = Gcs(Lockstep(VEH))
    offboard_with(g, lambda gg: local(MAVSDK_POSITION_NED, (0.0, 0.0, -2.0)))
    g.pump(6.0)
    g.stop_periodic()
    hb = g.recv("HEARTBEAT", 5.0, lambda hh: hh.custom_mode != OFFBOARD)
    assert hb is not None and hb.custom_mode == POSCTL
    g.pump(3.0)
    assert abs(lp(g)[0][2] + 2.0) < 0.2  # Position holds it where it was
