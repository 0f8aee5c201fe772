"""STATUSTEXT longer than 50 characters: MAVLink 2 chunks (``id``, ``chunk_seq``), split and joined.

A text of more than 50 bytes goes out as chunks of 50 with one ``id`` (1-65535) and
``chunk_seq`` 0, 1, ...; a chunk shorter than 50 bytes ends the text (an empty one when the
text is a multiple of 50). ``id`` 0 is a text in one message. :class:`TextJoiner` puts the
chunks back together (at most :data:`MAX_CHUNKS` a text, :data:`MAX_OPEN` texts open: bounded
whatever arrives). No I/O.
"""

from __future__ import annotations

from collections import OrderedDict

__all__ = ["split_text", "TextJoiner", "MAX_CHUNKS", "MAX_OPEN"]

CHUNK = 50
MAX_CHUNKS = 20  # 999 bytes a text
MAX_OPEN = 8


def split_text(text: str, text_id: int) -> list[tuple[bytes, int, int]]:
    """``[(bytes, id, chunk_seq), ...]`` for ``text``; ``text_id`` is used only when it needs chunks."""
    data = text.encode("utf-8")[: CHUNK * MAX_CHUNKS - 1]  # the last chunk short: MAX_CHUNKS at most
    if len(data) <= CHUNK:
        return [(data, 0, 0)]
    chunks = [data[i : i + CHUNK] for i in range(0, len(data), CHUNK)]
    if len(chunks[-1]) == CHUNK:
        chunks.append(b"")
    return [(c, text_id, k) for k, c in enumerate(chunks)]


class TextJoiner:
    """Feed every STATUSTEXT; get the whole text back when it is complete (else None)."""

    def __init__(self):
        self._open: OrderedDict[tuple[int, int, int], dict[int, str]] = OrderedDict()
        self.dropped = 0  # texts given up (too many chunks, or pushed out by newer ones)

    def feed(self, msg) -> str | None:
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("utf-8", "replace")
        text_id = int(getattr(msg, "id", 0) or 0)
        if text_id == 0:
            return text
        key = (msg.get_srcSystem(), msg.get_srcComponent(), text_id)
        parts = self._open.setdefault(key, {})
        self._open.move_to_end(key)
        seq = int(getattr(msg, "chunk_seq", 0))
        if seq >= MAX_CHUNKS:
            self._open.pop(key, None)
            self.dropped += 1
            return None
        parts[seq] = text
        while len(self._open) > MAX_OPEN:
            self._open.popitem(last=False)
            self.dropped += 1
        if len(text.encode("utf-8")) < CHUNK:  # the last chunk
            self._open.pop(key, None)
            return "".join(parts.get(k, "") for k in range(seq + 1))
        return None
