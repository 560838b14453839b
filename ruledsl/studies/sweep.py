"""Sweeps: a plan file expanded into runs, executed through one Executor, resumable.

A plan is a TOML file (see ``docs/studies.md``)::

    plant = "lumped"              # fixed settings of every run
    cycles = 1
    machine = "medium"
    [params]                      # fixed ruleset params
    slip_limit = 0.15
    [set]                         # fixed machine/site fields (dotted paths)
    "site.pile.slope_deg" = 34

    [grid]                        # every combination of these axes
    machine = ["medium", "medium-weak-converter"]
    "set.machine.converter.K_scale" = [1.0, 1.1, 1.2]

    [random]                      # Monte Carlo samples, crossed with the grid
    samples = 16
    seed = 7                      # the sampler's seed (run seeds vary on a ``seed`` axis)
    "param.slip_limit" = { dist = "uniform", low = 0.1, high = 0.2 }
    "param.slope_band" = { dist = "normal", mean = 5.0, std = 1.0 }
    site = { dist = "choice", values = ["default"] }

Axes are ``machine``, ``site``, ``seed``, ``operator``, ``ruleset``, ``param.NAME`` and
``set.PATH``.  Unquoted dotted keys (``set.engine.inertia_kgm2 = [2, 3]``) are the same axis as
quoted ones.

``operator`` takes operator profiles (``["novice", "expert"]``, or TOML files: see
:mod:`ruledsl.profiles`); with ``[random] samples = N`` every profile gives N operators, the
operator seeds ``operator_seed`` to ``operator_seed + N - 1`` (a plan setting, default 0), each
drawn into the run's params; without ``[random]`` each profile gives its operator
``operator_seed``.  The seed is a column of the table (``operator_seed``), so ``ruledsl run
--operator P --operator-seed S`` runs one of them again, and the same operator drives every
machine of the grid.  ``ruleset`` takes rule files (or the names of shipped ones); the sweep's
RULESET argument is then not given.

Every run has an id computed from its axis values alone, so the same point of a plan always has the
same id: finished runs are found again when a sweep resumes (or grows), and nothing is redone.
Results are journalled after every run and kept as a table (see :mod:`ruledsl.studies.store`); the
sweep itself is driven by :func:`ruledsl.studies.sweep_run.run_sweep`.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model, model_validator

from ..errors import ConfigError, Span, UsageError, did_you_mean, toml_error
from ..run.spec import RunSpec, plan_fields, run_options
from .store import ResultStore, summary_columns

__all__ = [
    "Distribution",
    "Plan",
    "ResultStore",
    "RunPoint",
    "expand",
    "load_plan",
    "make_tasks",
    "parse_plan",
    "plan_plant_spec",
    "point_params",
    "preflight",
    "ruleset_file",
    "run_id",
    "summary_columns",
]

Scalar = str | int | float | bool
FIXED_AXES = ("machine", "site", "seed", "operator", "ruleset")
AXIS_PREFIXES = ("param.", "set.")


def _check_axis(name: str) -> None:
    if name in FIXED_AXES or any(name.startswith(p) and len(name) > len(p) for p in AXIS_PREFIXES):
        return
    known = [*FIXED_AXES, "param.NAME", "set.PATH"]
    hint = did_you_mean(name, FIXED_AXES)
    raise ValueError(f"unknown axis {name!r}{hint}; axes are {', '.join(known)}")


class Distribution(BaseModel):
    """One random axis: ``uniform`` (low, high), ``normal`` (mean, std) or ``choice`` (values)."""

    model_config = ConfigDict(extra="forbid")
    dist: Literal["uniform", "normal", "choice"]
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = Field(None, ge=0)
    values: list[Scalar] | None = None

    @model_validator(mode="after")
    def _complete(self):
        need = {"uniform": ("low", "high"), "normal": ("mean", "std"), "choice": ("values",)}[self.dist]
        missing = [k for k in need if getattr(self, k) is None]
        if missing:
            raise ValueError(f"dist {self.dist!r} needs {' and '.join(missing)}")
        extra = [k for k in ("low", "high", "mean", "std", "values") if k not in need and getattr(self, k) is not None]
        if extra:
            raise ValueError(f"dist {self.dist!r} does not take {', '.join(extra)}")
        if self.dist == "uniform" and not self.low < self.high:
            raise ValueError("uniform needs low < high")
        if self.dist == "choice" and not self.values:
            raise ValueError("choice needs at least one value")
        return self

    def draw(self, rng, n: int) -> list[Scalar]:
        if self.dist == "uniform":
            return [float(v) for v in rng.uniform(self.low, self.high, n)]
        if self.dist == "normal":
            return [float(v) for v in rng.normal(self.mean, self.std, n)]
        idx = rng.integers(0, len(self.values), n)
        return [self.values[int(i)] for i in idx]


class RandomTable(BaseModel):
    model_config = ConfigDict(extra="forbid")
    samples: int = Field(ge=1)
    seed: int = 0
    axes: dict[str, Distribution] = {}


class _PlanBase(BaseModel):
    """What a plan has besides its run settings: the axes (``grid``, ``random``) and its file."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)
    grid: dict[str, list[Scalar]] = {}
    random: RandomTable | None = None
    source: str | None = Field(None, exclude=True)

    @model_validator(mode="after")
    def _axes(self):
        # Errors name their key themselves: a model-level error has no location of its own.
        for name, values in self.grid.items():
            try:
                _check_axis(name)
            except ValueError as exc:
                raise ValueError(f"field 'grid.{name}': {exc}") from None
            if not values:
                raise ValueError(f"field 'grid.{name}': a grid axis has no values")
            if name == "seed" and not all(isinstance(v, int) and not isinstance(v, bool) for v in values):
                raise ValueError("field 'grid.seed': the axis 'seed' takes integers")
            if name in ("operator", "ruleset") and not all(isinstance(v, str) for v in values):
                raise ValueError(f"field 'grid.{name}': the axis {name!r} takes names or files (strings)")
        if self.operator is not None and "operator" in self.axes:
            raise ValueError("field 'operator': the plan has an axis 'operator' too; give one or the other")
        if self.random:
            for name in self.random.axes:
                try:
                    _check_axis(name)
                except ValueError as exc:
                    raise ValueError(f"field 'random.{name}': {exc}") from None
                if name in self.grid:
                    raise ValueError(f"field 'random.{name}': axis {name!r} is in both [grid] and [random]")
                d = self.random.axes[name]
                if name in FIXED_AXES and d.dist != "choice":
                    raise ValueError(f"field 'random.{name}': the axis {name!r} takes dist = \"choice\"")
                if name == "seed" and not all(isinstance(v, int) and not isinstance(v, bool) for v in d.values):
                    raise ValueError("field 'random.seed': the axis 'seed' takes integers")
        return self

    @property
    def axes(self) -> list[str]:
        names = [*self.grid, *(self.random.axes if self.random else {})]
        return [*names, "operator_seed"] if self.draws_operators else names

    @property
    def draws_operators(self) -> bool:
        """Runs draw operators from profiles (an ``operator`` axis or setting)."""
        return self.operator is not None or "operator" in self.grid or bool(self.random and "operator" in self.random.axes)

    def rulesets(self, ruleset: str | os.PathLike | None) -> list[Path]:
        """The rule files of the sweep: the ``ruleset`` axis's, else ``ruleset``."""
        values = self.grid.get("ruleset") or (self.random.axes["ruleset"].values
                                              if self.random and "ruleset" in self.random.axes else None)
        if values is None:
            return [Path(ruleset)] if ruleset is not None else []
        return [ruleset_file(v) for v in dict.fromkeys(str(v) for v in values)]

    def fingerprint(self, ruleset: str | os.PathLike | None) -> dict[str, Any]:
        """The settings every run shares; a results directory may only be resumed with the same."""
        files = self.rulesets(ruleset)
        texts = [f.read_bytes() if f.is_file() else b"" for f in files]
        names = [f.name for f in files]
        return {
            # the name and content, not the path: cwd may differ
            "ruleset": names[0] if len(names) == 1 else names,
            "ruleset_sha256": (hashlib.sha256(texts[0]).hexdigest() if len(texts) == 1
                               else [hashlib.sha256(t).hexdigest() for t in texts]),
            "plant": self.plant,
            "cycles": self.cycles,
            "machine": self.machine,
            "site": self.site,
            "seed": self.seed,
            **({"operator": self.operator, "operator_seed": self.operator_seed} if self.draws_operators else {}),
            "rate": self.rate,
            "params": dict(sorted(self.params.items())),
            "set": dict(sorted(self.sets.items())),
            "plant_options": self.plant_options,
            # the settings added since (a run's time limits, its trace): named when not the default
            **{k: getattr(self, k) for k in _LATER_SETTINGS if getattr(self, k) != getattr(_DEFAULT_RUN, k)},
        }


