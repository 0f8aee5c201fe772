"""``UdpEndpoint``'s recorder (the daemon's tlog): real sockets on 127.0.0.1, a real tlog file.

A received frame reaches the recorder later than it arrived, with its arrival time: before the
next frame sent (after that datagram left), before ``recv`` waits, at ``close``, or once
``MAX_RX_LOG`` wait. Whatever the point, the tlog holds every valid frame of both directions once,
in the order they crossed the socket, with times that never go back.
"""

import socket
import time

import pytest

from offboard_vtol.link.dialect import mavlink
from offboard_vtol.link.udp import MAX_RX_LOG, UdpEndpoint
from offboard_vtol.logs.tlog import TlogWriter, read_tlog


def _frame(seq: int, sysid: int = 7) -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
    mav.seq = seq % 256
    return bytes(mav.heartbeat_encode(2, 12, 0, seq % 256, 3).pack(mav))


class Peer:
    """The autopilot's side: a plain socket that sends frames to the endpoint."""

    def __init__(self, endpoint: UdpEndpoint):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.to = ("127.0.0.1", endpoint.sock.getsockname()[1])

    def send(self, *frames: bytes) -> None:
        for f in frames:
            self.sock.sendto(f, self.to)

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def link():
    got: list[tuple[bytes, float | None]] = []
    e = UdpEndpoint.listen("127.0.0.1", 0, recorder=lambda buf, t=None: got.append((bytes(buf), t)))
    p = Peer(e)
    yield e, p, got
    p.close()
    e.close()


def _recv_all(e: UdpEndpoint, n: int) -> list:
    out = []
    while len(out) < n:
        m = e.recv(1.0)
        assert m is not None, f"only {len(out)} of {n} messages came"
        out.append(m)
    return out


def test_received_frames_are_recorded_before_the_next_frame_sent_with_their_arrival_times(link):
    e, p, got = link
    t0 = time.time()
    p.send(_frame(1), _frame(2))
    time.sleep(0.01)  # both wait in the socket: recv hands them out one at a time
    _recv_all(e, 2)
    t1 = time.time()
    assert got == []  # not yet: nothing was sent, recv never had to wait
    e.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
    assert [g[0] for g in got[:2]] == [_frame(1), _frame(2)]
    assert all(t0 <= t <= t1 for _, t in got[:2])  # stamped when they arrived, not when recorded
    assert len(got) == 3 and got[2][1] is None and got[2][0][7] == 0  # then our heartbeat (msgid 0)


def test_a_recv_that_must_wait_records_what_came_before(link):
    e, p, got = link
    p.send(_frame(3))
    _recv_all(e, 1)
    assert got == []
    assert e.recv(0.0) is None  # nothing left: the link is idle
    assert [g[0] for g in got] == [_frame(3)]


def test_close_records_what_is_left(link):
    e, p, got = link
    p.send(_frame(4))
    _recv_all(e, 1)
    e.close()
    assert [g[0] for g in got] == [_frame(4)]


def test_at_most_max_rx_log_frames_wait(link):
    e, p, got = link
    n, batch = MAX_RX_LOG + 32, 32
    for start in range(0, n, batch):  # in batches, each waiting whole before it is read: recv never waits
        p.send(*(_frame(i) for i in range(start, start + batch)))
        time.sleep(0.01)
        for _ in range(batch):
            assert e.recv(1.0) is not None
            assert len(e._rx_log) < MAX_RX_LOG
    assert len(got) == MAX_RX_LOG  # the first MAX_RX_LOG were written when they reached the bound
    e.record_received()
    assert [g[0] for g in got] == [_frame(i) for i in range(n)]


def test_the_tlog_holds_both_directions_in_order_with_times_that_never_go_back(tmp_path):
    tlog = TlogWriter(tmp_path / "flight.tlog")
    e = UdpEndpoint.listen("127.0.0.1", 0, recorder=tlog.write)
    p = Peer(e)
    try:
        sent = []
        for i in range(20):
            p.send(_frame(i))
            assert e.recv(1.0) is not None
            hb = mavlink.MAVLink_heartbeat_message(6, 8, 0, i, 4, 3)
            e.send(hb)
            sent.append(i)
        p.send(_frame(100))
        assert e.recv(1.0) is not None
        e.record_received()  # as the daemon does before it closes the tlog
    finally:
        p.close()
        e.close()
        tlog.close()
    records = list(read_tlog(tmp_path / "flight.tlog"))
    kinds = [(m.get_srcSystem(), m.custom_mode) for _, m in records]
    expect = [x for i in sent for x in ((7, i), (255, i))] + [(7, 100)]
    assert kinds == expect
    times = [t for t, _ in records]
    assert times == sorted(times)
