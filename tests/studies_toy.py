"""A toy plant and a toy runner for the study tests (sweep, compare, Dask).

``ToyPlant`` is a cart pushed along a straight track: force ``throttle * force_N`` on
``mass_kg``, integrated exactly (constant acceleration over a step), so the time to reach the goal
is known by hand: ``t = sqrt(2 * goal_m * mass_kg / (throttle * force_N))``, and the work done
equals the kinetic energy at the goal.  It honours ``ruledsl.plant`` (``check_plant`` passes).

``toy_run`` has the shape of ``ruledsl.run.run`` (``run(spec, *, plant=None)`` -> summary dict and
a ``summary.json`` in ``spec.out``) but drives the cart open loop with ``params["throttle"]``, so
the sweep machinery can be tested on its own: ``params["sleep_s"]`` makes a run slow (interrupt
tests) and ``params["crash"]`` makes it raise.  Importable as ``tests.studies_toy`` by worker
processes started with the repository root on ``PYTHONPATH``.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from ruledsl.errors import ConfigError, PlantError, Span
from ruledsl.plant import Input, PlantSpec, Signal, StepResult, validate_inputs, validate_step

ETA = 0.4  # engine efficiency of the toy: fuel = work / (ETA * LHV)
LHV = 42.8e6


class ToyMachine(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)
    name: str = "toy"
    mass_kg: float = Field(1000.0, gt=0)
    force_N: float = Field(2000.0, gt=0)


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
    """Work done (kJ) and fuel (g) of one cycle, from the recorded power."""
    h = 1.0 / rate if rate else float(df["t"].diff().median())
    work = float(df["power"].sum()) * h
    return {"energy_kJ": work / 1e3, "fuel_g": work / (ETA * LHV) * 1e3}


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
    kpis="tests.studies_toy:cycle_kpis",
    config_loader="tests.studies_toy:load_config",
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
        self._k = 0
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
        if self._closed or self._state is None:
            raise PlantError("toy plant: step() before reset() or after close()")
        validate_step(self.spec, h)
        validate_inputs(self.spec, inputs)
        self._h = h
        x, v, _ = self._state
        f = (inputs["throttle"] - inputs["brake"]) * self.m.force_N
        a = f / self.m.mass_kg
        x2 = x + v * h + 0.5 * a * h * h
        v2 = v + a * h
        self._k += 1
        self._state = (x2, v2, 0.0)
        return self._result(f * (x2 - x) / h)  # mean power over the step: work / h

    def close(self) -> None:
        self._closed = True


# ------------------------------------------------------------------------------------------------
# A runner of the real runner's shape, open loop


@dataclass
class RunSpec:
    ruleset: str
    plant: str = "tests.studies_toy:ToyPlant"
    machine: str | None = None
    site: str | None = None
    cycles: int = 1
    params: dict[str, Any] = field(default_factory=dict)
    sets: dict[str, str] = field(default_factory=dict)
    seed: int = 0
    rate: float = 50.0
    out: str | None = None
    keep_timeseries: bool = False
    figures: bool = False
    plant_options: dict[str, Any] = field(default_factory=dict)


def hand_time(mass_kg: float, force_N: float, goal_m: float, throttle: float) -> float:
    return math.sqrt(2 * goal_m * mass_kg / (throttle * force_N))


def toy_run(spec: RunSpec, *, plant: ToyPlant | None = None, progress=None) -> dict[str, Any]:
    """Push the cart to the goal with a constant throttle; return a run summary."""
    t0 = time.perf_counter()
    params = {k: float(v) for k, v in spec.params.items()}
    if params.get("sleep_s"):
        time.sleep(params["sleep_s"])
    if params.get("crash"):
        raise RuntimeError("the toy was asked to crash")
    machine = load_config("machine", spec.machine, spec.sets)
    site = load_config("site", spec.site, spec.sets)
    plant = plant or ToyPlant()
    h = 1.0 / spec.rate
    u = {"throttle": params.get("throttle", 1.0), "brake": 0.0}
    r = plant.reset(machine, site, seed=spec.seed)
    rows = []
    limit = params.get("time_limit_s", 60.0)
    failure = None
    while not r.signals["at_goal"]:
        if r.t >= limit:
            failure = f"the cart did not reach the goal in {limit} s"
            break
        r = plant.step(u, h)
        rows.append({"t": r.t, "power": r.telemetry["power"]})
    import pandas as pd

    kpis = cycle_kpis(pd.DataFrame(rows), rate=spec.rate) if rows else {}
    summary = {
        "completed": failure is None,
        "failure": failure,
        "ruleset": spec.ruleset,
        "plant": "toy",
        "machine": machine.name,
        "site": site.name,
        "seed": spec.seed,
        "cycles": [dict(cycle_time_s=r.t, **kpis)] if failure is None else [],
        "cycle_time_s": r.t if failure is None else None,
        **kpis,
        "final_speed_m_s": r.signals["speed"],
        "params": params,
        "simulated_time_s": r.t,
        "wall_time_s": time.perf_counter() - t0,
        "pid": os.getpid(),
        "plant_builds": ToyPlant.builds,
    }
    if spec.out:
        Path(spec.out).mkdir(parents=True, exist_ok=True)
        Path(spec.out, "summary.json").write_text(json.dumps(summary, indent=2))
        if spec.keep_timeseries:
            pd.DataFrame(rows).to_parquet(Path(spec.out, "timeseries.parquet"))
    return summary