Plan = create_model("Plan", __base__=_PlanBase, __module__=__name__, **plan_fields())
Plan.__doc__ = """A parsed, validated plan: the run settings of :class:`~ruledsl.run.spec.RunSpec` (the same
names, one list: :func:`ruledsl.run.spec.plan_fields`), and ``grid`` and ``random.axes``, which map
axis names to values."""

_DEFAULT_RUN = RunSpec()
# the settings a sweep's fingerprint names as it always did, and those it names when not the default
_FIRST_SETTINGS = ("plant", "cycles", "machine", "site", "seed", "operator", "operator_seed", "rate", "params",
                   "sets", "plant_options")
_LATER_SETTINGS = tuple(name for name, o, _ in run_options()
                        if not o.placement and o.fingerprint and name not in _FIRST_SETTINGS)
_SETTINGS = tuple(name for name, o, _ in run_options() if not o.placement)


# ------------------------------------------------------------------------------------------------
# Reading a plan


def _flatten(table: Mapping[str, Any], prefix: str = "", *, leaf: Callable[[Any], bool]) -> dict[str, Any]:
    """Join nested TOML tables into dotted keys, stopping at values ``leaf`` accepts."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not leaf(v):
            out.update(_flatten(v, key + ".", leaf=leaf))
        else:
            out[key] = v
    return out


def parse_plan(text: str, path: str = "<plan>") -> Plan:
    """Parse plan text; errors are ConfigError naming the file and line:col or the key path."""
    import tomllib

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise toml_error(exc, path, text) from None
    data = dict(data)
    for key in ("params", "set"):
        if isinstance(data.get(key), dict):
            data[key] = _flatten(data[key], leaf=lambda v: False)
    if isinstance(data.get("grid"), dict):
        data["grid"] = _flatten(data["grid"], leaf=lambda v: False)
        for k, v in data["grid"].items():
            if not isinstance(v, list):
                raise ConfigError(f"field 'grid.{k}': a grid axis takes a list of values, got {v!r}", Span(file=path))
    if isinstance(data.get("random"), dict):
        rnd = dict(data["random"])
        head = {k: rnd.pop(k) for k in ("samples", "seed") if k in rnd}
        head["axes"] = _flatten(rnd, leaf=lambda v: "dist" in v)
        for k, v in head["axes"].items():
            if not isinstance(v, dict):
                raise ConfigError(
                    f"field 'random.{k}': a random axis is a table like "
                    f"{{ dist = \"uniform\", low = 0, high = 1 }}, got {v!r}",
                    Span(file=path),
                )
        data["random"] = head
    try:
        plan = Plan.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = [str(p) for p in err["loc"]]
        if loc[:2] and loc[0] == "random" and len(loc) > 1 and loc[1] == "axes":
            loc = ["random", *loc[2:]]
        where = ".".join(loc)
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            names = list(Plan.model_fields) + ["set"]
            msg = "unknown setting" + did_you_mean(loc[-1], names)
        prefix = f"field '{where}': " if where else ""
        raise ConfigError(f"{prefix}{msg}", Span(file=path)) from None
    plan.source = path
    return plan


MAX_PLAN_BYTES = 1 << 20  # a plan is a few lines


def load_plan(path: str | os.PathLike) -> Plan:
    """Read and parse a plan file (a device, a pipe or a file over 1 MiB is refused unread)."""
    p = Path(path)
    if p.exists() and not p.is_file():
        raise ConfigError("cannot read plan: not a regular file", Span(file=str(p)))
    try:
        with p.open("rb") as fh:
            raw = fh.read(MAX_PLAN_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read plan: {exc.strerror or exc}", Span(file=str(p))) from None
    if len(raw) > MAX_PLAN_BYTES:
        raise ConfigError(f"cannot read plan: over {MAX_PLAN_BYTES} bytes, not a plan", Span(file=str(p)))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"cannot read plan: not UTF-8 text (byte {exc.start})", Span(file=str(p))) from None
    return parse_plan(text, str(p))


# ------------------------------------------------------------------------------------------------
# Expansion


def run_id(values: Mapping[str, Scalar]) -> str:
    """A stable id from axis values alone (order of the mapping does not matter)."""
    canon = json.dumps(dict(values), sort_keys=True, separators=(",", ":"), allow_nan=True)
    return "r" + hashlib.sha256(canon.encode()).hexdigest()[:12]


@dataclass(frozen=True)
class RunPoint:
    index: int
    run_id: str
    values: dict[str, Scalar]


def expand(plan: Plan) -> list[RunPoint]:
    """Every run of the plan: the grid's product crossed with the random samples.

    Random draws come from ``numpy.random.default_rng(random.seed)``, one vector per axis in the
    order the file lists them, so a plan always expands to the same runs.  Points that repeat
    (a ``choice`` drawn twice) are one run: runs are deterministic.  A plan that draws operators
    gives sample ``i`` the operator seed ``operator_seed + i`` (one operator without ``[random]``).
    """
    grid_names = list(plan.grid)
    combos = [dict(zip(grid_names, c)) for c in itertools.product(*plan.grid.values())] or [{}]
    samples: list[dict[str, Scalar]] = [{}]
    if plan.random is not None:
        import numpy as np

        rng = np.random.default_rng(plan.random.seed)
        n = plan.random.samples
        draws = {name: d.draw(rng, n) for name, d in plan.random.axes.items()}
        samples = [{name: draws[name][i] for name in draws} for i in range(n)]
    if plan.draws_operators:
        samples = [{**sample, "operator_seed": plan.operator_seed + i} for i, sample in enumerate(samples)]
    points: list[RunPoint] = []
    seen: set[str] = set()
    for combo in combos:
        for sample in samples:
            values = {**combo, **sample}
            rid = run_id(values)
            if rid in seen:
                continue
            seen.add(rid)
            points.append(RunPoint(len(points), rid, values))
    return points


def _toml_text(v: Any) -> str:
    """A value as TOML text, the form ``--set`` takes."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_text(x) for x in v) + "]"
    return json.dumps(str(v))


