"""The MAVLink edge: everything the daemon says to and hears from an autopilot.

One job: turn the law's world (ENU/FLU, newtons, seconds) into MAVLink and back.
:mod:`dialect` is the one place that loads pymavlink (MAVLink 2, the ``common``
dialect with the ``thrust_body`` and PROTOCOL_VERSION extensions); :mod:`frames` is
the one place that converts ENU/FLU to NED/FRD; :mod:`urls` and :mod:`connection`
open links; :mod:`state` assembles the state from telemetry; :mod:`autopilots` holds
what differs between PX4 and ArduPilot; :mod:`commands` sends commands with retries;
:mod:`setpoints` encodes the law's output, one encoder per autopilot and mode.

May import: numpy, pymavlink (only here and in ``sim_bridge.net``), ``offboard_vtol.law``,
``offboard_vtol.vehicle``. Nothing is imported eagerly here, so ``frames`` can be used
without loading pymavlink.
"""
