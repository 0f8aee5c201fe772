"""Connection URLs in pymavlink and MAVSDK form."""

import pytest

from offboard_vtol.link.urls import UrlError, normalize_url


@pytest.mark.parametrize(
    "url,dev,kw",
    [
        ("udpin:0.0.0.0:14540", "udpin:0.0.0.0:14540", {}),
        ("udpin://:14540", "udpin:0.0.0.0:14540", {}),
        ("udpin://127.0.0.1:14541", "udpin:127.0.0.1:14541", {}),
        ("udpout://10.0.0.2:14550", "udpout:10.0.0.2:14550", {}),
        ("udp://:14540", "udpin:0.0.0.0:14540", {}),
        ("tcp:localhost:5760", "tcp:localhost:5760", {}),
        ("tcpout://localhost:5760", "tcp:localhost:5760", {}),
        ("tcpin://:5760", "tcpin:0.0.0.0:5760", {}),
        ("serial:///dev/ttyACM0:57600", "/dev/ttyACM0", {"baud": 57600}),
        ("serial:///dev/ttyUSB0", "/dev/ttyUSB0", {"baud": 57600}),
        ("/dev/ttyACM0", "/dev/ttyACM0", {"baud": 115200}),
    ],
)
def test_url_forms(url, dev, kw):
    assert normalize_url(url) == (dev, kw)


def test_bad_urls():
    for bad in ("udpout://:14550", "http://x", "14540", ""):
        with pytest.raises(UrlError):
            normalize_url(bad)