def make_tasks(plan: Plan, points: Iterable[RunPoint], ruleset: str, out_dir: str | os.PathLike,
               *, keep_timeseries: bool = False, runner: str | None = None):
    """The small, picklable task of each run (see :class:`ruledsl.studies.executors.RunTask`).

    Each run's :class:`~ruledsl.run.spec.RunSpec` is the plan's settings (a setting left as None
    keeps the run's default) with the point's axis values; its operator is drawn into its params
    (:meth:`RunSpec.drawn <ruledsl.run.spec.RunSpec.drawn>`), ``keep_timeseries`` (``--keep-timeseries``)
    keeps every run's time series whatever the plan says.
    """
    from dataclasses import replace

    from .executors import RunTask

    base = RunSpec(**{k: getattr(plan, k) for k in _SETTINGS if getattr(plan, k) is not None})
    if keep_timeseries:
        base = replace(base, keep_timeseries=True)
    tasks = []
    profiles: dict[str, Any] = {}
    for pt in points:
        params = point_params(plan, pt, profiles)
        sets = {k: _toml_text(v) for k, v in plan.sets.items()}
        for k, v in pt.values.items():
            if k.startswith("set."):
                sets[k[4:]] = _toml_text(v)
        rules = ruleset_file(pt.values["ruleset"]) if "ruleset" in pt.values else ruleset
        spec = replace(
            base,
            ruleset=os.path.abspath(rules),  # workers may start elsewhere
            machine=pt.values.get("machine", plan.machine),
            site=pt.values.get("site", plan.site),
            seed=int(pt.values.get("seed", plan.seed)),
            params=params,  # the operator drawn in (point_params), as RunSpec.drawn does
            sets=sets,
            plant_options=dict(plan.plant_options),
            operator=None,
            operator_seed=0,
            out=str(Path(out_dir) / "runs" / pt.run_id),
        )
        tasks.append(RunTask(run_id=pt.run_id, spec=spec, **({"runner": runner} if runner else {})))
    return tasks


