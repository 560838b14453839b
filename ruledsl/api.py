"""The public API of the language: load a rule file, evaluate a phase or a rule, run its examples.

    >>> import ruledsl
    >>> op = ruledsl.load("rulesets/short_loading_cycle.rules").operator()
    >>> inputs = op.step(0.0, signals)          # doctest: +SKIP

``load`` is the whole front half of the pipeline (parse, check against the plant's spec,
compile); the result is a :class:`~ruledsl.lang.runtime.operator.CompiledRuleset`, from which
``.operator(params)`` and ``.batch(n, params)`` make runnable operators.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping

from .lang import examples
from .lang.compile import compile_ruleset
from .lang.examples import ExampleResult, run_examples
from .lang.runtime.operator import BatchOperator, CompiledRuleset, Operator
from .plant.interface import PlantSpec, default_plant, load_plant

__all__ = [
    "BatchOperator", "CompiledRuleset", "ExampleResult", "Operator", "clear_cache", "evaluate", "load", "run_examples",
]

# How many compiled rulesets :func:`load` keeps in this process (see there).
CACHE_SIZE = 8


def resolve_spec(plant: str | PlantSpec | None) -> PlantSpec:
    """A PlantSpec as given, or the spec of the plant registered under that name (None: the default plant)."""
    if isinstance(plant, PlantSpec):
        return plant
    factory = load_plant(default_plant() if plant is None else plant)
    spec = getattr(factory, "spec", None)
    if not isinstance(spec, PlantSpec):
        spec = factory().spec
    return spec


def load(
    path_or_text: str | os.PathLike,
    *,
    plant: str | PlantSpec | None = None,
    params: Mapping[str, float] | None = None,
    cache: bool = True,
) -> CompiledRuleset:
    """Parse, check and compile a rule file (a path) or rule text (a str containing a newline).

    ``plant`` names a registered plant (or is its spec; None: the default plant): the ruleset is checked against the
    signals and inputs it offers.  ``params`` overrides param defaults (SI values).  Errors are
    :class:`~ruledsl.errors.DslSyntaxError`, :class:`~ruledsl.errors.CheckError` (with file,
    line and column) or :class:`~ruledsl.errors.ConfigError` (an unknown param).

    The file is read every time; a text this process has already loaded for the same spec (the
    same bytes under the same name) is not parsed, checked and compiled again (``cache=False``
    does it all anew; :func:`clear_cache` forgets every loaded ruleset).  A sweep's or a
    benchmark's repeated runs so pay the load once.  Errors are not kept: a file with an error
    is read and reported again on every load.
    """
    from .lang.syntax import read_file

    spec = resolve_spec(plant)
    if isinstance(path_or_text, str) and "\n" in path_or_text:
        key = ("text", path_or_text, "<text>", spec)
    else:
        data, name = read_file(os.fspath(path_or_text))
        key = ("file", data, name, spec)
    if cache:
        try:
            hash(spec)
        except TypeError:  # a plant whose spec holds something unhashable: loaded anew each time
            cache = False
    compiled = _compiled(*key) if cache else _compiled.__wrapped__(*key)
    return compiled.with_params(params)


@functools.lru_cache(maxsize=CACHE_SIZE)
def _compiled(kind: str, source: str | bytes, name: str, spec: PlantSpec) -> CompiledRuleset:
    """The ruleset ``source`` (rule text, or a file's bytes under its ``name``) parsed, checked and
    compiled for ``spec``.  Kept by its arguments: parsing, checking and compiling are
    deterministic in the text, the name the spans carry and the spec, so a kept one is what a
    fresh load would make (the same diagnostics with their spans, the same code), and a
    CompiledRuleset is frozen (``with_params`` makes a new one), so runs may share it.  An error
    is raised, not kept."""
    from .lang.check.checker import check
    from .lang.syntax import parse_bytes, parse_text

    parsed = parse_text(source, name) if kind == "text" else parse_bytes(source, name)
    return compile_ruleset(check(parsed, spec))


def clear_cache() -> None:
    """Forget the rulesets :func:`load` keeps (see there)."""
    _compiled.cache_clear()


@functools.wraps(examples.evaluate)
def evaluate(ruleset: CompiledRuleset | str, phase: str, signals: Mapping[str, float], **options) -> dict:
    # :func:`ruledsl.lang.examples.evaluate`; a str is a rule file's path, loaded with :func:`load`
    if isinstance(ruleset, str):
        ruleset = load(ruleset)
    return examples.evaluate(ruleset, phase, signals, **options)
