"""A toy plant and a scripted operator for testing the runner (and sweeps) without the real models.

``ToyPlant`` is a cart on a line: ``throttle`` pushes it, ``brake`` holds it, ``lever`` moves a
lever position at 1/s per unit command, ``gear`` F/N/R picks the direction.  Explicit Euler, so
hand calculations are easy.  Plant options (``RunSpec.plant_options``) make it misbehave on cue:
``fail_at`` (status failed), ``nan_at`` (a NaN in ``speed``), ``terminate_at``, ``interrupt_at``
(raises KeyboardInterrupt), ``raise_at`` (raises RuntimeError), each a time in seconds.

``FakeRuleset`` / ``FakeOperator`` have the shape of ``ruledsl.load(...)`` / ``.operator(params)``:
phases with fixed durations, visited in order and wrapping back to the first (a new cycle), or
ending in a ``final`` phase.  Load through ``run(spec, compiled=FakeRuleset(...))``.

Importable as ``tests.toyplant`` (the repo root is on pytest's path) and as a plant reference
``"tests.toyplant:ToyPlant"``.
"""

from __future__ import annotations

import math
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

from ruledsl.errors import PlantError
from ruledsl.plant.interface import Input, PlantSpec, Signal, StepResult, validate_inputs, validate_step

__all__ = ["FakeOperator", "FakeRuleset", "ToyMachine", "ToyPlant", "ToySite", "toy_figures", "toy_kpis"]


