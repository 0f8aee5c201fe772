"""MAVLink 2 signing of one link (link/signing.py), between two pymavlink MAVLink objects in memory:
what passes, what is dropped and counted, replays, forged timestamps, restarts, key files."""

import hashlib
import json

import pytest

from offboard_vtol.link.dialect import mavlink
from offboard_vtol.link.signing import (
    MAX_STREAMS,
    UNSIGNED_CHOICES,
    Signing,
    SigningKeyError,
    TimestampStore,
    key_from_text,
    load_key,
    signing_timestamp,
)

KEY = bytes(range(32))
OTHER = bytes(range(1, 33))
T0 = 1.8e9  # s, a wall-clock time in 2027


def _pair(key_tx=KEY, key_rx=KEY, accept_unsigned=(), rx_store=None, tx_clock=T0, rx_clock=T0, sysid=1):
    tx = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
    rx = mavlink.MAVLink(None)
    rx.robust_parsing = True
    if key_tx is not None:
        Signing(key_tx, link_id=3, clock=lambda: tx_clock).attach(tx)
    sig = Signing(key_rx, link_id=0, store=rx_store, accept_unsigned=accept_unsigned, clock=lambda: rx_clock)
    sig.attach(rx)
    return tx, rx, sig


def _frame(tx, msg=None):
    m = msg or mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)
    buf = m.pack(tx)
    tx.seq = (tx.seq + 1) % 256
    return bytes(buf)


def _parse(rx, buf):
    rx.buf, rx.buf_index = bytearray(), 0
    rx.expected_length = mavlink.HEADER_LEN_V1 + 2
    return [m for m in rx.parse_buffer(buf) or [] if m.get_type() != "BAD_DATA"]


def _ping():
    return mavlink.MAVLink_ping_message(1, 2, 0, 0)


def test_signed_frames_pass_and_carry_the_link_id_and_timestamp():
    tx, rx, sig = _pair()
    buf = _frame(tx)
    assert buf[2] & mavlink.MAVLINK_IFLAG_SIGNED and len(buf) == 12 + 9 + 13
    assert buf[-13] == 3  # the sender's link id
    got = _parse(rx, buf)
    assert [m.get_type() for m in got] == ["HEARTBEAT"] and got[0]._signed
    assert sig.counters["signed_ok"] == 1 and sig.dropped == 0
    # the receiver's own clock moves up to what it accepted (MAVLink's rule)
    assert rx.signing.timestamp >= signing_timestamp(T0)


@pytest.mark.parametrize("case", ["unsigned", "wrong key", "tampered", "mavlink1"])
def test_frames_without_a_good_signature_are_dropped_and_counted(case):
    key_tx = None if case in ("unsigned", "mavlink1") else OTHER if case == "wrong key" else KEY
    tx, rx, sig = _pair(key_tx=key_tx)
    if case == "mavlink1":
        buf = _ping().pack(tx, force_mavlink1=True)
    else:
        buf = bytearray(_frame(tx, _ping()))
        if case == "tampered":  # one bit of the payload flipped, CRC recomputed: only the signature can tell
            buf[10] ^= 1
            crc = mavlink.x25crc(buf[1:-15])
            crc.accumulate(bytes([mavlink.mavlink_map[4].crc_extra]))
            buf[-15:-13] = crc.crc.to_bytes(2, "little")
    assert _parse(rx, bytes(buf)) == []
    want = "unsigned" if key_tx is None else "bad_signature"
    assert sig.counters[want] == 1 and sig.dropped == 1 and sig.counters["signed_ok"] == 0


def test_a_replayed_frame_is_rejected_and_the_stream_goes_on():
    tx, rx, sig = _pair()
    a, b = _frame(tx), _frame(tx)
    assert len(_parse(rx, a)) == 1 and len(_parse(rx, b)) == 1
    assert _parse(rx, a) == [] and _parse(rx, b) == []
    assert sig.counters["replayed"] == 2
    assert len(_parse(rx, _frame(tx))) == 1  # the sender's next frame is newer: accepted


def test_a_forged_frame_cannot_lock_the_sender_out():
    """pymavlink stores a stream's timestamp before it checks the hash; here a forged frame with a
    timestamp far in the future changes nothing."""
    tx, rx, sig = _pair()
    forger = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    Signing(OTHER, link_id=3, clock=lambda: T0 + 1e6).attach(forger)  # same stream, later clock, wrong key
    assert _parse(rx, _frame(forger)) == [] and sig.counters["bad_signature"] == 1
    assert len(_parse(rx, _frame(tx))) == 1


