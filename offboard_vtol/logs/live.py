"""The recorder's topics live, over the Foxglove WebSocket protocol (``foxglove-sdk``).

:class:`LiveView` starts foxglove-sdk's WebSocket server on a loopback port and gives every
topic an :class:`McapRecorder <offboard_vtol.logs.mcapfile.McapRecorder>` writes a channel with
the same JSON schema (the Foxglove well-known names, so the 3D and plot panels take them) and the
same JSON bytes, stamped with the same log time (the vehicle's). Foxglove connects to
``ws://127.0.0.1:PORT``; ``docs/foxglove-layout.json`` has panels set up for these topics.
foxglove-sdk is a core dependency (it writes the MCAP too); the import is still guarded.
"""

from __future__ import annotations

import json
import logging
from typing import Any

__all__ = ["LiveView", "LiveUnavailable"]

log = logging.getLogger("offboard-vtol")


class LiveUnavailable(RuntimeError):
    """foxglove-sdk is not installed, or the port cannot be served: one line for the user."""


class LiveView:
    """A Foxglove WebSocket server on ``host:port`` (0: any free port; the one taken is :attr:`port`)."""

    def __init__(self, port: int, host: str = "127.0.0.1", name: str = "offboard-vtol"):
        try:
            import foxglove
        except ImportError:
            raise LiveUnavailable("--live needs foxglove-sdk: pip install 'offboard-vtol[live]'") from None
        self._fg = foxglove
        self.context = foxglove.Context()
        self.server: Any = None
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=self.context)
        except Exception as e:  # the port is taken, or not ours to bind
            raise LiveUnavailable(f"--live: cannot serve on {host}:{port}: {e}") from None
        self.port = int(self.server.port)
        self.host = host
        self._channels: dict = {}
        self.messages = 0

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def write(self, topic: str, schema_name: str, schema: dict, log_time_ns: int, data: bytes) -> None:
        ch = self._channels.get(topic)
        if ch is None:
            fg = self._fg
            s = fg.Schema(name=schema_name, encoding="jsonschema", data=json.dumps(schema).encode())
            ch = self._channels[topic] = fg.Channel(topic, schema=s, message_encoding="json", context=self.context)
        ch.log(data, log_time=int(log_time_ns))
        self.messages += 1

    def close(self) -> None:
        if self.server is not None:
            try:
                self.server.stop()
            finally:
                self.server = None
