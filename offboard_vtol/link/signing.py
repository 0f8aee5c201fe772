"""MAVLink 2 message signing for one link: sign what is sent, check what comes in, never replay.

The frame format and the hash are pymavlink's (``MAVLink._pack`` signs outgoing frames when
``signing.sign_outgoing`` is set; ``MAVLink.decode`` asks ``check_signature`` about every
incoming one). This module supplies what pymavlink leaves to the application:

- **the key**: :func:`load_key` reads a key file: 64 hex digits (the 32-byte secret itself), or
  a passphrase, hashed with SHA-256 as MAVProxy's ``signing setup`` and QGroundControl do;
- **the check**, done in a safe order: the HMAC first, then the stream's timestamp (pymavlink
  records the timestamp *before* it checks the hash, so one forged frame with a timestamp far in
  the future would lock the real sender out; here only a frame with a good signature moves a
  stream's timestamp). A frame whose timestamp is not newer than the last one of its stream
  ``(link id, system, component)`` is a replay; a new stream more than one minute behind our own
  clock is one too (the MAVLink signing rules). At most :data:`MAX_STREAMS` streams are kept
  (only signed frames create one, so an attacker without the key cannot grow the table);
- **unsigned frames**: dropped, except the message ids in ``accept_unsigned`` (PX4's
  ``MAV_SIGN_CFG`` lets RADIO_STATUS through; ``HEARTBEAT`` may be allowed too);
- **the counters**: ``unsigned``, ``bad_signature``, ``replayed`` (dropped) and ``signed_ok``;
- **timestamps that survive a restart**: :class:`TimestampStore` keeps our last timestamp sent
  and every stream's last timestamp accepted in a small JSON file, written on :meth:`Signing.save`
  (the caller saves at exit and every few seconds). At start the timestamp we send with is the
  later of the wall clock and the stored one, and the stored streams are restored, so frames
  captured before a restart are still replays after it.

Timestamps count 10 microseconds since 2015-01-01 00:00 UTC. No sockets here; the file is the
only I/O and the wall clock is injected.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import struct
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable
from pathlib import Path

from .dialect import mavlink

log = logging.getLogger("offboard-vtol")

__all__ = [
    "Signing",
    "TimestampStore",
    "SigningKeyError",
    "load_key",
    "key_from_text",
    "signing_timestamp",
    "MAX_STREAMS",
    "SIGNING_COUNTERS",
    "UNSIGNED_CHOICES",
]

EPOCH_2015 = 1420070400  # s, Unix time of 2015-01-01 00:00 UTC
STALE_NEW_STREAM = 6_000_000  # 10 us units: one minute
MAX_STREAMS = 256
MAX_KEY_FILE_BYTES = 4096
SIGNING_COUNTERS = ("signed_ok", "unsigned", "bad_signature", "replayed")
UNSIGNED_CHOICES = {
    "radio_status": mavlink.MAVLINK_MSG_ID_RADIO_STATUS,
    "heartbeat": mavlink.MAVLINK_MSG_ID_HEARTBEAT,
}
_TS = struct.Struct("<IH")


class SigningKeyError(ValueError):
    """A key file that cannot be used: ``file: reason``."""


def signing_timestamp(unix_s: float) -> int:
    """The signing timestamp of a wall-clock time: 10 us units since 2015-01-01 UTC."""
    return int((max(unix_s, EPOCH_2015) - EPOCH_2015) * 100_000)


def key_from_text(text: str) -> bytes:
    """64 hex digits are the secret itself; anything else is a passphrase, hashed with SHA-256."""
    t = text.strip()
    if len(t) == 64:
        try:
            return bytes.fromhex(t)
        except ValueError:
            pass
    if not t:
        raise SigningKeyError("the key is empty")
    return hashlib.sha256(t.encode("utf-8")).digest()


def load_key(path) -> bytes:
    """The 32-byte secret in the key file ``path`` (see :func:`key_from_text`)."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            data = f.read(MAX_KEY_FILE_BYTES + 1)
    except OSError as e:
        raise SigningKeyError(f"{p}: cannot read the signing key: {e.strerror or e}") from None
    if len(data) > MAX_KEY_FILE_BYTES:
        raise SigningKeyError(f"{p}: a signing key file is at most {MAX_KEY_FILE_BYTES} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise SigningKeyError(f"{p}: the signing key must be UTF-8 text (64 hex digits or a passphrase)") from None
    try:
        return key_from_text(text)
    except SigningKeyError as e:
        raise SigningKeyError(f"{p}: {e}") from None


class TimestampStore:
    """Our last signing timestamp and the streams' last accepted ones, in a JSON file."""

    def __init__(self, path):
        self.path = Path(path)
        self._warned = False

    def load(self) -> tuple[int, dict[tuple[int, int, int], int]]:
        """``(timestamp last sent, {stream: timestamp})``; nothing stored (or unreadable): ``(0, {})``."""
        try:
            with open(self.path, "rb") as f:
                raw = f.read(1 << 20)
            d = json.loads(raw)
            sent = int(d.get("sent", 0))
            streams = {}
            for row in d.get("streams", [])[:MAX_STREAMS]:
                link, sysid, comp, ts = (int(v) for v in row)
                streams[(link, sysid, comp)] = ts
            return max(0, sent), streams
        except FileNotFoundError:
            return 0, {}
        except (OSError, ValueError, TypeError, AttributeError) as e:
            log.warning("%s: signing timestamps unreadable (%s): starting from the clock", self.path, e)
            return 0, {}

    def save(self, sent: int, streams: dict[tuple[int, int, int], int]) -> bool:
        rows = [[*k, int(v)] for k, v in streams.items()]
        data = json.dumps({"version": 1, "sent": int(sent), "streams": rows}).encode()
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(tmp, "wb") as f:
                f.write(data)
            os.replace(tmp, self.path)
            return True
        except OSError as e:
            if not self._warned:
                self._warned = True
                log.warning("%s: cannot save the signing timestamps (%s): a restart may be replayed into", self.path, e)
            return False


class Signing:
    """Signing of one link. :meth:`attach` it to a pymavlink ``MAVLink`` object (ours to send with
    and to parse with); ``counters`` is updated in place (a dict shared with the caller's counters
    if one is given)."""

    def __init__(
        self,
        key: bytes,
        link_id: int = 0,
        store: TimestampStore | None = None,
        accept_unsigned: Iterable[int] = (),
        clock: Callable[[], float] = time.time,
        counters: dict | None = None,
    ):
        if len(key) != 32:
            raise SigningKeyError(f"a signing key has 32 bytes, not {len(key)}")
        if not 0 <= link_id <= 255:
            raise ValueError(f"link id {link_id} is outside 0-255")
        self.key = bytes(key)
        self.link_id = int(link_id)
        self.store = store
        self.accept_unsigned = frozenset(int(i) for i in accept_unsigned)
        self.clock = clock
        self.counters = counters if counters is not None else {}
        for k in SIGNING_COUNTERS:
            self.counters.setdefault(k, 0)
        sent, streams = store.load() if store is not None else (0, {})
        self.streams: OrderedDict[tuple[int, int, int], int] = OrderedDict(streams)
        self._start = max(signing_timestamp(clock()), sent + 1)
        self._failed = False  # the frame being decoded had a signature that failed
        self.mav = None

    @property
    def timestamp(self) -> int:
        """The timestamp the next frame is signed with."""
        return int(self.mav.signing.timestamp) if self.mav is not None else self._start

    def attach(self, mav) -> None:
        """Sign everything ``mav`` packs and check everything it decodes."""
        s = mav.signing
        s.secret_key = self.key
        s.sign_outgoing = True
        s.link_id = self.link_id
        s.timestamp = self._start
        s.stream_timestamps = self.streams
        s.allow_unsigned_callback = self._allow_unsigned
        mav.check_signature = self._check
        self.mav = mav

    def _check(self, msgbuf, src_system: int, src_component: int) -> bool:
        """pymavlink's ``check_signature``: the hash first, then the stream's timestamp."""
        link_id = msgbuf[-13]
        lo, hi = _TS.unpack(bytes(msgbuf[-12:-6]))
        ts = lo + (hi << 32)
        h = hashlib.sha256()
        h.update(self.key)
        h.update(bytes(msgbuf[:-6]))
        if h.digest()[:6] != bytes(msgbuf[-6:]):
            self.counters["bad_signature"] += 1
            self._failed = True
            return False
        key = (int(link_id), int(src_system), int(src_component))
        last = self.streams.get(key)
        ours = int(self.mav.signing.timestamp) if self.mav is not None else self._start
        if (last is not None and ts <= last) or (last is None and ts + STALE_NEW_STREAM < ours):
            self.counters["replayed"] += 1
            self._failed = True
            return False
        self.streams[key] = ts
        self.streams.move_to_end(key)
        while len(self.streams) > MAX_STREAMS:
            self.streams.popitem(last=False)
        if self.mav is not None:
            self.mav.signing.timestamp = max(int(self.mav.signing.timestamp), ts)
        self.counters["signed_ok"] += 1
        return True

    def _allow_unsigned(self, _mav, msg_id: int) -> bool:
        """Called for a frame without a good signature: let the allowed ids through."""
        failed, self._failed = self._failed, False
        if msg_id in self.accept_unsigned and not failed:
            return True
        if not failed:
            self.counters["unsigned"] += 1
        return False

    @property
    def dropped(self) -> int:
        c = self.counters
        return c["unsigned"] + c["bad_signature"] + c["replayed"]

    def save(self) -> bool:
        """Write our timestamp and the streams' to the store (no store: nothing to do)."""
        if self.store is None:
            return False
        self._saved_at = self.clock()
        return self.store.save(self.timestamp, dict(self.streams))

    def autosave(self, every_s: float = 10.0) -> None:
        """:meth:`save` if ``every_s`` seconds of the clock passed since the last one."""
        if self.store is not None and self.clock() - self._saved_at >= every_s:
            self.save()

    _saved_at = -float("inf")
