"""px4: custom_mode encoding against PX4's table, base_mode bits, parameter encoding."""
import math

import pytest

from sim_bridge import px4
from sim_bridge.px4 import Mode

# shared/reference/mavlink.md section 2.1, computed from the px4_custom_mode union
PX4_TABLE = {Mode.POSCTL: 196608, Mode.TAKEOFF: 33816576, Mode.HOLD: 50593792, Mode.LAND: 100925440,
             Mode.OFFBOARD: 393216}


@pytest.mark.parametrize("mode,value", PX4_TABLE.items())
def test_custom_mode_matches_px4(mode, value):
    assert px4.custom_mode(mode) == value
    main, sub = (value >> 16) & 0xFF, (value >> 24) & 0xFF
    assert px4.decode_custom_mode(main, sub) is mode


def test_pymavlink_decodes_our_modes():
    from pymavlink import mavutil
    names = {Mode.POSCTL: "POSCTL", Mode.TAKEOFF: "TAKEOFF", Mode.HOLD: "LOITER", Mode.LAND: "LAND",
             Mode.OFFBOARD: "OFFBOARD"}
    for mode, name in names.items():
        assert mavutil.interpret_px4_mode(px4.base_mode(mode, False), px4.custom_mode(mode)) == name


def test_unknown_modes_and_base_mode_bits():
    assert px4.decode_custom_mode(4, 4) is None        # AUTO.MISSION: not flown here
    assert px4.decode_custom_mode(1, 0) is None        # MANUAL
    assert px4.base_mode(Mode.HOLD, True) & 128 and px4.base_mode(Mode.HOLD, True) & 1
    assert not px4.base_mode(Mode.OFFBOARD, False) & 128


def test_bytewise_int32_parameters():
    for v in (0, 1, 5, -1, 2 ** 31 - 1, 13):
        f = px4.encode_param(v, px4.MAV_PARAM_TYPE_INT32)
        assert px4.decode_param(f, px4.MAV_PARAM_TYPE_INT32) == v
    # 1 as int32 bytes is a denormal float, not 1.0 (PX4's bytewise encoding)
    assert px4.encode_param(1, px4.MAV_PARAM_TYPE_INT32) != 1.0
    assert px4.encode_param(2.5, px4.MAV_PARAM_TYPE_REAL32) == 2.5