def ruleset_file(value: Scalar) -> Path:
    """A ``ruleset`` axis value: a rule file, or the name of a shipped one (``short_loading_cycle``)."""
    p = Path(str(value))
    if p.is_file() or len(p.parts) != 1:
        return p
    from ..shipped import shipped_rulesets

    name = p.name if p.suffix == ".rules" else f"{p.name}.rules"
    return shipped_rulesets().get(name, p)


def point_params(plan: Plan, pt: RunPoint, profiles: dict[str, Any] | None = None) -> dict[str, Scalar]:
    """The params of one run: the plan's, its ``param.*`` axis values and the operator it draws.

    ``profiles`` caches the loaded profiles (name -> Profile) across calls.
    """
    params: dict[str, Scalar] = dict(plan.params)
    params.update({k[6:]: v for k, v in pt.values.items() if k.startswith("param.")})
    name = pt.values.get("operator", plan.operator)
    if name is not None:
        from .profiles import draw_operator, load_profile

        cache = profiles if profiles is not None else {}
        if name not in cache:
            cache[name] = load_profile(str(name))
        params.update(draw_operator(cache[name], int(pt.values.get("operator_seed", plan.operator_seed))))
    return params


def preflight(plan: Plan, ruleset: str | os.PathLike, *, allowed_plants: Iterable[str] = ()) -> None:
    """Stop a sweep that cannot work before any run: the plant, the rule file, the params.

    Refuses a plant that is neither registered nor in ``allowed_plants`` (``--allow-plant``) before
    importing anything (see :func:`ruledsl.plant.plant_refusal`), loads the plant's spec, parses,
    checks and compiles the rule file (its errors come with file, line and column), checks every
    ``param.NAME`` axis and ``[params]`` name against the ruleset, and judges the param values of
    every run of the plan as ``ruledsl run --param`` judges them
    (:func:`ruledsl.run.setup.resolve_params`: the unit, and what the checker requires of the
    same value written in the file).  A value no run can take is a plan error naming the plan
    file, the field and the reason, with the place in the rule file that refuses it.

    The rule files are those of the ``ruleset`` axis when the plan has one.  Every operator profile
    the plan names is checked against every rule file (:func:`ruledsl.profiles.validate_profile`:
    its errors name the profile file and field); a param a profile draws may not also be set by
    the plan.
    """
    from ..run.setup import load_ruleset

    spec = plan_plant_spec(plan, allowed_plants)
    files = plan.rulesets(ruleset)
    axis = "grid.ruleset" if "ruleset" in plan.grid else "random.ruleset" if "ruleset" in plan.axes else None
    for f in files:
        if axis and not f.is_file():
            raise ConfigError(f"field '{axis}': rule file not found: {str(f)!r}", Span(file=plan.source))
    profiles = _plan_profiles(plan)
    for f in files:
        _preflight_ruleset(plan, load_ruleset(f, spec), profiles)


