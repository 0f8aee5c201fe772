"""Commands to the autopilot with MAVSDK's retry policy, and parameter reads, without blocking the stream.

:class:`CommandClient` keeps the commands in flight: :meth:`CommandClient.start`
sends COMMAND_LONG and returns a :class:`Pending`; COMMAND_ACKs resolve it
(:meth:`CommandClient.on_ack`); :meth:`CommandClient.tick` resends an unanswered one
after ``timeout`` seconds, up to ``retries`` times, then gives up. The caller keeps
servicing its link meanwhile (the setpoint stream never pauses for a command).
Time is the caller's clock, passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .dialect import mavlink

__all__ = ["CommandClient", "Pending", "ParamRead", "RETRIES", "TIMEOUT_S"]

TIMEOUT_S = 0.5  # s per try (MAVSDK's DEFAULT_TIMEOUT_S)
RETRIES = 3  # resends after the first try (MAVSDK's DEFAULT_RETRIES)


@dataclass
class Pending:
    command: int
    params: list
    result: int | None = None  # MAV_RESULT once acknowledged
    sent_at: float = -math.inf  # clock s of the last send
    tries: int = 0
    gave_up: bool = False

    @property
    def done(self) -> bool:
        return self.result is not None or self.gave_up


@dataclass
class ParamRead:
    name: str
    value: float | None = None
    write: float | None = None  # PARAM_SET this value (the float field, as the autopilot encodes it), or read
    ptype: int = 9  # MAV_PARAM_TYPE of a write
    sent_at: float = -math.inf
    tries: int = 0
    gave_up: bool = False
    done: bool = field(default=False)


class CommandClient:
    """Commands and parameter reads to ``target = (system, component)`` through ``send(msg)``."""

    def __init__(
        self, send, target_system: int, target_component: int = 1, timeout: float = TIMEOUT_S, retries: int = RETRIES
    ):
        self.send = send
        self.target_system, self.target_component = target_system, target_component
        self.timeout, self.retries = timeout, retries
        self.pending: dict[int, Pending] = {}
        self.params: dict[str, ParamRead] = {}

    def start(self, command: int, params, now: float) -> Pending:
        """Send ``command`` with its seven parameters; a newer one of the same id replaces an older one."""
        p = Pending(command, [float(v) for v in params] + [0.0] * (7 - len(params)))
        self.pending[command] = p
        self._send(p, now)
        return p

    def fire(self, command: int, params) -> None:
        """Send once, wait for nothing."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        self.send(mavlink.MAVLink_command_long_message(self.target_system, self.target_component, command, 0, *p))

    def read_param(self, name: str, now: float) -> ParamRead:
        r = ParamRead(name)
        self.params[name] = r
        self._send_read(r, now)
        return r

    def write_param(self, name: str, field: float, ptype: int, now: float) -> ParamRead:
        """PARAM_SET (retried like a read); done with the PARAM_VALUE the autopilot echoes."""
        r = ParamRead(name, write=float(field), ptype=int(ptype))
        self.params[name] = r
        self._send_read(r, now)
        return r

    def _send(self, p: Pending, now: float) -> None:
        self.send(
            mavlink.MAVLink_command_long_message(
                self.target_system, self.target_component, p.command, p.tries, *p.params
            )
        )  # confirmation = attempt
        p.tries += 1
        p.sent_at = now

    def _send_read(self, r: ParamRead, now: float) -> None:
        ts, tc, name = self.target_system, self.target_component, r.name.encode()
        if r.write is not None:
            self.send(mavlink.MAVLink_param_set_message(ts, tc, name, r.write, r.ptype))
        else:
            self.send(mavlink.MAVLink_param_request_read_message(ts, tc, name, -1))
        r.tries += 1
        r.sent_at = now

    def on_ack(self, msg) -> None:
        p = self.pending.get(msg.command)
        if p is not None and p.result is None and msg.result != mavlink.MAV_RESULT_IN_PROGRESS:
            p.result = msg.result
            del self.pending[msg.command]

    def on_param(self, msg) -> None:
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="replace")
        r = self.params.pop(name.split("\0", 1)[0], None)
        if r is not None:
            r.value = float(msg.param_value)  # a float as sent (ArduPilot: a C cast)
            r.done = True

    def tick(self, now: float) -> None:
        """Resend what is due; give up on what has used its tries."""
        for cmd, p in list(self.pending.items()):
            if now - p.sent_at >= self.timeout:
                if p.tries > self.retries:
                    p.gave_up = True
                    del self.pending[cmd]
                else:
                    self._send(p, now)
        for name, r in list(self.params.items()):
            if now - r.sent_at >= self.timeout:
                if r.tries > self.retries:
                    r.gave_up = r.done = True
                    del self.params[name]
                else:
                    self._send_read(r, now)
