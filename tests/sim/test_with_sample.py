"""``Port.with_sample``: a port whose telemetry waits for another port's state sample sends only at the
steps that send that sample, after it, and loses no message of its streams by it.

``vtol-sim serve --lockstep`` sets it on the GCS link while a client streams setpoints on the API
link (``SimServer.engaged``), so the GCS link's messages are packed while the client computes its
answer. Two identical vehicles step the same 3 s, one with the GCS port led by the API port: every
GCS frame of the led one goes out at a step of an API sample, after that sample; each stream sends
as many messages (or one fewer: the last may still wait) and each within one state-sample period of
the unled one's; the API port's traffic is the same to the byte. A lead that streams no state
sample holds nothing back.
"""

from offboard_vtol.config import load_vehicle
from offboard_vtol.link.dialect import mavlink
from sim_bridge.autopilot import PX4, Port
from sim_bridge.instance import SimInstance
from sim_bridge.net.server import SimServer
from tests.conftest import CONFIGS

VEH = load_vehicle(CONFIGS / "vehicles" / "hexa_tilt20.yaml")


class _Wire(Port):
    """A port whose frames go to a list shared by both ports: (step, port name, frame)."""

    def __init__(self, name, rates, counters, wire, step):
        super().__init__(name, 1, 1, rates, counters)
        self.wire, self.step = wire, step

    def transmit(self, buf):
        self.wire.append((self.step[0], self.name, bytes(buf)))
        return True


def _fly(led: bool, seconds: float = 3.0, api_rates: dict | None = None):
    core = SimInstance(VEH)
    wire, step = [], [0]
    api_rates = {**PX4.onboard_rates, "ODOMETRY": 250.0} if api_rates is None else api_rates
    api = _Wire("api", api_rates, core.ap.counters, wire, step)
    gcs = _Wire("gcs", PX4.normal_rates, core.ap.counters, wire, step)
    core.add_port(api)
    core.add_port(gcs)
    if led:
        gcs.with_sample = api
    for k in range(int(round(seconds / core.dt_c))):
        step[0] = k
        core.step()
    return wire


def _msg(frame):
    return mavlink.MAVLink(None).parse_char(frame)


def test_a_led_port_sends_only_after_the_leads_sample_and_loses_nothing():
    free, led = _fly(False), _fly(True)
    assert [w for w in free if w[1] == "api"] == [w for w in led if w[1] == "api"]  # the lead: as it was
    by_step: dict[int, list] = {}
    for k, name, frame in led:
        by_step.setdefault(k, []).append((name, _msg(frame).get_type()))
    gcs_steps = [k for k, name, _ in led if name == "gcs"]
    assert gcs_steps
    for k in gcs_steps:
        names = by_step[k]
        first_gcs = next(i for i, (n, _) in enumerate(names) if n == "gcs")
        assert ("api", "ODOMETRY") in names[:first_gcs], (k, names)  # the sample went first, in that step
    assert any(k % 2 for k, name, _ in free if name == "gcs")  # unled, some went out between samples

    def streams(wire):
        out: dict[str, list[int]] = {}
        for k, name, frame in wire:
            if name == "gcs":
                out.setdefault(_msg(frame).get_type(), []).append(k)
        return out

    a, b = streams(free), streams(led)
    assert set(a) == set(b) and len(a) >= 10
    for kind in a:
        assert len(a[kind]) - 1 <= len(b[kind]) <= len(a[kind]), kind
        for ka, kb in zip(a[kind], b[kind]):
            assert 0 <= kb - ka <= 1, (kind, ka, kb)  # one control period at most: the next sample


def test_the_server_leads_the_gcs_link_while_engaged():
    srv = SimServer(VEH, instance=13, lockstep=True)
    try:
        assert srv.gcs.with_sample is None and srv.api.with_sample is None
        srv.engaged = True
        assert srv.gcs.with_sample is srv.api and srv.api.with_sample is None
        assert srv.ap.links.index(srv.api) < srv.ap.links.index(srv.gcs)  # the lead is stepped first
        srv.engaged = False
        assert srv.gcs.with_sample is None
    finally:
        srv.close()


def test_a_lead_without_a_state_stream_holds_nothing_back():
    """A client that stopped the lead's state samples (ODOMETRY and ATTITUDE_QUATERNION): the led port
    sends as if unled, rather than never."""
    quiet = {**PX4.onboard_rates, "ODOMETRY": 0.0, "ATTITUDE_QUATERNION": 0.0}
    free, led = _fly(False, 1.0, quiet), _fly(True, 1.0, quiet)
    assert [w for w in led if w[1] == "gcs"] == [w for w in free if w[1] == "gcs"] != []
