"""``UdpEndpoint``'s busy poll (``--busy-poll-us``): real sockets on 127.0.0.1.

The spin changes when a datagram is read, never which: whatever arrives before or during the
spin, or after it within the timeout, is the message ``recv`` returns; with nothing sent,
``recv`` returns None after its timeout, however long the spin was asked to be.
"""

import socket
import threading

import pytest

from offboard_vtol.link.connection import open_connection
from offboard_vtol.link.dialect import mavlink
from offboard_vtol.link.udp import UdpEndpoint


def _heartbeat_frame(sysid: int = 7) -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
    return mav.heartbeat_encode(2, 12, 0, 0, 3).pack(mav)


@pytest.fixture
def endpoint():
    e = UdpEndpoint.listen("127.0.0.1", 0, busy_poll_s=0.005)
    yield e
    e.close()


def _send_later(port: int, delay_s: float, data: bytes) -> threading.Thread:
    def go():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            threading.Event().wait(delay_s)
            s.sendto(data, ("127.0.0.1", port))

    t = threading.Thread(target=go)
    t.start()
    return t


@pytest.mark.parametrize("delay_s", [0.0, 0.001, 0.05])  # before the spin, during it, after it
def test_a_datagram_is_returned_whenever_it_comes_within_the_timeout(endpoint, delay_s):
    port = endpoint.sock.getsockname()[1]
    t = _send_later(port, delay_s, _heartbeat_frame())
    if delay_s == 0.0:
        t.join()
    msg = endpoint.recv(2.0)
    t.join()
    assert msg is not None and msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == 7


@pytest.mark.parametrize("busy_s", [0.0, 0.002, 1.0])  # none, shorter and longer than the timeout
def test_nothing_sent_is_none_after_the_timeout(busy_s):
    e = UdpEndpoint.listen("127.0.0.1", 0, busy_poll_s=busy_s)
    try:
        assert e.recv(0.01) is None
        assert e.recv(0.0) is None
    finally:
        e.close()


def test_garbage_during_the_spin_is_dropped_and_counted(endpoint):
    port = endpoint.sock.getsockname()[1]
    _send_later(port, 0.001, b"\x00not mavlink\xff" * 3).join()
    t = _send_later(port, 0.002, _heartbeat_frame())
    msg = endpoint.recv(2.0)
    t.join()
    assert msg is not None and msg.get_type() == "HEARTBEAT"
    assert sum(endpoint.drops.values()) >= 1


def test_a_negative_spin_is_refused():
    with pytest.raises(ValueError, match="busy poll"):
        UdpEndpoint.listen("127.0.0.1", 0, busy_poll_s=-1e-6)


def test_open_connection_passes_the_spin_to_udp():
    e = open_connection("udpin:127.0.0.1:0", busy_poll_s=0.002)
    try:
        assert isinstance(e, UdpEndpoint) and e.busy_poll_s == 0.002
    finally:
        e.close()
