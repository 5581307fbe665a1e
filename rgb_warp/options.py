"""Command-line options generated from the config dataclasses: a field with ``option(...)`` metadata is a flag.

Defaults, choices and help live once, on the field; nested dataclass fields become argument groups. Values are
validated by the dataclasses themselves (``__post_init__``), so the CLI and library users get the same errors.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import numbers
from collections.abc import Callable
from typing import Any


def option(default: Any = dataclasses.MISSING, *, help: str = "", flags: tuple[str, ...] = (),
           choices=None, parse: Callable[[str], Any] | None = None, nargs=None, default_factory=None,
           boolean: bool = False):
    """A dataclass field that is also a command-line flag (``--field-name`` unless ``flags`` says otherwise).
    ``boolean``: a --flag/--no-flag pair even where the default is not a bool (e.g. None for "auto")."""
    meta = {"cli": {"help": help, "flags": flags, "choices": choices, "parse": parse, "nargs": nargs,
                    "boolean": boolean}}
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def add_arguments(parser: argparse.ArgumentParser, cls, prefix: str = "", root=None, only=None) -> None:
    """``root``: the parser that owns the groups (argparse groups do not nest); ``only``: these fields' options
    (names), the others keep their defaults in from_args."""
    root = root or parser
    for f in dataclasses.fields(cls):
        if only is not None and f.name not in only:
            continue
        default = _default(f)
        if dataclasses.is_dataclass(default):
            add_arguments(root.add_argument_group(f.name), type(default), prefix + f.name + ".", root)
            continue
        meta = f.metadata.get("cli")
        if meta is None:
            continue
        flags = list(meta["flags"]) or ["--" + f.name.replace("_", "-")]
        kwargs = {"dest": prefix + f.name, "default": argparse.SUPPRESS, "help": _help(meta["help"], default)}
        if isinstance(default, bool) or meta["boolean"]:
            kwargs["action"] = argparse.BooleanOptionalAction
        else:
            kwargs["type"] = meta["parse"] or (type(default) if isinstance(default, (int, float, str)) else str)
            kwargs["metavar"] = f.name.upper() if meta["choices"] is None else None
            if meta["choices"] is not None:
                kwargs["choices"] = meta["choices"]
            if meta["nargs"] is not None:
                kwargs["nargs"] = meta["nargs"]
        parser.add_argument(*flags, **kwargs)


def _help(text: str, default) -> str:
    return f"{text} (default: {default})" if text else f"(default: {default})"


def from_args(cls, namespace: argparse.Namespace, prefix: str = ""):
    """An instance of ``cls`` with the fields the command line set, the dataclass's defaults elsewhere."""
    values = {}
    for f in dataclasses.fields(cls):
        default = _default(f)
        if dataclasses.is_dataclass(default):
            values[f.name] = from_args(type(default), namespace, prefix + f.name + ".")
        elif hasattr(namespace, prefix + f.name):
            values[f.name] = getattr(namespace, prefix + f.name)
    return cls(**values)


def is_number(value) -> bool:
    """A real number (Python's or NumPy's), not a bool (a bool is an int to Python: True would pass as 1 m, 1 rad or
    1 s)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def positive(kind):
    """argparse type: a number > 0."""
    def parse(text):
        value = kind(text)
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        return value

    parse.__name__ = f"positive {kind.__name__}"
    return parse


def positive_or_none(text: str) -> float | None:
    """argparse type: a number > 0, or 'none' (unset)."""
    return None if text.strip().lower() == "none" else positive(float)(text)


def fraction(text: str) -> float:
    """argparse type: a number in [0, 1]."""
    value = float(text)
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text}")
    return value


def nonnegative_or_inf(text: str) -> float:
    """argparse type: a number >= 0, or inf (no bound)."""
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0 or inf, got {text}")
    return value


def nonnegative(text: str) -> float:
    """argparse type: a finite number >= 0."""
    value = float(text)
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return value


def nonnegative_or_none(text: str) -> float | None:
    """argparse type: a finite number >= 0, or 'none' (unset)."""
    return None if text.strip().lower() == "none" else nonnegative(text)
