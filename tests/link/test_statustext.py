"""Long STATUSTEXTs in MAVLink 2 chunks (link/statustext.py): split, packed, parsed and joined back,
any length; bounded whatever arrives; the simulated autopilot sends its long refusals so."""

import pytest

from offboard_vtol.link.dialect import mavlink
from offboard_vtol.link.statustext import MAX_CHUNKS, MAX_OPEN, TextJoiner, split_text
from sim_bridge.lockstep import Lockstep
from tests.sim.test_autopilot import VEH


def _wire(text, text_id=7):
    tx, rx = mavlink.MAVLink(None, 1, 1), mavlink.MAVLink(None)
    out = []
    for chunk, i, seq in split_text(text, text_id):
        buf = mavlink.MAVLink_statustext_message(4, chunk, i, seq).pack(tx)
        out.extend(rx.parse_buffer(bytes(buf)) or [])
    return out


@pytest.mark.parametrize("n", [0, 1, 49, 50, 51, 99, 100, 101, 250, 999])
def test_any_length_round_trips(n):
    text = "".join(chr(ord("a") + k % 26) for k in range(n))
    msgs = _wire(text)
    assert len(msgs) == (1 if n <= 50 else n // 50 + 1)
    assert all(len(m.text) <= 50 for m in msgs)
    j = TextJoiner()
    got = [j.feed(m) for m in msgs]
    assert got[:-1] == [None] * (len(msgs) - 1) and got[-1] == text


def test_interleaved_texts_from_two_senders_and_bounds():
    j = TextJoiner()
    a, b = _wire("A" * 120, 1), _wire("B" * 75, 1)  # the same id, from two systems
    for m in b:
        m._header.srcSystem = 2  # another system
    seq = [a[0], b[0], a[1], b[1], a[2]]
    got = [j.feed(m) for m in seq]
    assert got == [None, None, None, "B" * 75, "A" * 120]
    for k in range(MAX_OPEN + 5):  # texts never finished: pushed out, counted
        j.feed(_wire("x" * 60, 100 + k)[0])
    assert len(j._open) <= MAX_OPEN and j.dropped >= 5
    long = _wire("y" * 5000, 9)
    j2 = TextJoiner()
    whole = [j2.feed(m) for m in long][-1]
    assert len(long) == MAX_CHUNKS and whole == "y" * 999  # cut to 999 bytes, and still joined


def test_the_autopilot_sends_a_long_refusal_whole():
    h = Lockstep(VEH)
    text = "Takeoff denied: altitude 3.4e+38 out of range, and a reason long enough to need a second chunk"
    h.ap.statustext(text)
    j, got = TextJoiner(), None
    for _ in range(50):
        m = h.link.recv(0.002)
        if m is not None and m.get_type() == "STATUSTEXT":
            got = j.feed(m) or got
    assert got == text
