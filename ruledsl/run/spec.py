"""One run's description, :class:`RunSpec`, and how every front end reaches each of its fields.

``RunSpec`` is the one source: ``ruledsl run``'s run options are generated from its fields
(:func:`ruledsl.cli.common.add_run_options`), a sweep plan's top-level settings are its fields
(:func:`plan_fields` builds them into :class:`ruledsl.studies.sweep.Plan`), ``compare`` takes one
as its base, and a study's task (:class:`ruledsl.studies.executors.RunTask`) carries one to its
worker.  Each field says, in its :class:`Option` (the field's ``metadata["option"]``), its
command-line flag and help, how a plan writes it and whether it is a setting of the run or where
the run is placed.  To add a run option, add a field here (see ``docs/architecture.md``).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import MISSING, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from ..errors import UsageError
from ..plant.interface import default_plant

__all__ = ["Option", "RunSpec", "option_of", "plan_fields", "run_options", "study_defaults"]

Scalar = str | int | float | bool  # a TOML value of a plan
_SAME: Any = object()  # Option.plan_default: the run's own default


@dataclass(frozen=True)
class Option:
    """How the front ends reach one :class:`RunSpec` field.

    ``flag`` and ``help`` (and ``metavar``) are the command-line option; ``cli`` how it reads:
    ``"value"`` (``--flag V``, of the field's type), ``"switch"`` (``--flag`` sets True), ``"no"``
    (``--flag`` sets False), ``"assign"`` (``--flag NAME=VALUE``, repeatable) or ``"own"`` (the
    command declares it itself: the rule file, the plant, the plant's options, the output).
    ``placement`` fields say where a run reads and writes (the rule file, the output directory):
    each study places them itself; every other field is a plan setting of the same name (``plan``
    renames it; ``plan_type``, ``plan_default`` and ``check``, pydantic constraints, give the
    plan's reading).  ``fingerprint``: a plan value of it must match to resume a sweep (kept out
    for outputs that do not change the results).  ``study_default``: the default of a run of a
    study (a sweep or compare), where it differs from ``ruledsl run``'s.
    """

    help: str
    flag: str | None = None
    cli: str = "value"
    metavar: str | None = None
    placement: bool = False
    plan: str | None = None
    plan_type: Any = None
    plan_default: Any = _SAME
    check: dict = field(default_factory=dict)
    fingerprint: bool = True
    study_default: Any = _SAME
    requires: tuple[str, ...] = ()


def _o(**option: Any) -> dict[str, Option]:
    """A field's metadata: its :class:`Option`."""
    return {"option": Option(**option)}


@dataclass(frozen=True)
class RunSpec:
    """Everything that defines one run; small and picklable, so studies ship it to workers.

    ``params`` maps a ruleset param to a value: text as on the command line (``"7"`` in the param's
    written unit, ``"7 deg"`` with a unit) or a number, which is likewise taken in the written unit.
    ``sets`` maps a dotted machine or site field path to a value text (``--set``): a path starting
    with ``machine.`` or ``site.`` goes there; otherwise to the model that has its first component
    (the machine when both do).  ``out`` None: write nothing, only return the summary.
    ``plant_options`` are keyword arguments of the plant factory (``animate=True`` ...).
    ``keep_timeseries`` False skips ``timeseries.parquet``; ``figures`` False skips the figures.
    ``operator`` names an operator profile (``expert``, or a TOML file: :mod:`ruledsl.profiles`);
    its operator ``operator_seed`` is drawn into the params (a param may not be both given and drawn).
    """

    ruleset: str | Path | None = field(default=None, metadata=_o(
        cli="own", placement=True, help="the rule file"))
    plant: str = field(default_factory=default_plant, metadata=_o(  # the registry's default plant
        flag="--plant", cli="own", help="registered plant name, or a module:attr given with --allow-plant"))
    machine: str | None = field(default=None, metadata=_o(
        flag="--machine", metavar="NAME|FILE", help="built-in machine or TOML file (default: the plant's)"))
    site: str | None = field(default=None, metadata=_o(
        flag="--site", metavar="NAME|FILE", help="built-in site or TOML file (default: the plant's)"))
    cycles: int = field(default=1, metadata=_o(
        flag="--cycles", metavar="N", check={"ge": 1}, help="loading cycles to run"))
    params: dict[str, str | float] = field(default_factory=dict, metadata=_o(
        flag="--param", cli="assign", metavar="NAME=VALUE", plan_type=dict[str, Scalar],
        help="override a ruleset param; a bare number is in the param's written unit (repeatable)"))
    sets: dict[str, Any] = field(default_factory=dict, metadata=_o(
        flag="--set", cli="assign", metavar="PATH=VALUE", plan="set", plan_type=dict[str, Scalar | list[Scalar]],
        help="override a machine or site field, e.g. engine.inertia_kgm2=3 or site.pile.slope_deg=30"))
    seed: int = field(default=0, metadata=_o(
        flag="--seed", metavar="N", help="random seed handed to the plant"))
    rate: float = field(default=50.0, metadata=_o(
        flag="--rate", metavar="HZ", check={"gt": 0}, plan_type=float | None, plan_default=None,
        help="operator rate in Hz"))
    out: str | Path | None = field(default=None, metadata=_o(
        flag="--out", cli="own", placement=True, help="output directory"))
    phase_time_limit: float = field(default=60.0, metadata=_o(
        flag="--phase-limit", metavar="S", check={"gt": 0},
        help="fail when the operator stays in one phase this long, in s"))
    cycle_time_limit: float = field(default=120.0, metadata=_o(
        flag="--time-limit", metavar="S", check={"gt": 0},
        help="fail when the run takes longer than this per requested cycle, in s"))
    plant_options: dict[str, Any] = field(default_factory=dict, metadata=_o(
        cli="own", help="keyword arguments of the plant factory (--animate, --fmu ...)"))
    keep_timeseries: bool = field(default=True, metadata=_o(
        flag="--no-timeseries", cli="no", fingerprint=False, study_default=False,
        help="do not write timeseries.parquet"))
    figures: bool = field(default=True, metadata=_o(
        flag="--no-figures", cli="no", fingerprint=False, study_default=False, help="do not draw figures"))
    trace: bool = field(default=False, metadata=_o(  # record what built each channel (ruledsl explain)
        flag="--trace", cli="switch",
        help="record what built each channel in every step (trace.* columns; see ruledsl explain)"))
    operator: str | None = field(default=None, metadata=_o(
        flag="--operator", metavar="PROFILE|FILE",
        help="draw the operator's params from a profile: novice, average, expert or a TOML file (rulesets/operators/)"))
    operator_seed: int = field(default=0, metadata=_o(
        flag="--operator-seed", metavar="N", check={"ge": 0}, requires=("operator",),
        help="which operator of the profile; the same N draws the same operator"))

    def validate(self) -> None:
        """Raise UsageError for settings no run can have (checked before anything is built)."""
        if isinstance(self.cycles, bool) or not isinstance(self.cycles, numbers.Integral) or self.cycles < 1:
            raise UsageError(f"cycles must be a whole number >= 1, got {self.cycles!r}")
        for name in ("rate", "phase_time_limit", "cycle_time_limit"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) or v <= 0:
                raise UsageError(f"{name.replace('_', ' ')} must be a finite number > 0, got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral):
            raise UsageError(f"seed must be a whole number, got {self.seed!r}")
        s = self.operator_seed
        if isinstance(s, bool) or not isinstance(s, numbers.Integral) or s < 0:
            raise UsageError(f"operator seed must be a whole number >= 0, got {s!r}")
        # numpy integers from a sweep plan: plain ints (the spec is frozen; this only normalises)
        object.__setattr__(self, "cycles", int(self.cycles))
        object.__setattr__(self, "seed", int(self.seed))
        object.__setattr__(self, "operator_seed", int(s))

    def drawn(self) -> RunSpec:
        """This run with its operator drawn into the params (``operator`` None): how studies ship it.

        The profile's operator ``operator_seed`` is drawn (:func:`ruledsl.studies.profiles.draw_operator`);
        the run is the same one, and its summary names no profile (the study's table does).
        """
        if self.operator is None:
            return self
        from ..studies.profiles import draw_operator, load_profile

        drawn = draw_operator(load_profile(str(self.operator)), int(self.operator_seed))
        return replace(self, params={**self.params, **drawn}, operator=None, operator_seed=0)


def option_of(name: str) -> Option:
    """The :class:`Option` of the RunSpec field ``name``."""
    return {f.name: f.metadata["option"] for f in fields(RunSpec)}[name]


def run_options() -> list[tuple[str, Option, Any]]:
    """``(field name, Option, default)`` of every RunSpec field, in declaration order."""
    spec = RunSpec()
    return [(f.name, f.metadata["option"], getattr(spec, f.name)) for f in fields(RunSpec)]


def study_defaults() -> dict[str, Any]:
    """The fields whose default in a study (sweep, compare) differs from ``ruledsl run``'s."""
    return {name: o.study_default for name, o, _ in run_options() if o.study_default is not _SAME}


def plan_fields() -> dict[str, tuple[Any, Any]]:
    """The settings of a sweep plan, for ``pydantic.create_model``: every field that is not a
    placement, under its plan name, with its plan type, default and constraints."""
    from typing import get_type_hints

    from pydantic import Field

    hints = get_type_hints(RunSpec)
    out: dict[str, tuple[Any, Any]] = {}
    study = study_defaults()
    for f in fields(RunSpec):
        o: Option = f.metadata["option"]
        if o.placement:
            continue
        kind = o.plan_type if o.plan_type is not None else hints[f.name]
        extra: dict[str, Any] = dict(o.check)
        if o.plan is not None:
            extra["alias"] = o.plan
        if o.plan_default is not _SAME:
            out[f.name] = (kind, Field(o.plan_default, **extra))
        elif f.name in study:
            out[f.name] = (kind, Field(study[f.name], **extra))
        elif f.default_factory is not MISSING:
            out[f.name] = (kind, Field(default_factory=f.default_factory, **extra))
        else:
            out[f.name] = (kind, Field(f.default, **extra))
    return out