def _plan_profiles(plan: Plan) -> dict[str, Any]:
    """name -> Profile of every operator profile the plan names (a bad name: a plan error)."""
    from .profiles import load_profile

    named: list[tuple[str, Scalar]] = []
    if plan.operator is not None:
        named.append(("operator", plan.operator))
    named += [("grid.operator", v) for v in plan.grid.get("operator", ())]
    if plan.random and "operator" in plan.random.axes:
        named += [("random.operator", v) for v in plan.random.axes["operator"].values or ()]
    out: dict[str, Any] = {}
    for where, name in named:
        if str(name) in out:
            continue
        try:
            out[str(name)] = load_profile(str(name))
        except UsageError as exc:  # an unknown profile name: the plan's field
            raise ConfigError(f"field '{where}': {exc.message}", Span(file=plan.source)) from None
    return out


def _preflight_ruleset(plan: Plan, compiled: Any, profiles: dict[str, Any]) -> None:
    from ..run.setup import param_table, resolve_params
    from .profiles import validate_profile

    known = list(param_table(compiled))
    fields = {k: f"params.{k}" for k in plan.params}
    fields.update({a[6:]: f"grid.{a}" for a in plan.grid if a.startswith("param.")})
    fields.update({a[6:]: f"random.{a}" for a in (plan.random.axes if plan.random else {}) if a.startswith("param.")})
    names = [(f"params.{k}", k) for k in plan.params]
    names += [(f"grid.{a}", a[6:]) for a in plan.grid if a.startswith("param.")]
    names += [(f"random.{a}", a[6:]) for a in (plan.random.axes if plan.random else {}) if a.startswith("param.")]
    for where, name in names:
        if name not in known:
            hint = did_you_mean(name, known)
            raise ConfigError(f"field '{where}': the ruleset has no param {name!r}{hint}", Span(file=plan.source))
    planned = dict(fields)
    for pname, prof in profiles.items():
        validate_profile(prof, compiled)
        both = [n for n in prof.params if n in planned]
        if both:
            raise ConfigError(f"field '{planned[both[0]]}': the operator profile {pname!r} draws the param "
                              f"{both[0]!r}; the plan may not set it too", Span(file=plan.source))
        fields.update({n: f"params.{n}' of the operator profile '{pname}" for n in prof.params})
    if not fields:
        return
    seen: set[str] = set()
    for pt in expand(plan):
        params = point_params(plan, pt, profiles)
        key = json.dumps(params, sort_keys=True, default=str)
        if key in seen:  # the same params on other machines, sites or seeds
            continue
        seen.add(key)
        try:
            resolve_params(compiled, params, label=lambda n: f"field '{fields.get(n, n)}'")
        except (UsageError, ConfigError) as exc:
            used = f" (the rules use it at {exc.span.prefix()})" if exc.span is not None and exc.span.line else ""
            raise ConfigError(f"{exc.message}{used}", Span(file=plan.source)) from None


