"""A toy plant and ruleset for the study tests (sweep, compare, Dask), run by the real runner.

``ToyPlant`` is a cart on a straight track: force ``(throttle - brake) * force_N`` on
``mass_kg``, integrated exactly (constant acceleration over a step).  ``TOY_RULES`` pushes it with
``throttle = push`` until it reaches the goal, then pulls it back with ``brake = push`` until it is
behind the start, which re-enters the initial phase: one cycle.  By hand, with
``t1 = sqrt(2 d m / (u F))`` (d = ``goal_m``, u = ``push``): the cycle takes ``t1 (2 + sqrt 2)``
(the way back solves ``d + v1 t - a t^2 / 2 = 0`` with ``v1 = a t1``), and the work done is
``2 u F d`` (it is all kinetic energy at the end).  Each is met to within the operator's steps.

Machine fields make a run misbehave on cue (for sweep failure tests, as ``set.machine.*`` axes):
``raise_at_s`` (the plant raises RuntimeError), ``fail_at_s`` (the step fails with a reason),
``slow_reset_s`` (reset sleeps: slow runs for the interrupt tests), ``exit_at_s`` (the process
exits: a worker dying), ``import_at_s`` (the step imports a module that is not installed: an
environment error).  Importable as
``tests.studies_toy`` by worker processes started with the repository root on ``PYTHONPATH``.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from ruledsl.errors import ConfigError, PlantError, Span
from ruledsl.plant.interface import Input, Kpi, PlantSpec, Signal, StepResult, validate_inputs, validate_step

ETA = 0.4  # engine efficiency of the toy: fuel = work / (ETA * LHV)
LHV = 42.8e6


class ToyMachine(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)
    name: str = "toy"
    mass_kg: float = Field(1000.0, gt=0)
    force_N: float = Field(2000.0, gt=0)
    raise_at_s: float | None = None
    exit_at_s: float | None = None  # the process exits at once (a worker dying: segfault, OOM kill)
    fail_at_s: float | None = None
    import_at_s: float | None = None  # the step imports a module that is not installed
    slow_reset_s: float = Field(0.0, ge=0)


class ToySite(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)
    name: str = "track"
    goal_m: float = Field(5.0, gt=0)


BUILTINS = {"machine": {"toy": {}, "toy-heavy": {"name": "toy-heavy", "mass_kg": 2000.0}},
            "site": {"track": {}, "long-track": {"name": "long-track", "goal_m": 20.0}}}


def _set_path(data: dict, path: str, text: str, where: str) -> None:
    import tomllib

    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text
    keys = path.split(".")
    if keys[0] in ("machine", "site"):
        keys = keys[1:]
    node = data
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value


def load_config(kind: str, ref: str | None = None, overrides: dict[str, str] | None = None):
    """Built-in names or TOML files; ``overrides`` are dotted path -> TOML value text."""
    import tomllib

    model = ToyMachine if kind == "machine" else ToySite
    if ref is None:
        data: dict[str, Any] = {}
        where = f"<{kind}>"
    elif ref in BUILTINS[kind]:
        data, where = dict(BUILTINS[kind][ref]), ref
    elif Path(ref).is_file():
        data, where = tomllib.loads(Path(ref).read_text()), ref
    else:
        raise ConfigError(f"unknown {kind} {ref!r}; built-ins: {', '.join(BUILTINS[kind])}", Span(file=ref))
    for path, text in (overrides or {}).items():
        head = path.split(".")[0]
        if head in ("machine", "site") and head != kind:
            continue
        _set_path(data, path, text, where)
    try:
        return model.model_validate(data)
    except ValueError as exc:  # pydantic ValidationError
        raise ConfigError(f"bad {kind}: {exc}", Span(file=where)) from None


def cycle_kpis(df, *, machine=None, site=None, rate=None) -> dict[str, float]:
    """Work done (kJ) and fuel (g) of one cycle, from the recorded power.

    Also ``plant_builds``: how many ToyPlants this process has built so far (the worker cache test).
    """
    h = 1.0 / rate if rate else float(df["t"].diff().median())
    work = float(df["power"].sum()) * h
    return {"energy_kJ": work / 1e3, "fuel_g": work / (ETA * LHV) * 1e3, "plant_builds": ToyPlant.builds}


SPEC = PlantSpec(
    name="toy",
    signals=(
        Signal("position", "m", -1e9, 1e9, True, "distance travelled"),
        Signal("speed", "m/s", -1e9, 1e9, True, "speed"),
        Signal("at_goal", "1", 0, 1, True, "the cart has reached the goal", "bool"),
        Signal("power", "W", -1e12, 1e12, False, "push power"),
    ),
    inputs=(
        Input("throttle", "1", 0.0, 1.0, 0.0, "push, fraction of force_N"),
        Input("brake", "1", 0.0, 1.0, 0.0, "pull back, fraction of force_N"),
    ),
    max_step=0.1,
    machine_model=ToyMachine,
    site_model=ToySite,
    kpis=cycle_kpis,
    config_loader=load_config,
    headline=(Kpi("cycle_time_s", "time", "s", table=True, spread=True), Kpi("fuel_g", "fuel", "g", spread=True)),
)


class ToyPlant:
    """The cart.  ``builds`` counts instances made in this process (the worker cache test)."""

    spec = SPEC
    builds = 0

    def __init__(self, **options: Any):
        ToyPlant.builds += 1
        self.options = options
        self._state: tuple[float, float, float] | None = None
        self._closed = False

    def reset(self, machine: Any, site: Any, *, seed: int = 0) -> StepResult:
        if self._closed:
            raise PlantError("toy plant is closed")
        self.m = machine or ToyMachine()
        self.s = site or ToySite()
        if self.m.slow_reset_s:
            time.sleep(self.m.slow_reset_s)
        self._k = 0
        self._failed = False
        self._state = (0.0, 0.0, 0.0)
        return self._result(0.0)

    def _result(self, power: float) -> StepResult:
        x, v, _ = self._state
        return StepResult(
            t=self._k * self._h if self._k else 0.0,
            signals={"position": x, "speed": v, "at_goal": float(x >= self.s.goal_m)},
            telemetry={"power": power},
        )

    def step(self, inputs, h: float) -> StepResult:
        if self._closed or self._state is None or self._failed:
            raise PlantError("toy plant: step() before reset(), after close() or after a failure")
        validate_step(self.spec, h)
        validate_inputs(self.spec, inputs)
        self._h = h
        t = (self._k + 1) * h
        if self.m.exit_at_s is not None and t >= self.m.exit_at_s:
            os._exit(3)
        if self.m.import_at_s is not None and t >= self.m.import_at_s:
            import importlib

            importlib.import_module("ruledsl_toy_module_that_is_not_installed")
        if self.m.raise_at_s is not None and t >= self.m.raise_at_s:
            raise RuntimeError(f"the toy was told to raise at {self.m.raise_at_s} s")
        x, v, _ = self._state
        f = (inputs["throttle"] - inputs["brake"]) * self.m.force_N
        a = f / self.m.mass_kg
        x2 = x + v * h + 0.5 * a * h * h
        v2 = v + a * h
        self._k += 1
        self._state = (x2, v2, 0.0)
        r = self._result(f * (x2 - x) / h)  # mean power over the step: work / h
        if self.m.fail_at_s is not None and t >= self.m.fail_at_s:
            self._failed = True
            r.status, r.reason = "failed", f"the toy was told to fail at {self.m.fail_at_s} s"
        return r

    def close(self) -> None:
        self._closed = True


TOY_RULES = """\
ruleset "toy shuttle"

param push = 1.0

throttle = 0
brake = 0

phase forth initial:
    throttle = push
    -> back when at_goal

phase back:
    brake = push
    -> forth when position < 0 m
"""


def write_rules(directory: Path) -> Path:
    """The toy ruleset as a file in ``directory``."""
    p = Path(directory) / "toy.rules"
    p.write_text(TOY_RULES)
    return p


def hand_cycle(mass_kg: float, force_N: float, goal_m: float, push: float) -> tuple[float, float]:
    """(cycle time s, work J) of one shuttle by hand (see the module docstring)."""
    t1 = math.sqrt(2 * goal_m * mass_kg / (push * force_N))
    return t1 * (2 + math.sqrt(2)), 2 * push * force_N * goal_m
