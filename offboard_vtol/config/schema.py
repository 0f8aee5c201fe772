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

    def integer(self, k: str, default: Any = ..., *, ge=None) -> int:
        v = self.raw(k, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(k, "expected an integer")
        if ge is not None and v < ge:
            raise self.error(k, f"must be >= {ge}")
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


def read_yaml(path) -> Any:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ConfigError(path, "<file>", str(path), f"cannot read: {e.strerror or e}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(path, "<file>", str(path), f"not valid YAML: {e}") from None


def frozen_array(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def check_symmetric(sec: Section, k: str, A: np.ndarray) -> None:
    if not np.allclose(A, A.T, atol=1e-12):
        raise sec.error(k, "must be symmetric")
