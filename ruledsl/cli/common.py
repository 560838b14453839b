"""What the run commands share: the run options generated from :class:`~ruledsl.run.spec.RunSpec`,
the one ``NAME=VALUE`` reader.

:func:`add_run_options` adds one option per RunSpec field (its flag, type, default and help come
from the field's :class:`~ruledsl.run.spec.Option`); :func:`run_settings` reads back those the user
gave, as RunSpec keyword arguments.  A field whose option is ``"own"`` (the rule file, the plant,
its options, the output) is declared by each command itself.
"""

from __future__ import annotations

import argparse
from typing import Any

from ..errors import UsageError

__all__ = ["add_run_options", "parse_assignments", "run_settings"]


def parse_assignments(items: list[str], option: str) -> dict[str, str]:
    """``["a=1", "b.c=x y"]`` -> ``{"a": "1", "b.c": "x y"}``; a missing ``=`` is a UsageError."""
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise UsageError(f"{option} {item!r}: expected NAME=VALUE")
        out[name] = value.strip()
    return out


def _value_type(name: str) -> type:
    from typing import get_type_hints

    from ..run.spec import RunSpec

    hint = get_type_hints(RunSpec)[name]
    return hint if hint in (int, float) else str


def _generated(skip: tuple[str, ...] | set[str] = ()) -> list[tuple[str, Any, Any]]:
    from ..run.spec import run_options

    return [(name, o, default) for name, o, default in run_options()
            if o.cli != "own" and o.flag is not None and name not in skip]


def add_run_options(p: argparse.ArgumentParser, *, skip: tuple[str, ...] | set[str] = ()) -> None:
    """One option per RunSpec field (but ``skip`` and the ``"own"`` ones), named by its Option.

    Every option's argparse default is None (not given: the run's default, shown in the help), so
    :func:`run_settings` hands on only what the user said.
    """
    for name, o, default in _generated(skip):
        kw: dict[str, Any] = {"dest": name, "default": None}
        text = o.help
        if o.cli == "value":
            kw.update(type=_value_type(name), metavar=o.metavar)
            if default is not None:
                text += f" (default: {default:g})" if isinstance(default, float) else f" (default: {default})"
        elif o.cli == "assign":
            kw.update(action="append", metavar=o.metavar)
        elif o.cli == "switch":
            kw.update(action="store_const", const=True)
        elif o.cli == "no":
            kw.update(action="store_const", const=False)
        else:  # pragma: no cover - a new kind of option
            raise ValueError(f"RunSpec.{name}: unknown option kind {o.cli!r}")
        p.add_argument(o.flag, help=text, **kw)


def run_settings(args: argparse.Namespace, *, skip: tuple[str, ...] | set[str] = ()) -> dict[str, Any]:
    """RunSpec keyword arguments of the generated options the user gave (``NAME=VALUE`` ones read)."""
    out: dict[str, Any] = {}
    for name, o, _default in _generated(skip):
        v = getattr(args, name, None)
        if v is None:
            continue
        out[name] = parse_assignments(v, o.flag) if o.cli == "assign" else v
    return out