class ToyMachine(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = "toy"
    force_per_mass: float = Field(2.0, gt=0)  # m/s^2 at full throttle
    drag: float = Field(0.5, ge=0)  # 1/s
    fuel_per_throttle: float = Field(0.001, ge=0)  # kg/s at full throttle
    figure_fails: bool = False


class ToySite(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = "toy-site"
    length_m: float = Field(100.0, gt=0)


INPUTS = (
    Input("throttle", "1", 0.0, 1.0, 0.0),
    Input("brake", "1", 0.0, 1.0, 0.0),
    Input("lever", "1", -1.0, 1.0, 0.0),
    Input("gear", "", 0.0, 0.0, "N", choices=("F", "N", "R")),
)
SIGNALS = (
    Signal("position", "m", -1e9, 1e9, True),
    Signal("speed", "m/s", -1e3, 1e3, True),
    Signal("lever_pos", "1", -1e9, 1e9, True),
    Signal("power", "W", -1e9, 1e9, False),
    Signal("fuel_rate", "kg/s", 0, 1e9, False),
)


def toy_spec(max_step: float = 0.02) -> PlantSpec:
    return PlantSpec(
        name="toy",
        signals=SIGNALS,
        inputs=INPUTS,
        max_step=max_step,
        machine_model=ToyMachine,
        site_model=ToySite,
        kpis=toy_kpis,
        figures=toy_figures,
    )


class ToyPlant:
    def __init__(self, *, max_step: float = 0.02, fail_at=None, nan_at=None, terminate_at=None,
                 interrupt_at=None, raise_at=None, animate: bool = False):
        self.spec = toy_spec(max_step)
        self.events = {"fail": fail_at, "nan": nan_at, "terminate": terminate_at,
                       "interrupt": interrupt_at, "raise": raise_at}
        self.animate = animate
        self.resets = 0
        self.steps: list[float] = []  # every h it was stepped with
        self._live = False
        self._closed = False

    def reset(self, machine, site, *, seed=0):
        if self._closed:
            raise PlantError("toy plant is closed")
        self.m, self.site = machine, site
        self.t, self.x, self.v, self.lever = 0.0, 0.0, 0.0, 0.0
        self.power = self.fuel = 0.0
        self._live = True
        self.resets += 1
        return self._result()

    def _result(self, status="ok", reason=None, nan=False):
        return StepResult(
            t=self.t,
            signals={"position": self.x, "speed": math.nan if nan else self.v, "lever_pos": self.lever},
            telemetry={"power": self.power, "fuel_rate": self.fuel},
            status=status,
            reason=reason,
        )

    def _due(self, name: str) -> bool:
        at = self.events[name]
        return at is not None and self.t >= at - 1e-12

    def step(self, inputs, h):
        if not self._live:
            raise PlantError("toy plant: step before reset, after close or after a failure")
        validate_step(self.spec, h)
        validate_inputs(self.spec, inputs)
        if self._due("interrupt"):
            raise KeyboardInterrupt
        if self._due("raise"):
            raise RuntimeError("toy plant blew up")
        self.steps.append(h)
        d = {"F": 1.0, "N": 0.0, "R": -1.0}[inputs["gear"]]
        a = self.m.force_per_mass * inputs["throttle"] * d - self.m.drag * self.v
        self.x += self.v * h
        self.v += a * h
        if inputs["brake"] > 0.5:
            self.v = 0.0
        self.lever += inputs["lever"] * h
        self.power = abs(a * self.v)
        self.fuel = self.m.fuel_per_throttle * inputs["throttle"]
        self.t += h
        if self._due("fail"):
            self._live = False
            return self._result("failed", "toy machine tipped over")
        if self._due("nan"):
            return self._result(nan=True)
        if self._due("terminate"):
            return self._result("terminated", "out of work")
        return self._result()

    def artifacts(self, out_dir):
        p = Path(out_dir) / "toy-artifact.txt"
        p.write_text(f"animate={self.animate}\n")
        return [p]

    def close(self):
        self._live = False
        self._closed = True


def toy_kpis(df_cycle, *, machine, site, rate):
    """Distance, fuel and the cycle numbers seen (to check the runner's slicing)."""
    h = 1.0 / rate
    return {
        "distance_m": float(df_cycle["position"].iloc[-1] - df_cycle["position"].iloc[0]) if len(df_cycle) else None,
        "fuel_g": float(df_cycle["fuel_rate"].sum() * h * 1000.0),
        "rows": len(df_cycle),
        "first_t_s": float(df_cycle["t"].iloc[0]) if len(df_cycle) else None,
        "cycle_numbers": sorted({int(c) for c in df_cycle["cycle"]}),
        "payload_kg": None,
        "steps_per_s": round(rate),  # a setting of the run, the same in every cycle
    }


toy_kpis.not_averaged = ("first_t_s",)  # an instant: the runner gives no top-level mean of it
toy_kpis.per_run = ("steps_per_s",)  # the runner shows its value, not a mean


def toy_figures(df, summary, out_dir, *, machine, site):
    if machine.figure_fails:
        raise ValueError("toy figure failed on purpose")
    p = Path(out_dir) / "toy.png"
    p.write_bytes(b"not really a png\n")
    return [p]


class FakeOperator:
    """Phases of fixed durations in order; after the last the first again (or a final phase).

    A :class:`ruledsl.lang.runtime.driven.DrivenOperator`: what the runner reads of an operator.
    """

    value_names = ("time_in_phase", "seen_position")

    def __init__(self, phases, outputs, params, final=None, nan_at=None):
        self.phases = list(phases)  # [(name, duration_s), ...]; duration None: stay forever
        self.outputs = outputs
        self.params = dict(params)
        self.final_phase = final
        self.nan_at = nan_at
        self.steps = 0

    def reset(self):
        self.index = 0
        self.entry = 0.0
        self.final = False
        self.values = {"time_in_phase": 0.0}
        self.started = False
        self.transitions = 0

    @property
    def phase(self):
        return self.final_phase if self.final else self.phases[self.index][0]

    def step(self, t, signals):
        self.steps += 1
        if not self.started:
            self.started, self.entry = True, t
        _name, dur = self.phases[self.index]
        if not self.final and dur is not None and t - self.entry >= dur - 1e-9:
            if self.index + 1 == len(self.phases) and self.final_phase is not None:
                self.final = True
            else:
                self.index = (self.index + 1) % len(self.phases)
            self.entry = t
            self.transitions += 1
        self.values = {"time_in_phase": t - self.entry, "seen_position": signals["position"]}
        out = dict(self.outputs(self.phase, t - self.entry, self.params))
        if self.nan_at is not None and t >= self.nan_at - 1e-12:
            out["throttle"] = math.nan
        return out


def default_outputs(phase, tip, params):
    """Full throttle forward in 'go' (asks for 1.5: the runner must clamp), reverse in 'back'."""
    if phase == "go":
        return {"throttle": params["push"], "brake": 0.0, "lever": 1.0, "gear": "F"}
    return {"throttle": 0.3, "brake": 0.0, "lever": -1.0, "gear": "R"}


class FakeRuleset:
    """What ``ruledsl.load`` returns, as far as the runner needs: ``name``, ``params``, ``operator``."""

    def __init__(self, phases=(("go", 1.0), ("back", 0.5)), outputs=default_outputs, final=None,
                 nan_at=None, params=None):
        self.name = "toy rules"
        self.phases = phases
        self.outputs = outputs
        self.final = final
        self.nan_at = nan_at
        self.params = params or {"push": (1.5, None), "band": (math.radians(5), "deg")}
        self.last_operator = None

    def operator(self, params):
        self.last_operator = FakeOperator(self.phases, self.outputs, params, self.final, self.nan_at)
        return self.last_operator
