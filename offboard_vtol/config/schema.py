"""The YAML schema machinery: :class:`Section` reads a mapping key by key and validates each value.

Every configuration error is a :class:`ConfigError` naming the file, the key (dotted
from the root, ``rotors.k_f``) and the value. Unknown keys are errors (``finish``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = ["ConfigError", "Section", "read_yaml", "frozen_array", "check_symmetric"]


class ConfigError(ValueError):
    """A configuration error: ``file: key = value: reason``."""

    def __init__(self, file, key: str, value: Any, reason: str):
        self.file, self.key, self.value, self.reason = str(file), key, value, reason
        super().__init__(f"{file}: {key} = {value!r}: {reason}")


# ----------------------------------------------------------------------------- helpers
class Section:
    """A mapping being read: tracks the keys used so that unknown keys are errors."""

    def __init__(self, data: Any, file, prefix: str = ""):
        self.file, self.prefix = file, prefix
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(file, prefix.rstrip(".") or "<root>", data, "expected a mapping")
        self.data = data
        self.used: set[str] = set()

    def key(self, k: str) -> str:
        return f"{self.prefix}{k}"

    def error(self, k: str, reason: str) -> ConfigError:
        return ConfigError(self.file, self.key(k), self.data.get(k), reason)

    def has(self, k: str) -> bool:
        return k in self.data

    def raw(self, k: str, default: Any = ...) -> Any:
        self.used.add(k)
        if k not in self.data:
            if default is ...:
                raise ConfigError(self.file, self.key(k), None, "required key is missing")
            return default
        return self.data[k]

    def number(self, k: str, default: Any = ..., *, gt=None, ge=None, lt=None, le=None) -> float:
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise self.error(k, "expected a finite number")
        v = float(v)
        for bound, ok, word in (
            (gt, lambda a, b: a > b, ">"),
            (ge, lambda a, b: a >= b, ">="),
            (lt, lambda a, b: a < b, "<"),
            (le, lambda a, b: a <= b, "<="),
        ):
            if bound is not None and not ok(v, bound):
                raise self.error(k, f"must be {word} {bound}")
        return v

    def integer(self, k: str, default: Any = ..., *, ge=None, le=None) -> int:
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(k, "expected an integer")
        if ge is not None and v < ge:
            raise self.error(k, f"must be >= {ge}")
        if le is not None and v > le:
            raise self.error(k, f"must be <= {le}")
        return v

    def boolean(self, k: str, default: Any = ...) -> bool:
        v = self.raw(k, default)
        if not isinstance(v, bool):
            raise self.error(k, "expected true or false")
        return v

    def string(self, k: str, default: Any = ..., *, choices=None) -> str:
        v = self.raw(k, default)
        if not isinstance(v, str):
            raise self.error(k, "expected a string")
        if choices is not None and v not in choices:
            raise self.error(k, f"must be one of {', '.join(choices)}")
        return v

    def vector(self, k: str, n: int, default: Any = ...) -> tuple[float, ...]:
        v = self.raw(k, default)
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise self.error(k, f"expected a list of {n} numbers") from None
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise self.error(k, f"expected a list of {n} finite numbers")
        return tuple(float(x) for x in a)

    def matrix3(self, k: str, default: Any = ...) -> np.ndarray:
        """A 3x3 matrix given as a 3-list (its diagonal) or a nested 3x3 list."""
        v = self.raw(k, default)
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise self.error(k, "expected a 3-list (diagonal) or a 3x3 nested list") from None
        if a.shape == (3,):
            a = np.diag(a)
        if a.shape != (3, 3) or not np.all(np.isfinite(a)):
            raise self.error(k, "expected a 3-list (diagonal) or a 3x3 nested list of finite numbers")
        return a

    def section(self, k: str, default: Any = ...) -> Section:
        return Section(self.raw(k, default), self.file, f"{self.key(k)}.")

    def finish(self) -> None:
        unknown = [k for k in self.data if k not in self.used]
        if unknown:
            k = unknown[0]
            raise ConfigError(self.file, self.key(k), self.data[k], "unknown key")


MAX_FILE_BYTES = 1 << 20  # a configuration file larger than 1 MiB is refused unread
MAX_DEPTH = 32  # nesting of mappings and sequences
MAX_ALIASES = 16  # YAML aliases (*ref) in one file: no billion laughs


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader with a nesting and an alias budget, checked while composing
    (before anything is built): a deep or self-multiplying document is refused, not expanded."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._aliases = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise yaml.YAMLError(f"more than {MAX_ALIASES} aliases")
            return super().compose_node(parent, index)
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise yaml.YAMLError(f"nested deeper than {MAX_DEPTH} levels")
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def read_yaml(path) -> Any:
    """Read a YAML file as bytes (at most :data:`MAX_FILE_BYTES`), decode UTF-8, load safely
    within the nesting and alias budgets; every failure is a :class:`ConfigError`."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        raise ConfigError(path, "<file>", str(path), f"cannot read: {e.strerror or e}") from None
    if len(data) > MAX_FILE_BYTES:
        raise ConfigError(path, "<file>", str(path), f"larger than {MAX_FILE_BYTES} bytes: not a configuration file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(path, "<file>", str(path), f"not UTF-8 text (byte {e.start}: {data[e.start]:#04x})") from None
    try:
        loader = _BoundedLoader(text)
        try:
            return loader.get_single_data()
        finally:
            loader.dispose()
    except yaml.YAMLError as e:
        raise ConfigError(path, "<file>", str(path), f"not valid YAML: {e}") from None
    except RecursionError:
        raise ConfigError(path, "<file>", str(path), f"nested deeper than {MAX_DEPTH} levels") from None


def frozen_array(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def check_symmetric(sec: Section, k: str, A: np.ndarray) -> None:
    if not np.allclose(A, A.T, atol=1e-12):
        raise sec.error(k, "must be symmetric")
