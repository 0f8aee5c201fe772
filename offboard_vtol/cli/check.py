"""``vtol-check SCENARIO.yaml [--json]``: the trackability analysis of a scenario.

Exit codes: 0 the scenario can be flown; 1 it cannot be flown safely (Prop 2
broken, thrust above the vehicle's maximum); 2 a configuration error.
A cone infeasibility window is reported, not fatal.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys

from ..config import ConfigError, load_scenario
from ..law.trackability import analyze
from . import setup_logging

log = logging.getLogger("vtol-check")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="vtol-check", description=__doc__.splitlines()[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("scenario", metavar="SCENARIO.yaml", help="scenario file")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    ap.add_argument("-v", "--verbose", action="store_true", help="debug logging to stderr")
    args = ap.parse_args(argv)
    setup_logging(args.verbose)
    try:
        sc = load_scenario(args.scenario, check_prop2=False)
    except ConfigError as e:
        print(f"vtol-check: {e}", file=sys.stderr)
        return 2
    rep = analyze(sc)
    if args.json:
        print(json.dumps(rep.as_dict()))
    else:
        print(rep.table())
    return 0 if rep.safe else 1


if __name__ == "__main__":
    sys.exit(main())
