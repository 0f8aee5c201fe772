"""The offboard daemon: a flight's phase script and what wires it to the world.

One job: fly a scenario on an autopilot. :mod:`flight` is the phase script,
:mod:`session` the link serviced while the law streams setpoints (no socket, no
clock, no file of its own: they are injected), :mod:`daemon` wires a real
connection, the wall clock, signals and the flight's files; :mod:`status` and
:mod:`options` hold the exit codes, phases and options.

May import: everything in ``offboard_vtol`` (law, vehicle, config, link, logs).
``flight`` and ``session`` import neither sockets, ``select`` nor ``signal`` (checked
by ``make test``), so :mod:`sim_bridge.lockstep` can run them against the simulator.
"""