def plan_plant_spec(plan: Plan, allowed_plants: Iterable[str] = ()):
    """The PlantSpec of the plan's plant; a ConfigError on the plan's key ``plant`` if it is none."""
    from ..errors import PlantError
    from ..plant.interface import PlantSpec, load_plant, plant_refusal

    def refuse(msg: str) -> ConfigError:
        return ConfigError(f"field 'plant': {msg}", Span(file=plan.source))

    why = plant_refusal(plan.plant, tuple(allowed_plants))
    if why:
        raise refuse(why)
    try:
        factory = load_plant(plan.plant)
    except PlantError as exc:
        raise refuse(exc.message) from None  # UnknownPlantError too: the plan file names it
    except Exception as exc:  # noqa: BLE001 - a registered plant whose module does not import
        raise refuse(f"cannot load plant {plan.plant!r}: {type(exc).__name__}: {exc}") from None
    spec = getattr(factory, "spec", None)
    if spec is None:
        try:
            spec = getattr(factory(**plan.plant_options), "spec", None)
        except Exception as exc:  # noqa: BLE001 - whatever it is, it builds no plant
            raise refuse(f"cannot build plant {plan.plant!r} with plant_options {plan.plant_options!r}: "
                         f"{type(exc).__name__}: {exc}") from None
    if not isinstance(spec, PlantSpec):
        raise refuse(f"{plan.plant!r} is not a plant: it has no 'spec' (a PlantSpec)")
    return spec
