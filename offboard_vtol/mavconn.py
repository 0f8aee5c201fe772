"""MAVLink connections of the daemon: URLs in pymavlink or MAVSDK form, tlog recording.

Accepted URLs (ecosystem reference, B4):

* pymavlink: ``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``udp:HOST:PORT``, ``tcp:HOST:PORT``,
  ``tcpin:HOST:PORT``, a serial device path (``/dev/ttyACM0``, baud from ``--baud``);
* MAVSDK: ``udpin://[HOST]:PORT`` (empty host = 0.0.0.0), ``udpout://HOST:PORT``,
  ``tcpin://[HOST]:PORT``, ``tcpout://HOST:PORT``, ``tcp://HOST:PORT``, ``udp://[HOST]:PORT``
  (deprecated: listen), ``serial:///dev/ttyACM0[:BAUD]``.
"""
from __future__ import annotations

import os
import re

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from . import mavlink_ext  # noqa: E402,F401  (thrust_body, PROTOCOL_VERSION)
from .tlog import TlogWriter  # noqa: E402

__all__ = ["normalize_url", "open_connection", "UrlError"]


class UrlError(ValueError):
    pass


_SCHEMES = {"udpin": "udpin", "udpout": "udpout", "udp": "udpin", "tcpin": "tcpin", "tcpout": "tcp",
            "tcp": "tcp"}


def normalize_url(url: str, baud: int | None = None) -> tuple[str, dict]:
    """``(pymavlink device string, keyword arguments)`` for a URL in either form."""
    u = url.strip()
    m = re.fullmatch(r"serial://(/[^:]+)(?::(\d+))?", u)
    if m:
        return m.group(1), {"baud": int(m.group(2)) if m.group(2) else (baud or 57600)}
    m = re.fullmatch(r"(udpin|udpout|udp|tcpin|tcpout|tcp)://([^:/]*):(\d+)", u)
    if m:
        scheme, host, port = m.groups()
        if not host:
            if scheme in ("udpout", "tcpout", "tcp"):
                raise UrlError(f"{url}: {scheme}:// needs a host")
            host = "0.0.0.0"
        return f"{_SCHEMES[scheme]}:{host}:{int(port)}", {}
    m = re.fullmatch(r"(udpin|udpout|udp|udpbcast|tcp|tcpin):([^:]+):(\d+)", u)
    if m:
        return u, {}
    if u.startswith("/dev/") or re.fullmatch(r"COM\d+", u):
        return u, {"baud": baud or 115200}
    raise UrlError(f"{url!r} is not a connection URL: use udpin:0.0.0.0:14540, udpin://:14540, "
                   f"tcp:HOST:PORT or serial:///dev/ttyACM0:57600")


def open_connection(url: str, baud: int | None = None, source_system: int = 255, source_component: int = 191,
                    tlog_path=None):
    """A pymavlink connection; with ``tlog_path`` every frame sent and received is recorded."""
    dev, kw = normalize_url(url, baud)
    conn = mavutil.mavlink_connection(dev, source_system=source_system, source_component=source_component,
                                      dialect="common", autoreconnect=True, **kw)
    conn.tlog = None
    if tlog_path is not None:
        tlog = TlogWriter(tlog_path)
        conn.tlog = tlog
        conn.message_hooks.append(lambda c, msg: msg.get_type() != "BAD_DATA" and tlog.write(msg.get_msgbuf()))
        conn.mav.set_send_callback(lambda msg: tlog.write(msg.get_msgbuf()))
    return conn