def test_a_new_stream_a_minute_old_is_a_replay():
    tx, rx, sig = _pair(tx_clock=T0 - 61.0)
    assert _parse(rx, _frame(tx)) == [] and sig.counters["replayed"] == 1
    tx, rx, sig = _pair(tx_clock=T0 - 59.0)
    assert len(_parse(rx, _frame(tx))) == 1


@pytest.mark.parametrize("name", sorted(UNSIGNED_CHOICES))
def test_allowed_unsigned_ids_pass_and_only_those(name):
    msg_id = UNSIGNED_CHOICES[name]
    tx, rx, sig = _pair(key_tx=None, accept_unsigned=[msg_id])
    hb = mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)
    radio = mavlink.MAVLink_radio_status_message(1, 2, 3, 4, 5, 6, 7)
    allowed = hb if name == "heartbeat" else radio
    refused = radio if name == "heartbeat" else hb
    assert len(_parse(rx, _frame(tx, allowed))) == 1
    assert _parse(rx, _frame(tx, refused)) == [] and sig.counters["unsigned"] == 1
    # a badly signed frame of an allowed id is still dropped: a wrong signature is not "unsigned"
    bad = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    Signing(OTHER, clock=lambda: T0).attach(bad)
    assert _parse(rx, _frame(bad, allowed)) == [] and sig.counters["bad_signature"] == 1


def test_timestamps_survive_a_restart_so_old_captures_stay_replays(tmp_path):
    store = TimestampStore(tmp_path / "ts.json")
    tx, rx, sig = _pair(rx_store=store)
    captured = [_frame(tx) for _ in range(5)]
    for b in captured:
        assert len(_parse(rx, b)) == 1
    sent_before = rx.signing.timestamp
    assert sig.save()
    d = json.loads((tmp_path / "ts.json").read_text())
    assert d["streams"] == [[3, 1, 1, signing_timestamp(T0) + 4]]
    # restarted with its wall clock set back a day: it still signs after what it sent, and
    # the frames captured before the restart are still replays
    rx2 = mavlink.MAVLink(None)
    rx2.robust_parsing = True
    sig2 = Signing(KEY, store=store, clock=lambda: T0 - 86400)
    sig2.attach(rx2)
    assert sig2.timestamp > sent_before - 1
    for b in captured:
        assert _parse(rx2, b) == []
    assert sig2.counters["replayed"] == 5
    assert len(_parse(rx2, _frame(tx))) == 1


def test_an_unreadable_store_starts_from_the_clock(tmp_path, caplog):
    p = tmp_path / "ts.json"
    p.write_bytes(b"\xff not json")
    sig = Signing(KEY, store=TimestampStore(p), clock=lambda: T0)
    assert sig.timestamp == signing_timestamp(T0) and "unreadable" in caplog.text
    ro = TimestampStore(tmp_path / "missing-dir" / "x" / "ts.json")
    assert Signing(KEY, store=ro, clock=lambda: T0).save()  # directories made


def test_the_stream_table_is_bounded():
    rx = mavlink.MAVLink(None)
    rx.robust_parsing = True
    sig = Signing(KEY, clock=lambda: T0)
    sig.attach(rx)
    for sysid in range(1, 256):
        for link in (0, 1):
            tx = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
            Signing(KEY, link_id=link, clock=lambda: T0).attach(tx)
            assert len(_parse(rx, _frame(tx))) == 1
    assert len(sig.streams) == MAX_STREAMS


def test_keys_hex_or_passphrase_as_mavproxy_and_qgc(tmp_path):
    assert key_from_text(KEY.hex()) == KEY
    assert key_from_text(" " + KEY.hex().upper() + "\n") == KEY
    assert key_from_text("correct horse") == hashlib.sha256(b"correct horse").digest()
    p = tmp_path / "k"
    p.write_text("correct horse\n")
    assert load_key(p) == hashlib.sha256(b"correct horse").digest()
    for data, why in ((b"", "empty"), (b"\xff\xfe", "UTF-8"), (b"x" * 5000, "at most")):
        p.write_bytes(data)
        with pytest.raises(SigningKeyError, match=why) as e:
            load_key(p)
        assert str(p) in str(e.value)
    with pytest.raises(SigningKeyError, match="cannot read"):
        load_key(tmp_path / "nope")
    with pytest.raises(SigningKeyError, match="32 bytes"):
        Signing(b"short")
