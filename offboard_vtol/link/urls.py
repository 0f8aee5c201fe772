"""Connection URLs in pymavlink or MAVSDK form.

Accepted:

* pymavlink: ``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``udp:HOST:PORT``, ``tcp:HOST:PORT``,
  ``tcpin:HOST:PORT``, a serial device path (``/dev/ttyACM0``, baud from ``--baud``);
* MAVSDK: ``udpin://[HOST]:PORT`` (empty host = 0.0.0.0), ``udpout://HOST:PORT``,
  ``tcpin://[HOST]:PORT``, ``tcpout://HOST:PORT``, ``tcp://HOST:PORT``, ``udp://[HOST]:PORT``
  (deprecated: listen), ``serial:///dev/ttyACM0[:BAUD]``.
"""

from __future__ import annotations

import re

__all__ = ["normalize_url", "UrlError"]


class UrlError(ValueError):
    pass


_SCHEMES = {"udpin": "udpin", "udpout": "udpout", "udp": "udpin", "tcpin": "tcpin", "tcpout": "tcp", "tcp": "tcp"}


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
    raise UrlError(
        f"{url!r} is not a connection URL: use udpin:0.0.0.0:14540, udpin://:14540, "
        f"tcp:HOST:PORT or serial:///dev/ttyACM0:57600"
    )
