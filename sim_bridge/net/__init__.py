"""The simulator's transports: UDP links and the wall-clock server of ``vtol-sim serve``.

One job: put the pure :class:`~sim_bridge.instance.SimInstance` on real sockets and
pace it against the wall clock. May import: sockets, ``select``, ``time``,
``signal``, pymavlink, and the rest of ``sim_bridge``.
"""
