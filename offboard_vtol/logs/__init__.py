"""Flight logs: the flight record and its summary, figures, tlog, MCAP, ULog, CSV, info.

One job: write what a flight did and read back what any flight (ours, PX4's,
ArduPilot's) recorded. Readers keep going as far as a file is readable and report
where and why they stopped (:class:`ReadReport`); converters write what was read.

May import: numpy, mcap, matplotlib (figures only), ``offboard_vtol.law``,
``offboard_vtol.config``, ``offboard_vtol.link`` (the dialect and ``frames``).
"""

from .columns import log_columns
from .csvout import mcap2csv, tlog2csv
from .info import info
from .mcapfile import McapRecorder, read_mcap
from .report import LogError, ReadReport, kind_of
from .tlog import TlogWriter, msg_dict, read_tlog, tlog2mcap
from .ulog import ulog2mcap

__all__ = [
    "ReadReport",
    "LogError",
    "kind_of",
    "read_tlog",
    "msg_dict",
    "read_mcap",
    "tlog2mcap",
    "tlog2csv",
    "mcap2csv",
    "ulog2mcap",
    "log_columns",
    "info",
    "McapRecorder",
    "TlogWriter",
]
