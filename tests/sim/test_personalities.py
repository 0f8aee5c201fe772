"""The autopilot personalities: PX4's custom_mode and base_mode, ArduCopter's mode numbers, parameter encodings."""

import math

import pytest
from pymavlink import mavutil

from offboard_vtol.config import load_vehicle
from offboard_vtol.vehicle import RotorGeometry
from sim_bridge.autopilot import ARDUCOPTER, PX4, px4
from sim_bridge.autopilot.modes import Mode
from sim_bridge.autopilot.params import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32, decode_param, encode_param
from tests.conftest import CONFIGS

# computed from the px4_custom_mode union (main << 16 | sub << 24)
PX4_TABLE = {
    Mode.POSCTL: 196608,
    Mode.TAKEOFF: 33816576,
    Mode.HOLD: 50593792,
    Mode.LAND: 100925440,
    Mode.OFFBOARD: 393216,
}


@pytest.mark.parametrize("mode,value", PX4_TABLE.items())
def test_custom_mode_matches_px4(mode, value):
    assert px4.custom_mode(mode) == value and PX4.custom_mode(mode) == value
    main, sub = (value >> 16) & 0xFF, (value >> 24) & 0xFF
    assert px4.decode_custom_mode(main, sub) is mode
    assert PX4.requested_mode(1, main, sub) is mode
    assert PX4.requested_mode(*PX4.set_mode_params(value, 1)) is mode  # SET_MODE is the same request


def test_pymavlink_decodes_our_modes():
    names = {
        Mode.POSCTL: "POSCTL",
        Mode.TAKEOFF: "TAKEOFF",
        Mode.HOLD: "LOITER",
        Mode.LAND: "LAND",
        Mode.OFFBOARD: "OFFBOARD",
    }
    for mode, name in names.items():
        assert mavutil.interpret_px4_mode(px4.base_mode(mode, False), px4.custom_mode(mode)) == name


def test_unknown_modes_and_base_mode_bits():
    assert px4.decode_custom_mode(4, 8) is None  # AUTO.FOLLOW_TARGET: not flown here
    assert px4.decode_custom_mode(4, 4) is Mode.MISSION and px4.decode_custom_mode(4, 5) is Mode.RTL
    assert px4.decode_custom_mode(1, 0) is None  # MANUAL
    assert px4.base_mode(Mode.HOLD, True) & 128 and px4.base_mode(Mode.HOLD, True) & 1
    assert not px4.base_mode(Mode.OFFBOARD, False) & 128


@pytest.mark.parametrize(
    "mode,number",
    [(Mode.STABILIZE, 0), (Mode.OFFBOARD, 4), (Mode.HOLD, 5), (Mode.LAND, 9), (Mode.POSCTL, 16), (Mode.TAKEOFF, 4)],
)
def test_arducopter_mode_numbers_as_pymavlink_names_them(mode, number):
    """GIVEN ArduCopter's mode numbers WHEN our heartbeat encodes a mode THEN pymavlink's Copter map names it."""
    assert ARDUCOPTER.custom_mode(mode) == number
    name = {0: "STABILIZE", 4: "GUIDED", 5: "LOITER", 9: "LAND", 16: "POSHOLD"}[number]
    assert mavutil.mode_mapping_acm[number] == name and ARDUCOPTER.label(mode) == name
    if mode is not Mode.TAKEOFF:  # a take-off is flown inside GUIDED
        assert ARDUCOPTER.requested_mode(1, number, 0) is mode
    assert ARDUCOPTER.base_mode(mode, True) & 128 and ARDUCOPTER.base_mode(mode, False) & 1
    assert bool(ARDUCOPTER.base_mode(mode, False) & 8) == (number == 4)  # GUIDED_ENABLED only in GUIDED


def test_arducopter_refuses_what_it_does_not_fly():
    assert ARDUCOPTER.requested_mode(1, 1, 0) is None  # ACRO: not flown here
    assert ARDUCOPTER.requested_mode(1, 3, 0) is Mode.MISSION  # AUTO
    assert ARDUCOPTER.requested_mode(1, 6, 0) is Mode.RTL  # RTL
    assert ARDUCOPTER.requested_mode(1, 2, 0) is None  # ALT_HOLD: not flown here
    assert ARDUCOPTER.refused == 4 and PX4.refused == 1  # FAILED, TEMPORARILY_REJECTED


def test_bytewise_int32_parameters():
    for v in (0, 1, 5, -1, 2**31 - 1, 13):
        f = encode_param(v, MAV_PARAM_TYPE_INT32)
        assert decode_param(f, MAV_PARAM_TYPE_INT32) == v
        # ArduPilot: a C cast both ways
        assert encode_param(v, MAV_PARAM_TYPE_INT32, bytewise=False) == float(v)
        assert decode_param(float(v), MAV_PARAM_TYPE_INT32, bytewise=False) == float(v)
    # 1 as int32 bytes is a denormal float, not 1.0 (PX4's bytewise encoding)
    assert encode_param(1, MAV_PARAM_TYPE_INT32) != 1.0
    assert encode_param(2.5, MAV_PARAM_TYPE_REAL32) == 2.5


def test_parameter_tables():
    veh = load_vehicle(CONFIGS / "vehicles" / "hexa_tilt20.yaml")
    geo = RotorGeometry(veh.rotors)
    p = PX4.params(veh, 3, geo)
    assert p["MAV_SYS_ID"] == 4 and p["CA_ROTOR_COUNT"] == 6 and p["COM_OF_LOSS_T"] == 1.0
    # rotor 0 sits on +x (forward) and tilts about x: its FRD axis has y and z, z pointing down
    assert p["CA_ROTOR0_PX"] == pytest.approx(0.25) and p["CA_ROTOR0_AZ"] == pytest.approx(-math.cos(math.radians(20)))
    a = ARDUCOPTER.params(veh, 0, geo)
    assert a["GUID_OPTIONS"] == 0 and a["GUID_TIMEOUT"] == 3.0 and a["SYSID_THISMAV"] == 1
    assert 0.1 < a["MOT_THST_HOVER"] < 0.6
    assert PX4.offboard_timeout(p) == 1.0 and ARDUCOPTER.offboard_timeout(a) == 3.0
