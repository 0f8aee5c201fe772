"""The daemon's autopilot adapters: mode encodings, the order of engaging, the streams it reads."""

import pytest

from offboard_vtol.link.autopilots import ARDUPILOT, PX4, autopilot_for


def test_autopilot_adapters():
    assert autopilot_for(12) is PX4 and autopilot_for(3) is ARDUPILOT and autopilot_for(0, "px4") is PX4
    with pytest.raises(ValueError, match="neither PX4"):
        autopilot_for(8)
    assert PX4.custom_mode("offboard") == 393216 and PX4.custom_mode("hold") == 50593792
    assert PX4.set_mode_params("offboard", True)[:3] == [129.0, 6.0, 0.0]
    assert ARDUPILOT.custom_mode("offboard") == 4 and ARDUPILOT.custom_mode("land") == 9
    assert ARDUPILOT.set_mode_params("offboard", False)[:2] == [1.0, 4.0]
    assert PX4.mode_name(196608) == "position" and ARDUPILOT.mode_name(9) == "land"
    assert PX4.abort_mode == "hold" and ARDUPILOT.abort_mode == "land" and not ARDUPILOT.thrust_body
    assert PX4.arm_first and not ARDUPILOT.arm_first
    assert PX4.state_streams == ("ODOMETRY",) and ARDUPILOT.state_streams == (
        "ATTITUDE_QUATERNION",
        "LOCAL_POSITION_NED",
    )
