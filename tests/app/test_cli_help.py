"""Every option of every command says what it does and shows its default in --help."""

import argparse
import importlib
from unittest import mock

import pytest

COMMANDS = [
    ("offboard_vtol.cli.main", ["fly", "x.yaml"]),
    ("sim_bridge.cli", ["run", "x.yaml"]),
    ("offboard_vtol.cli.log", ["info", "x"]),
    ("offboard_vtol.cli.check", ["x.yaml"]),
]


def parser_of(module: str, argv: list) -> argparse.ArgumentParser:
    captured = {}

    def fake(self, args=None, namespace=None):
        captured["p"] = self
        raise SystemExit(0)

    with mock.patch.object(argparse.ArgumentParser, "parse_args", fake):
        with pytest.raises(SystemExit):
            importlib.import_module(module).main(argv)
    return captured["p"]


def options(p: argparse.ArgumentParser, name: str):
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for n, sp in a.choices.items():
                yield from options(sp, f"{name} {n}")
        elif a.option_strings and not isinstance(a, argparse._HelpAction):
            yield name, p, a


@pytest.mark.parametrize("module,argv", COMMANDS)
def test_every_option_has_help_and_shows_its_default(module, argv):
    p = parser_of(module, argv)
    for name, parser, a in options(p, module):
        assert a.help, f"{name} {a.option_strings}: no help text"
        shown = "%(default)" in a.help or issubclass(parser.formatter_class, argparse.ArgumentDefaultsHelpFormatter)
        if a.default not in (None, False, argparse.SUPPRESS) and a.required is False:
            assert shown, f"{name} {a.option_strings}: default {a.default!r} not shown"
