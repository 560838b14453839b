"""The plant interface: what a machine model offers the operator and the runner.

Borrowed from FMI co-simulation and Gymnasium.  A plant is any object with

* ``spec``: a :class:`PlantSpec` naming every signal it offers (unit, range, whether a human can
  sense it), every input it accepts, its machine and site parameter models (pydantic) and the
  largest communication step it accepts;
* ``reset(machine, site, *, seed) -> StepResult``: start a new episode and return the first
  observation at ``t = 0``;
* ``step(inputs, h) -> StepResult``: hold ``inputs`` constant over ``[t, t + h)`` (zero-order
  hold) and return the observation at exactly ``t + h``.  The plant may sub-step internally;
* ``close()``: release resources; calling it twice is harmless.

Input policy (every plant follows it, :func:`ruledsl.plant.conformance.check_plant` tests it):

* ``inputs`` must hold every input of the spec.  A continuous input must be a finite number inside
  ``[low, high]``, with a tolerance of 1e-9 for rounding; a discrete input (``gear``) must be one
  of its ``choices``.  Anything else raises :class:`~ruledsl.errors.PlantInputError`: the plant
  does not clamp silently.  (The runner clamps operator outputs to the ranges before stepping.)
* ``h`` must be finite, ``> 0`` and ``<= spec.max_step`` (with the same 1e-9 tolerance), else
  :class:`~ruledsl.errors.PlantInputError`.
* ``step`` before ``reset``, or after ``close``, raises :class:`~ruledsl.errors.PlantError`.
* A failure of the model itself (NaN, solver failure, tipped machine, jammed bucket) is not an
  exception: the step returns ``status="failed"`` with a ``reason``; later steps raise
  :class:`~ruledsl.errors.PlantError` until ``reset``.

This module knows nothing of wheel loaders; the wheel-loader contract lives in ``plants``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, runtime_checkable

from ..errors import PlantInputError, did_you_mean

__all__ = [
    "HOOKS",
    "Input",
    "Kpi",
    "Plant",
    "PlantSpec",
    "Signal",
    "StepResult",
    "default_plant",
    "load_plant",
    "plant_names",
    "plant_refusal",
    "validate_inputs",
    "validate_step",
]

Status = Literal["ok", "terminated", "failed"]
TOL = 1e-9
#: The spec's hooks: each a Python callable (or None).
HOOKS = ("kpis", "figures", "config_loader", "compare_figures", "task", "config_names")


@dataclass(frozen=True)
class Signal:
    """One value a plant reports.

    ``sensed`` says whether a human operator can perceive it (see, hear, feel).  Rules may read
    only sensed signals unless the rule file says ``allow unsensed``.  ``kind`` is ``"float"`` or
    ``"bool"`` (reported as 0.0 / 1.0).  Values are SI; ``unit`` names the SI unit.
    """

    name: str
    unit: str
    low: float
    high: float
    sensed: bool
    doc: str = ""
    kind: Literal["float", "bool"] = "float"


@dataclass(frozen=True)
class Input:
    """One operator input a plant accepts.

    A continuous input has ``low``/``high``; a discrete one has ``choices`` (and ``low``/``high``
    are ignored).  ``neutral`` is the value of a lever left alone (0 throttle, gear ``"N"``).
    """

    name: str
    unit: str
    low: float
    high: float
    neutral: float | str
    doc: str = ""
    choices: tuple[str, ...] | None = None

    @property
    def discrete(self) -> bool:
        return self.choices is not None


@dataclass(frozen=True)
class Kpi:
    """A headline KPI of a plant: a key of its summary and how a person reads it.

    ``ruledsl compare`` lists the headline KPIs first, in the spec's order; ``ruledsl run``'s result
    table shows those with ``table`` as ``label unit`` columns, the value times ``scale`` with
    ``digits`` decimals; a KPI spread over operators or samples reports those with ``spread``.
    """

    name: str
    label: str = ""
    unit: str = ""
    scale: float = 1.0
    digits: int = 2
    table: bool = False
    spread: bool = False

    @property
    def heading(self) -> str:
        return f"{self.label or self.name} {self.unit}".strip()


@dataclass(frozen=True)
class PlantSpec:
    name: str
    signals: tuple[Signal, ...]
    inputs: tuple[Input, ...]
    max_step: float
    # The machine and site parameter models (pydantic classes, extra="forbid"), each the class or a
    # function of no arguments that imports and returns it (so reading a spec, ``ruledsl check``,
    # need not import pydantic); ``spec.model("machine")`` gives the class either way.
    machine_model: type | Callable[[], type] | None = None
    site_model: type | Callable[[], type] | None = None
    doc: str = ""
    # The hooks (:data:`HOOKS`) are Python callables: a plant whose hook lives in a heavy module
    # passes a small function that imports it when called.  ``kpis(timeseries rows of one cycle, *,
    # machine, site, rate) -> dict`` turns a cycle's rows into KPIs; ``figures(df, summary, out_dir,
    # *, machine, site) -> list[Path]`` draws the plant's figures.  The runner averages each
    # numeric KPI over the completed cycles except those the function lists in its attributes
    # ``not_averaged`` (instants: no run-level value) and ``per_run`` (settings of the run, the same
    # in every cycle: the value as it is).
    kpis: Callable | None = None
    figures: Callable | None = None
    # ``load_config(kind, ref, overrides) -> pydantic model`` where kind is "machine" or "site", ref
    # a built-in name or a file path (the runner passes the spec's default when none is given), and
    # overrides a mapping "dotted.path" -> value text (from --set).  Raises ConfigError naming file
    # and field; SettingError (the CLI exits 2) when the mistake is only in the overrides or in a
    # built-in name.
    config_loader: Callable | None = None
    # ``draw_comparison(dfs, summaries, out_dir, *, machines) -> list[Path]``: the plant's figures
    # comparing several runs (``ruledsl compare``); dfs and summaries are keyed by the variant's
    # name, machines maps the same names to the machine models used.
    compare_figures: Callable | None = None
    # ``make_task(spec, machine, site, **options) -> task`` (a class will do): what an episode of
    # the plant is for, as a Gymnasium environment sees it (``ruledsl.interop.gym_env`` documents
    # the task's methods: ``reset``, ``step``, ``rewards``, ``terminated``).
    task: Callable | None = None
    # ``config_names(kind) -> list[str]``: the built-in machines (kind "machine") or sites ("site")
    # that ``config_loader`` knows by name; ``ruledsl machines`` and ``ruledsl sites`` list them.
    config_names: Callable | None = None
    # The headline KPIs, in the order studies show them (see :class:`Kpi`), and a callable
    # ``(flat summary) -> {name: value}`` of KPIs derived from others (a ratio of two sums that a
    # comparison's mean summaries need again); a value the plant's summary already has wins.
    headline: tuple[Kpi, ...] = ()
    derived_kpis: Callable[[Mapping[str, Any]], Mapping[str, float]] | None = None
    # The machine and site a run uses when none is named: a name ``config_loader`` knows (one of
    # ``config_names(kind)``), or a function of no arguments returning it.  None: the loader's
    # choice (a plant without a loader gets its models' defaults).
    default_machine: str | Callable[[], str] | None = None
    default_site: str | Callable[[], str] | None = None

    def __post_init__(self) -> None:
        """Every hook None or callable, every model a class or a function, every default a name or
        a function: a mistake fails here, when the spec is built (a misspelt hook is a NameError
        where the plant names it)."""
        for attr in (*HOOKS, "machine_model", "site_model", "derived_kpis", "default_machine", "default_site"):
            ref = getattr(self, attr)
            if ref is None or callable(ref) or (attr.startswith("default_") and isinstance(ref, str) and ref):
                continue
            what = "a non-empty name or a function" if attr.startswith("default_") else "callable"
            hint = (" (pass the function itself; one in a heavy module may be a small function that imports "
                    "it when called)") if isinstance(ref, str) else ""
            raise ValueError(f"PlantSpec {self.name!r}: {attr} must be {what}, got {ref!r}{hint}")

    @functools.cached_property
    def _input_policy(self) -> tuple:
        """What :func:`validate_inputs` checks every step: (continuous inputs with their bounds
        widened by TOL, discrete inputs with their choices, the number of inputs)."""
        cont = tuple((i.name, i.low - TOL, i.high + TOL) for i in self.inputs if i.choices is None)
        disc = tuple((i.name, i.choices) for i in self.inputs if i.choices is not None)
        return cont, disc, len(self.inputs)

    def model(self, kind: str) -> type | None:
        """The machine (``kind="machine"``) or site parameter model class, imported if the spec
        holds the function that imports it."""
        ref = {"machine": self.machine_model, "site": self.site_model}[kind]
        return ref if ref is None or isinstance(ref, type) else ref()

    def resolve(self, attr: str):
        """The callable of the hook ``attr`` (one of :data:`HOOKS`), or None."""
        if attr not in HOOKS:
            raise KeyError(attr)
        return getattr(self, attr)

    def default(self, kind: str) -> str | None:
        """The name of the machine (``kind="machine"``) or site a run uses when none is named."""
        ref = {"machine": self.default_machine, "site": self.default_site}[kind]
        return ref() if callable(ref) else ref

    def signal(self, name: str) -> Signal:
        for s in self.signals:
            if s.name == name:
                return s
        raise KeyError(name)

    def input(self, name: str) -> Input:
        for i in self.inputs:
            if i.name == name:
                return i
        raise KeyError(name)

    @property
    def sensed(self) -> tuple[Signal, ...]:
        return tuple(s for s in self.signals if s.sensed)

    @property
    def telemetry(self) -> tuple[Signal, ...]:
        return tuple(s for s in self.signals if not s.sensed)


@dataclass
class StepResult:
    """What a plant returns from ``reset`` and ``step``.

    ``signals`` holds every sensed signal of the spec, ``telemetry`` every unsensed one, each a
    float (bools as 0.0/1.0).  ``status`` is ``"ok"``, ``"terminated"`` (the episode ended
    normally, e.g. the plant ran out of work) or ``"failed"`` with a human-readable ``reason``.
    """

    t: float
    signals: dict[str, float]
    telemetry: dict[str, float]
    status: Status = "ok"
    reason: str | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def observation(self) -> dict[str, float]:
        """Sensed signals and telemetry in one dict (what an ``allow unsensed`` rule may read)."""
        out = dict(self.signals)
        out.update(self.telemetry)
        return out


@runtime_checkable
class Plant(Protocol):
    spec: PlantSpec

    def reset(self, machine: Any, site: Any, *, seed: int = 0) -> StepResult: ...

    def step(self, inputs: Mapping[str, float | str], h: float) -> StepResult: ...

    def close(self) -> None: ...


def validate_step(spec: PlantSpec, h: float) -> None:
    if h.__class__ is float and 0.0 < h <= spec.max_step * (1 + TOL):  # the every-step case, at once
        return
    if not isinstance(h, (int, float)) or isinstance(h, bool) or not math.isfinite(h) or h <= 0:
        raise PlantInputError(f"plant {spec.name!r}: step size must be a finite number > 0, got {h!r}")
    if h > spec.max_step * (1 + TOL):
        raise PlantInputError(
            f"plant {spec.name!r}: step size {h!r} s exceeds the largest communication step "
            f"{spec.max_step!r} s"
        )


def _usual(spec: PlantSpec, inputs: Mapping[str, float | str]) -> bool:
    """The every-step case of the input policy: each input there (and no other), every number a
    float within its range, every choice one of its choices."""
    cont, disc, n = spec._input_policy
    if len(inputs) != n:
        return False
    try:
        for name, lo, hi in cont:
            v = inputs[name]
            if not (v.__class__ is float and lo <= v <= hi):
                return False
        for name, choices in disc:
            if inputs[name] not in choices:
                return False
    except (KeyError, TypeError):  # a missing input, an unhashable choice: the checks below say which
        return False
    return True


def validate_inputs(spec: PlantSpec, inputs: Mapping[str, float | str]) -> None:
    """Apply the input policy of this module; raise PlantInputError on the first violation."""
    if _usual(spec, inputs):  # else the checks below name the first violation (or let an int pass)
        return
    for inp in spec.inputs:
        if inp.name not in inputs:
            raise PlantInputError(f"plant {spec.name!r}: missing input {inp.name!r}")
        v = inputs[inp.name]
        if inp.choices is not None:
            if v not in inp.choices:
                raise PlantInputError(
                    f"plant {spec.name!r}: input {inp.name!r} must be one of "
                    f"{', '.join(inp.choices)}; got {v!r}"
                )
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise PlantInputError(f"plant {spec.name!r}: input {inp.name!r} must be a finite number, got {v!r}")
        if v < inp.low - TOL or v > inp.high + TOL:
            raise PlantInputError(
                f"plant {spec.name!r}: input {inp.name!r} = {v!r} is outside [{inp.low}, {inp.high}]"
            )
    extra = set(inputs) - {i.name for i in spec.inputs}
    if extra:
        raise PlantInputError(f"plant {spec.name!r}: unknown input(s) {', '.join(sorted(extra))}")


# ----------------------------------------------------------------------------------------------
# Plant discovery through the entry-point group "ruledsl.plants"

ENTRY_POINT_GROUP = "ruledsl.plants"


def _entry_points():
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def plant_names() -> list[str]:
    return sorted(_entry_points())


DEFAULT_GROUP = "ruledsl.default_plant"


def default_plant() -> str:
    """The plant used when none is named: the one name in the entry-point group
    ``ruledsl.default_plant`` (the package that ships the plants registers it beside them), else
    the only registered plant.  Reads metadata only; nothing is imported.
    """
    from importlib.metadata import entry_points

    from ..errors import UnknownPlantError

    named = sorted({ep.name for ep in entry_points(group=DEFAULT_GROUP)})
    if len(named) == 1:
        return named[0]
    plants = plant_names()
    if not named and len(plants) == 1:
        return plants[0]
    why = f"several are ({', '.join(named)})" if named else "none is"
    raise UnknownPlantError(f"no default plant: {why} registered in the entry-point group {DEFAULT_GROUP!r} "
                            f"(an installation made before the group existed: reinstall the package); "
                            f"name one with --plant (known plants: {', '.join(plants) or 'none installed'})")


def plant_refusal(name: str, allowed: Collection[str] = ()) -> str | None:
    """Why ``name`` may not be loaded as a plant, or None; decided before anything is imported.

    A plant is a name registered in the entry-point group ``ruledsl.plants``, or a
    ``"module:attribute"`` listed in ``allowed`` (``--allow-plant`` on the command line): loading
    one imports that module, which runs its code, so a file (a sweep plan) cannot ask for it alone.
    """
    eps = _entry_points()
    if name in eps or name in allowed:
        return None
    if ":" in name:
        known = ", ".join(sorted(eps)) or "none installed"
        return (f"{name!r} is not a registered plant (known plants: {known}); loading a plant from a "
                f"module runs that module's code, so allow it on the command line: --allow-plant {name}")
    return _unknown(name, eps)


def _unknown(name: str, eps: Mapping[str, Any]) -> str:
    """``unknown plant 'x' (did you mean 'y'?); known plants: ...``"""
    known = ", ".join(sorted(eps)) or "none installed"
    hint = did_you_mean(name, list(eps))
    return f"unknown plant {name!r}{hint}; known plants: {known}"


def load_plant(name: str) -> Callable[..., Plant]:
    """The factory (usually the class) registered under ``name`` in the entry-point group.

    ``name`` may also be ``"module:attribute"`` for a plant that is not installed as a package
    (this imports the module: the command line lets a user name one with ``--allow-plant``, see
    :func:`plant_refusal`).  A name that is not registered, a module that does not exist or has
    no such attribute is an :class:`~ruledsl.errors.UnknownPlantError` (a mistake in the name: the
    CLI exits 2); a plant whose code fails to import is a :class:`~ruledsl.errors.PlantError`
    (exit 1).
    """
    import importlib

    from ..errors import PlantError, UnknownPlantError

    eps = _entry_points()
    if name in eps:
        try:
            return eps[name].load()
        except (ImportError, AttributeError, SyntaxError) as exc:
            raise PlantError(f"cannot load plant {name!r}: {type(exc).__name__}: {exc}") from None
    if ":" in name:
        from ..refs import split_ref

        mod, attr = split_ref(name)
        try:
            module = importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name is not None and (mod == exc.name or mod.startswith(exc.name + ".")):
                raise UnknownPlantError(f"cannot load plant {name!r}: no module {mod!r}") from None
            raise PlantError(f"cannot load plant {name!r}: {type(exc).__name__}: {exc}") from None
        except (ImportError, SyntaxError) as exc:  # the module is there and broken
            raise PlantError(f"cannot load plant {name!r}: {type(exc).__name__}: {exc}") from None
        if not attr or not hasattr(module, attr):
            raise UnknownPlantError(f"cannot load plant {name!r}: module {mod!r} has no attribute {attr!r}")
        return getattr(module, attr)
    raise UnknownPlantError(_unknown(name, eps))
