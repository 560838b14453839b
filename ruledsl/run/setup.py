"""What a run needs before its first step: machine and site, the compiled ruleset, param values.

Split from :mod:`ruledsl.run` because a sweep or a comparison needs the same steps (and the same
error messages) without running anything.  Everything here raises a
:class:`~ruledsl.errors.RuledslError` for a user's mistake, never a bare traceback.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from ..errors import ConfigError, ParamError, RunError, SettingError, UsageError, did_you_mean

__all__ = ["load_configs", "load_ruleset", "param_table", "resolve_params", "split_sets"]


def _fields(model: Any) -> list[str]:
    return list(getattr(model, "model_fields", {}) or {})


def split_sets(sets: Mapping[str, Any], machine_model: Any, site_model: Any) -> tuple[dict, dict]:
    """Route ``--set`` paths to the machine or the site (see :class:`ruledsl.run.RunSpec`).

    ``machine.X`` and ``site.X`` go where they say; otherwise the first component decides (the
    machine wins when both models have it).  A path neither model knows is a SettingError (a
    ConfigError the CLI exits 2 for) with a did-you-mean over both models' top-level fields.
    """
    m_fields, s_fields = _fields(machine_model), _fields(site_model)
    machine: dict[str, Any] = {}
    site: dict[str, Any] = {}
    for path, value in sets.items():
        path = str(path).strip()
        head, _, rest = path.partition(".")
        if head == "machine" and rest:
            machine[rest] = value
        elif head == "site" and rest:
            site[rest] = value
        elif head in m_fields:
            machine[path] = value
        elif head in s_fields:
            site[path] = value
        else:
            known = [f"machine.{f}" for f in m_fields] + [f"site.{f}" for f in s_fields] + m_fields + s_fields
            hint = did_you_mean(head, known)
            raise SettingError(
                f"--set {path}: no machine or site field {head!r}{hint}; machine fields: "
                f"{', '.join(m_fields) or 'none'}; site fields: {', '.join(s_fields) or 'none'}"
            )
    return machine, site


def load_configs(pspec: Any, machine_ref: str | None, site_ref: str | None, sets: Mapping[str, Any]):
    """(machine, site) through the plant's ``config_loader``, with the ``--set`` overrides applied.

    A machine or site not named is the spec's default (``default_machine``, ``default_site``).  A
    plant without a loader gets its models' defaults; refs or overrides are then an error.
    """
    machine_model, site_model = pspec.model("machine"), pspec.model("site")
    m_sets, s_sets = split_sets(sets, machine_model, site_model)
    load = pspec.resolve("config_loader") if pspec.config_loader else None
    if load is not None:
        return (load("machine", machine_ref or pspec.default("machine"), m_sets),
                load("site", site_ref or pspec.default("site"), s_sets))
    if machine_ref or site_ref or sets:
        raise SettingError(f"plant {pspec.name!r} has no config_loader (its spec names none), so --machine, --site and --set do not apply")
    machine = machine_model() if machine_model is not None else None
    site = site_model() if site_model is not None else None
    return machine, site


def load_ruleset(path: str | Path | None, pspec: Any) -> Any:
    """``ruledsl.load(path, plant=pspec)`` with a clear error for a missing file or API."""
    if path is None:
        raise UsageError("no ruleset given")
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"ruleset file not found: {str(p)!r}")
    try:
        from .. import api
    except ModuleNotFoundError as exc:  # the language back end is not installed in this checkout
        if exc.name != "ruledsl.api":
            raise
        raise RunError("the rule-language API (ruledsl.api) is not available, so rule files cannot be loaded") from None
    return api.load(p, plant=pspec)


def param_table(compiled: Any) -> dict[str, tuple[float, str | None]]:
    """A loaded ruleset's params: ``{name: (default, unit or None)}``, ``{}`` when it has none."""
    table = getattr(compiled, "params", None) or {}
    out: dict[str, tuple[float, str | None]] = {}
    for name, entry in dict(table).items():
        if isinstance(entry, tuple):
            default, unit = (entry + (None,))[:2]
        else:
            default, unit = entry, None
        out[name] = (float(default), unit or None)
    return out


def resolve_params(compiled: Any, given: Mapping[str, Any], *,
                   label: Callable[[str], str] | None = None) -> dict[str, float]:
    """Every param of the ruleset in SI: its default, or the given value converted and judged.

    A given value is text (``"7"``: in the param's written unit; ``"7 deg"``: with a unit) or a
    number (likewise in the written unit).  An unknown name is a SettingError (a ConfigError the
    CLI exits 2 for) with a did-you-mean; a value in the wrong dimension (``7 s`` for an angle) a
    UsageError.  The values are then judged exactly as the checker judged the defaults written in
    the file (``compiled.param_values``, see :mod:`ruledsl.lang.check.values`): a value the rules cannot
    take (``fill_timeout = -5`` where the rules wait ``after fill_timeout``) is a ParamError (a
    SettingError too) naming the param, the value as given and the checker's reason, located where
    the rules use it.  ``label(name)`` is how messages name a given param: ``--param NAME`` unless
    told otherwise (a sweep plan names its field).
    """
    from ..lang.units import parse_quantity, parse_unit

    label = label or (lambda name: f"--param {name}")
    table = param_table(compiled)
    values = {name: default for name, (default, _unit) in table.items()}
    texts: dict[str, str] = {}
    for name, value in given.items():
        if name not in table:
            hint = did_you_mean(name, list(table))
            names = list(table)
            known = ", ".join(names[:12]) + (f", ... ({len(names)} in all)" if len(names) > 12 else "") if names else "none"
            raise SettingError(f"{label(name)}: the ruleset has no param {name!r}{hint}; its params: {known}")
        unit = table[name][1]
        if isinstance(value, bool):
            raise UsageError(f"{label(name)}: expected a number, got {value!r}")
        text = value if isinstance(value, str) else repr(float(value))
        q = parse_quantity(text, unit, what=label(name))
        want = parse_unit(unit)[1] if unit else parse_unit("")[1]
        if q.dim != want:
            raise UsageError(
                f"{label(name)}: {text!r} is not in the dimension of the param (written in {unit or 'no unit'})"
            )
        values[name] = float(q.value)
        texts[name] = text.strip()
    judge = getattr(compiled, "param_values", None)
    if judge is not None and given:
        try:
            judge({name: values[name] for name in given})
        except ParamError as exc:
            names = [n for n in exc.names if n in texts] or list(texts)
            shown = ", ".join(f"{label(n)} = {texts[n]}" for n in names)
            raise ParamError(f"{shown}: {exc.reason}", exc.span, names=tuple(names), reason=exc.reason) from None
    return values
