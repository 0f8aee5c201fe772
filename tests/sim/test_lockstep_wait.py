"""``SimServer.await_setpoint``: lockstep's wait for the setpoint that answers a state sample, over
real sockets on 127.0.0.1. While it busy-polls it reads the API socket itself (``SimServer._spin``):
a waiting setpoint stamped with the sample's time answers it; one stamped earlier does not; what
comes on the GCS link meanwhile is handled (looked at every 16th empty read), and a setpoint there
answers nothing; with no answer the wait ends at the lockstep timeout, counted."""

import socket
import threading
import time

import numpy as np

from offboard_vtol.config import load_vehicle
from offboard_vtol.link import setpoints
from offboard_vtol.link.dialect import mavlink
from sim_bridge.net.server import SimServer
from tests.conftest import CONFIGS

VEH = load_vehicle(CONFIGS / "vehicles" / "hexa_tilt20.yaml")
T_US = 20_000_000


def _server(lockstep_timeout=0.2, **kw):
    srv = SimServer(VEH, instance=15, lockstep=True, lockstep_timeout=lockstep_timeout, **kw)
    srv.ap.t_us = T_US
    srv.core.setpoint_stamp_us = 0  # setpoints stream (the first one re-phases: not this test's)
    srv.engaged = True
    return srv


def _client():
    c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    c.bind(("127.0.0.1", 0))
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    return c, mav


def _setpoint(srv, mav, t_us):
    """SET_ATTITUDE_TARGET for the server's vehicle, stamped with the state sample of ``t_us``."""
    f_c = np.array([0.0, 0.0, 40.0])
    return setpoints.px4_attitude(t_us, srv.ap.sysid, np.eye(3), np.zeros(3), f_c, [20.0] * 3, False).pack(mav)


def test_a_waiting_setpoint_stamped_with_the_sample_answers_it():
    srv = _server()
    c, mav = _client()
    try:
        c.sendto(_setpoint(srv, mav, T_US - 4000), srv.api.local)  # the sample before: no answer to this one
        c.sendto(_setpoint(srv, mav, T_US), srv.api.local)
        assert srv.await_setpoint(T_US)
        assert srv.core.answered(T_US) and srv.timeouts == 0
        assert srv.api.peer_adopted and srv.api.remote == c.getsockname()
    finally:
        c.close()
        srv.close()


def test_the_gcs_link_is_served_while_waiting_and_no_answer_ends_at_the_timeout():
    srv = _server()
    c, mav = _client()
    try:
        c.sendto(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav), srv.gcs.local)
        c.sendto(_setpoint(srv, mav, T_US), srv.gcs.local)  # the GCS link's setpoint answers nothing
        c.sendto(_setpoint(srv, mav, T_US - 4000), srv.api.local)  # an answer to the sample before
        assert not srv.await_setpoint(T_US)
        assert srv.timeouts == 1 and not srv.engaged  # running free, counted
        assert srv.gcs.peer_adopted and srv.gcs.remote == c.getsockname()  # read while the API link waited
        assert srv.core.setpoint_stamp_us == T_US - 4000
    finally:
        c.close()
        srv.close()


def test_without_busy_polling_the_wait_sleeps_in_select_and_answers_the_same():
    srv = _server(busy_poll_s=0.0)
    c, mav = _client()
    try:
        c.sendto(_setpoint(srv, mav, T_US), srv.api.local)
        assert srv.await_setpoint(T_US) and srv.timeouts == 0
    finally:
        c.close()
        srv.close()


def test_the_busy_poll_serves_the_gcs_link_before_the_answer_comes():
    """A ground station's heartbeat that lands while the server spins on the API socket is read by
    the spin itself (its look at the GCS socket), not only once the wait gives up: a client thread
    sends it, sees the GCS link adopt it, and only then answers on the API link."""
    srv = _server(lockstep_timeout=60.0, busy_poll_s=60.0)  # bounds far beyond any machine's stall
    c, mav = _client()
    seen = []

    def client():
        time.sleep(0.05)  # the server is spinning by now (if not, the heartbeat waits in its socket)
        c.sendto(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav), srv.gcs.local)
        end = time.monotonic() + 20.0  # only a spin that never looks at the GCS socket gets here
        while not srv.gcs.peer_adopted and time.monotonic() < end:
            time.sleep(0.001)
        seen.append(srv.gcs.peer_adopted)
        c.sendto(_setpoint(srv, mav, T_US), srv.api.local)

    t = threading.Thread(target=client)
    t.start()
    try:
        assert srv.await_setpoint(T_US) and srv.timeouts == 0
        t.join(30.0)
        assert seen == [True]
    finally:
        t.join(30.0)
        c.close()
        srv.close()
