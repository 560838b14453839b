"""Machine and site configurations: built-in TOML files, user files that extend them, ``--set``.

``load_config(kind, ref, overrides)`` is the ``config_loader`` of the wheel-loader plants (see
``ruledsl.plant.PlantSpec``).  ``kind`` is ``"machine"`` or ``"site"``; ``ref`` is

* ``None``: the default built-in (``medium`` for machines, ``default`` for sites);
* a built-in name: a file ``plants/machines/NAME.toml`` or ``plants/sites/NAME.toml``, found with
  :mod:`importlib.resources` so it works from an installed wheel too;
* a file path.

A file may say ``extends = "medium"`` (a built-in name) or ``extends = "base.toml"`` (a file,
relative to the extending file).  Tables merge recursively, the extending file winning key by key;
arrays and scalars are replaced whole.  Cycles in the ``extends`` chain are an error.

``overrides`` maps a dotted field path to a value text from the command line
(``--set engine.inertia_kgm2=3``).  The text is parsed as a TOML value (number, boolean, array,
quoted string); text that is not valid TOML is taken as a bare string, so ``--set name=mine``
works.  An unknown path gets a did-you-mean.

Every mistake raises :class:`ruledsl.errors.ConfigError` naming the file (or ``--set``) and the
field path, with the line of the offending key where it can be found, e.g.
``medium.toml:31: error: field 'engine.inertia_kgm2': Input should be greater than 0``.
The models (``plants.machine``) refuse non-finite numbers, values out of their physical range and
fields that disagree with each other; an error across fields is shown at the field it names and
blamed on the file or ``--set`` that last set any of the fields it compares.  A mistake that is
only in the overrides or in the name of a built-in is a :class:`ruledsl.errors.SettingError` (a
ConfigError the command line exits 2 for); one in a file is a plain ConfigError (exit 1).

A file that is not a valid config is never echoed: a TOML syntax error gives its line and column
and tomllib's reason with any keys or characters of the file left out, and only a file that parses
as TOML has the line of an offending field quoted under the message.  A file over
:data:`MAX_BYTES` is refused unread.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from ruledsl.errors import ConfigError, Diagnostic, SettingError, Span, did_you_mean, toml_error

from .machine import Machine, Site

__all__ = ["DEFAULTS", "KINDS", "MAX_BYTES", "builtin_path", "field_paths", "list_builtins", "load_config",
           "parse_value"]

KINDS: dict[str, type[BaseModel]] = {"machine": Machine, "site": Site}
#: The built-in machine and site used when none is named; the specs' ``default_machine`` and
#: ``default_site`` (:mod:`plants.hooks`) read them here.
DEFAULTS: dict[str, str] = {"machine": "medium", "site": "default"}
_FOLDERS = {"machine": "machines", "site": "sites"}
SET_SOURCE = "--set"
MAX_BYTES = 1 << 20  # a machine file is a few kB


# ---------------------------------------------------------------------------------------------
# Built-ins


def _folder(kind: str):
    return resources.files("plants").joinpath(_FOLDERS[kind])


def list_builtins(kind: str) -> list[str]:
    """The names of the built-in configurations of ``kind`` ("machine" or "site"), sorted."""
    _check_kind(kind)
    names = [p.name[: -len(".toml")] for p in _folder(kind).iterdir() if p.name.endswith(".toml")]
    return sorted(names)


def builtin_path(kind: str, name: str) -> Path | None:
    """The file of built-in ``name``, or None when there is no such built-in."""
    _check_kind(kind)
    p = _folder(kind).joinpath(f"{name}.toml")
    return Path(str(p)) if p.is_file() else None


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise ConfigError(f"unknown configuration kind {kind!r}; expected one of {', '.join(KINDS)}")


# ---------------------------------------------------------------------------------------------
# Reading one file


@dataclass
class _Layer:
    """One file of an ``extends`` chain: its data and what it is called in messages."""

    label: str  # "medium.toml (built-in machine)" or the path as the user wrote it
    path: Path
    text: str
    data: dict[str, Any]
    keys: set[str] = field(default_factory=set)  # dotted paths of the values this layer sets


def _display(path: Path, builtin: bool) -> str:
    return f"{path.parent.name}/{path.name}" if builtin else str(path)


def _read_toml(path: Path, label: str) -> tuple[str, dict[str, Any]]:
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read {label}: {exc.strerror or exc}", Span(file=label)) from None
    if len(raw) > MAX_BYTES:
        raise ConfigError(f"{label} is not a configuration file: over {MAX_BYTES} bytes", Span(file=label))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{label} is not UTF-8 text (byte {exc.start})", Span(file=label)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise toml_error(exc, label, text, what="TOML syntax error") from None  # no text of the file
    except RecursionError:
        raise ConfigError(f"{label} is not a configuration file: nested too deeply", Span(file=label)) from None
    return text, data


def _flatten(data: dict[str, Any], prefix: str = "") -> set[str]:
    """Every dotted path of a value a TOML document sets (the leaves, not the tables that hold them:
    a file with an ``[engine]`` table does not set every engine field)."""
    out: set[str] = set()
    for k, v in data.items():
        p = f"{prefix}{k}"
        if isinstance(v, dict):
            out |= _flatten(v, p + ".")
        else:
            out.add(p)
    return out


def _merge(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """Tables merge recursively; everything else in ``top`` replaces ``base``."""
    out = dict(base)
    for k, v in top.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def _resolve_ref(kind: str, ref: str | Path, relative_to: Path | None) -> tuple[Path, str, bool]:
    """(path, label, is_builtin) of a reference: a built-in name first, then a file path."""
    text = str(ref)
    looks_like_file = text.endswith(".toml") or "/" in text or "\\" in text or isinstance(ref, Path)
    if not looks_like_file:
        p = builtin_path(kind, text)
        if p is not None:
            return p, _display(p, True), True
    path = Path(text).expanduser()
    if relative_to is not None and not path.is_absolute():
        path = relative_to / path
    if path.is_file():
        return path, str(path), False
    names = list_builtins(kind)
    hint = did_you_mean(text, names)
    where = f" (relative to {relative_to})" if relative_to is not None and not Path(text).is_absolute() else ""
    what = f"no file {str(path)!r}{where}" if looks_like_file else f"no built-in {kind} {text!r} and no file {str(path)!r}{where}"
    error = ConfigError if looks_like_file else SettingError  # a misspelt name, not a file
    raise error(f"{what}{hint}; built-in {kind}s: {', '.join(names) or 'none'}")


def _load_chain(kind: str, ref: str | Path) -> list[_Layer]:
    """The layers from the root of the extends chain to ``ref`` itself."""
    chain: list[_Layer] = []
    seen: list[Path] = []
    current: str | Path = ref
    relative_to: Path | None = None
    while True:
        try:
            path, label, _builtin = _resolve_ref(kind, current, relative_to)
        except ConfigError as exc:
            if not chain:
                raise
            raise ConfigError(f"field 'extends': {exc.message}", _locate(chain[-1], "extends")) from None
        real = path.resolve()
        if real in seen:
            loop = " -> ".join([layer.label for layer in chain] + [label])
            raise ConfigError(f"field 'extends': the extends chain forms a cycle: {loop}", _locate(chain[-1], "extends"))
        seen.append(real)
        try:
            text, data = _read_toml(path, label)
        except ConfigError as exc:
            if not chain:
                raise
            raise ConfigError(f"{exc.message} (extended by {chain[-1].label})", exc.span) from None
        layer = _Layer(label=label, path=path, text=text, data=data)
        chain.append(layer)
        parent = data.pop("extends", None)
        layer.keys = _flatten(data)
        if parent is None:
            break
        if not isinstance(parent, str) or not parent:
            raise ConfigError(
                "field 'extends': must be a built-in name or a file path (a string)",
                _locate(layer, "extends"),
            )
        current, relative_to = parent, path.parent
    chain.reverse()
    return chain


# ---------------------------------------------------------------------------------------------
# Field paths of a model, for --set and did-you-mean


def _submodel(annotation: Any) -> type[BaseModel] | None:
    return annotation if isinstance(annotation, type) and issubclass(annotation, BaseModel) else None


def field_paths(model: type[BaseModel], prefix: str = "") -> list[str]:
    """Every dotted field path of ``model``: nested tables and their leaves, in declaration order."""
    out: list[str] = []
    for name, info in model.model_fields.items():
        p = f"{prefix}{name}"
        out.append(p)
        sub = _submodel(info.annotation)
        if sub is not None:
            out.extend(field_paths(sub, p + "."))
    return out


def _leaf_model(model: type[BaseModel], parts: list[str]) -> tuple[type[BaseModel] | None, bool]:
    """Walk ``parts`` through the model; return (model at the end if it is a table, path valid)."""
    cur: type[BaseModel] | None = model
    for part in parts:
        if cur is None or part not in cur.model_fields:
            return None, False
        cur = _submodel(cur.model_fields[part].annotation)
    return cur, True


def parse_value(text: Any) -> Any:
    """A ``--set`` value: TOML scalar or array; text that is not TOML stays a string."""
    if not isinstance(text, str):
        return text
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def _apply_overrides(kind: str, data: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    model = KINDS[kind]
    data = _merge({}, data)  # a deep-enough copy: tables are rebuilt on the way down
    for path, text in overrides.items():
        parts = [p for p in str(path).split(".")]
        sub, ok = _leaf_model(model, parts)
        if not ok or any(not p for p in parts):
            hint = did_you_mean(str(path), field_paths(model))
            raise SettingError(f"{SET_SOURCE} {path}: unknown {kind} field {path!r}{hint}")
        value = parse_value(text)
        if sub is not None and not isinstance(value, dict):
            fields = ", ".join(list(sub.model_fields)[:8])
            raise SettingError(
                f"{SET_SOURCE} {path}: {path!r} is a table, not a value; set one of its fields "
                f"({path}.{{{fields}, ...}})"
            )
        node = data
        for part in parts[:-1]:
            child = node.get(part)
            child = dict(child) if isinstance(child, dict) else {}
            node[part] = child
            node = child
        node[parts[-1]] = value
    return data


# ---------------------------------------------------------------------------------------------
# Locating a field in a file, for messages


_HEADER = re.compile(r"^\s*\[\s*([A-Za-z0-9_.\-\s\"']+?)\s*\]\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_.\-\"']+?)\s*=")


def _norm(key: str) -> str:
    return ".".join(p.strip().strip("\"'") for p in key.split("."))


def _locate(layer: _Layer, path: str) -> Span:
    """The span of the line that sets ``path`` (or its closest enclosing table) in ``layer``."""
    lines = layer.text.splitlines()
    table = ""
    best: tuple[int, int] | None = None  # (length of matched prefix, line number)
    target = path.split(".")
    for n, line in enumerate(lines, start=1):
        h = _HEADER.match(line)
        if h and not line.lstrip().startswith("[["):
            table = _norm(h.group(1))
            full = table.split(".")
        else:
            k = _KEY.match(line)
            if not k:
                continue
            full = ([*table.split(".")] if table else []) + _norm(k.group(1)).split(".")
        common = 0
        for a, b in zip(full, target):
            if a != b:
                break
            common += 1
        on_the_way = common == len(full) or common == len(target)  # this line leads to the field
        if on_the_way and (best is None or common > best[0]):
            best = (common, n)
    if best is None:
        return Span(file=layer.label)
    n = best[1]
    src = lines[n - 1]
    col = len(src) - len(src.lstrip()) + 1
    return Span(file=layer.label, line=n, column=col, source_line=src)


def _loc_path(loc: tuple[Any, ...]) -> tuple[str, str]:
    """(dotted path of tables and keys, display path with list indices like ``a.b[3]``)."""
    keys: list[str] = []
    shown = ""
    for part in loc:
        if isinstance(part, int):
            shown += f"[{part}]"
        else:
            keys.append(str(part))
            shown += ("." if shown else "") + str(part)
    return ".".join(keys), shown


def _touches(keys, path: str) -> bool:
    """Does a key in ``keys`` set ``path``, something inside it, or a table that holds it?"""
    return any(k == path or k.startswith(path + ".") or path.startswith(k + ".") for k in keys)


def _owner(chain: list[_Layer], sets: dict[str, Any], paths: list[str]) -> _Layer | None:
    """The layer that last set any of ``paths`` or something inside them (None: a --set did)."""
    if any(p and _touches(sets, p) for p in paths):
        return None
    for layer in reversed(chain):
        if any(not p or _touches(layer.keys, p) for p in paths):
            return layer
    return chain[-1]


def _where(err: dict[str, Any]) -> tuple[tuple[Any, ...], list[str]]:
    """(location shown, dotted paths involved) of one pydantic error.

    A check across fields (``plants.machine.inconsistent``) is raised by the model that holds them;
    its context names the field to show and the fields compared with it.
    """
    loc = tuple(err.get("loc", ()))
    ctx = err.get("ctx") or {}
    if err.get("type") != "inconsistent" or "field" not in ctx:
        return loc, [_loc_path(loc)[0]]
    base = [str(part) for part in loc if not isinstance(part, int)]
    involved = [".".join([*base, f]) for f in (ctx["field"], *ctx.get("others", ()))]
    return (*loc, *str(ctx["field"]).split(".")), involved


def _validation_error(kind: str, exc: ValidationError, chain: list[_Layer], sets: dict[str, Any]) -> ConfigError:
    """One ConfigError for every invalid field; each names its file (or ``--set``) and field path.

    A SettingError when every one comes from a ``--set``: the files are fine, the command line is not.
    """
    model = KINDS[kind]
    diags: list[Diagnostic] = []
    from_sets = True
    for err in exc.errors(include_url=False):
        loc, involved = _where(err)
        keys, shown = _loc_path(loc)
        msg = err.get("msg", "invalid value")
        if err.get("type") == "extra_forbidden":
            parent, _, leaf = keys.rpartition(".")
            sub = _leaf_model(model, parent.split("."))[0] if parent else model
            names = list(sub.model_fields) if sub is not None else []
            msg = "unknown field" + did_you_mean(leaf, names)
            if names:
                msg += f"; the fields here are {', '.join(names)}"
        msg = msg.removeprefix("Value error, ")
        owner = _owner(chain, sets, involved)
        if owner is None:
            set_key = next(k for k in sets if any(p and _touches([k], p) for p in involved))
            diags.append(Diagnostic("error", f"{SET_SOURCE} {set_key}={sets[set_key]}: field {shown!r}: {msg}"))
        else:
            from_sets = False
            span = _locate(owner, keys) if keys else Span(file=owner.label)
            diags.append(Diagnostic("error", f"field {shown!r}: {msg}", span))
    first = diags[0]
    error = SettingError if from_sets else ConfigError
    return error(first.message, first.span, diagnostics=diags if len(diags) > 1 else None)


# ---------------------------------------------------------------------------------------------
# The loader


def load_config(kind: str, ref: str | Path | None = None, overrides: dict[str, Any] | None = None) -> BaseModel:
    """Load a machine or site: a built-in name, a file (which may extend another), plus overrides.

    Returns a validated :class:`plants.machine.Machine` or :class:`plants.machine.Site`.  A file
    that does not set ``name`` is named after its file (``my_loader.toml`` -> ``my_loader``).
    Raises :class:`ConfigError` naming the file (or ``--set``) and the field path.
    """
    _check_kind(kind)
    chain = _load_chain(kind, DEFAULTS[kind] if ref is None or ref == "" else ref)
    data: dict[str, Any] = {}
    for layer in chain:
        data = _merge(data, layer.data)
    if "name" not in chain[-1].data:
        data["name"] = chain[-1].path.stem
    sets = dict(overrides or {})
    data = _apply_overrides(kind, data, sets)
    try:
        return KINDS[kind].model_validate(data)
    except ValidationError as exc:
        raise _validation_error(kind, exc, chain, sets) from None
