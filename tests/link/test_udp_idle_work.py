"""``UdpEndpoint.run_when_idle``: work done while no datagram waits, real sockets on 127.0.0.1.

The daemon hands its link the MCAP writes it deferred (``FlightLogger.write_one_deferred``):
they run one at a time while the link waits, and a datagram that comes waits for one unit at most.
"""

import socket

import pytest

from offboard_vtol.link.dialect import mavlink
from offboard_vtol.link.endpoint import Endpoint
from offboard_vtol.link.udp import UdpEndpoint


def _heartbeat_frame(sysid: int = 7) -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
    return mav.heartbeat_encode(2, 12, 0, 0, 3).pack(mav)


class Units:
    """``n`` units of work; unit ``send_at`` (if any) sends a datagram to the endpoint as it runs."""

    def __init__(self, n: int, port: int, send_at: int | None = None):
        self.left, self.done, self.port, self.send_at = n, 0, port, send_at

    def __call__(self) -> bool:
        if not self.left:
            return False
        self.left -= 1
        self.done += 1
        if self.done == self.send_at:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.sendto(_heartbeat_frame(), ("127.0.0.1", self.port))
        return True


@pytest.fixture(params=[0.0, 0.002], ids=["select", "busy-poll"])
def endpoint(request):
    e = UdpEndpoint.listen("127.0.0.1", 0, busy_poll_s=request.param)
    yield e
    e.close()


def test_idle_work_runs_while_nothing_comes_then_recv_times_out(endpoint):
    units = Units(5, endpoint.sock.getsockname()[1])
    assert endpoint.run_when_idle(units)
    assert endpoint.recv(0.01) is None
    assert units.done == 5 and units.left == 0


@pytest.mark.parametrize("send_at", [1, 3, 5])
def test_a_datagram_that_comes_during_the_work_waits_one_unit_at_most(endpoint, send_at):
    units = Units(6, endpoint.sock.getsockname()[1], send_at=send_at)
    endpoint.run_when_idle(units)
    msg = endpoint.recv(2.0)
    assert msg is not None and msg.get_type() == "HEARTBEAT"
    assert send_at <= units.done <= send_at + 1  # read after the unit it came in (or the next)
    assert endpoint.recv(0.01) is None and units.left == 0  # the rest runs on the next wait


def test_a_datagram_already_waiting_is_returned_before_any_work(endpoint):
    port = endpoint.sock.getsockname()[1]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(_heartbeat_frame(), ("127.0.0.1", port))
    units = Units(3, port)
    endpoint.run_when_idle(units)
    msg = endpoint.recv(2.0)
    assert msg is not None and units.done == 0


def test_a_link_that_cannot_leaves_the_work_to_its_caller():
    assert Endpoint().run_when_idle(Units(1, 0)) is False
