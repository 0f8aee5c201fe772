"""Kept for old habits: ``vtol-sim reproduce --update-docs`` (see sim_bridge/reproduce.py)."""

import sys

from sim_bridge.cli import main

if __name__ == "__main__":
    sys.exit(main(["reproduce", "--update-docs", *sys.argv[1:]]))
