"""The control law: pure, compiled functions and the :class:`Controller` object.

One job: from a state, a reference and a time, compute the paper's command
(Invernizzi, Lovera, Zaccarian) and say whether it is valid. No I/O, no clock,
no MAVLink, no files.

May import: numpy, numba, scipy, the standard library's maths, and ``law`` itself
(checked by ``make test``). Every equation is one ``@njit`` kernel that the tests
and the hot path both run; the labels beside the lines (``# eq:cont_torque``) are
the paper's, listed with their equations in ``docs/law.md``.
"""

from .controller import REASONS, Controller, ControllerOutput

__all__ = ["Controller", "ControllerOutput", "REASONS"]
