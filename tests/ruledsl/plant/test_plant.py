"""The conformance suite itself: a good plant passes, each kind of broken plant is caught."""

from __future__ import annotations

import math
import random

import pytest

from ruledsl.errors import PlantError, PlantInputError
from ruledsl.plant.conformance import ConformanceFailure, check_plant
from ruledsl.plant.interface import (
    Input,
    PlantSpec,
    Signal,
    StepResult,
    load_plant,
    validate_inputs,
    validate_step,
)

SPEC = PlantSpec(
    name="cart",
    signals=(
        Signal("x", "m", -1e6, 1e6, True),
        Signal("v", "m/s", -100, 100, True),
        Signal("power", "W", -1e9, 1e9, False),
    ),
    inputs=(
        Input("throttle", "1", 0.0, 1.0, 0.0),
        Input("gear", "", 0, 0, "N", choices=("F", "N", "R")),
    ),
    max_step=0.05,
)


class Cart:
    """A 1-D cart: force = 1000 N * throttle * direction, mass 100 kg, exact integration."""

    spec = SPEC

    def __init__(self):
        self._state = None
        self._closed = False

    def reset(self, machine, site, *, seed=0):
        self._closed = False
        self._k = 0
        self._x = 0.0
        self._v = 0.0
        self._state = "ok"
        return self._result(0.0, 0.0)

    def _result(self, t, p):
        return StepResult(t=t, signals={"x": self._x, "v": self._v}, telemetry={"power": p})

    def step(self, inputs, h):
        if self._closed or self._state is None:
            raise PlantError("step before reset or after close")
        validate_step(self.spec, h)
        validate_inputs(self.spec, inputs)
        direction = {"F": 1.0, "N": 0.0, "R": -1.0}[inputs["gear"]]
        a = 10.0 * inputs["throttle"] * direction
        self._x += self._v * h + 0.5 * a * h * h
        self._v += a * h
        self._k += 1
        return self._result(self._k * h, 100.0 * a * self._v)

    def close(self):
        self._closed = True


def test_good_plant_passes():
    done = check_plant(Cart)
    assert any("determinism" in d for d in done)
    assert len(done) >= 5


def test_cart_matches_hand_calculation():
    cart = Cart()
    cart.reset(None, None)
    r = None
    for _ in range(20):
        r = cart.step({"throttle": 1.0, "gear": "F"}, 0.05)
    # constant acceleration 10 m/s^2 for 1 s: x = a t^2 / 2 = 5 m, v = 10 m/s
    assert math.isclose(r.signals["x"], 5.0, rel_tol=1e-12)
    assert math.isclose(r.signals["v"], 10.0, rel_tol=1e-12)
    assert r.t == pytest.approx(1.0, abs=1e-12)


class Noisy(Cart):
    def step(self, inputs, h):
        r = super().step(inputs, h)
        r.signals["x"] += random.random() * 1e-9
        return r


class Clamping(Cart):
    def step(self, inputs, h):
        if self._closed or self._state is None:
            raise PlantError("closed")
        inputs = dict(inputs)
        inputs["throttle"] = min(1.0, max(0.0, inputs.get("throttle", 0.0))) if not math.isnan(
            inputs.get("throttle", 0.0)) else 0.0
        return super().step(inputs, h)


class Drifting(Cart):
    def step(self, inputs, h):
        r = super().step(inputs, h)
        r.t = self._k * h * (1 + 1e-9)
        return r


class MissingSignal(Cart):
    def _result(self, t, p):
        r = super()._result(t, p)
        del r.signals["v"]
        return r


class NoGuard(Cart):
    def step(self, inputs, h):
        if self._state is None:
            self.reset(None, None)
        return super().step(inputs, h)


@pytest.mark.parametrize(
    "plant, words",
    [
        (Noisy, "reproducible"),
        (Clamping, "accepted"),
        (Drifting, "exact time"),
        (MissingSignal, "missing"),
        (NoGuard, "before reset"),
    ],
)
def test_broken_plants_are_caught(plant, words):
    with pytest.raises(ConformanceFailure, match=words):
        check_plant(plant)


def test_validate_inputs_policy():
    good = {"throttle": 0.5, "gear": "F"}
    validate_inputs(SPEC, good)
    validate_inputs(SPEC, {"throttle": 1.0 + 1e-12, "gear": "F"})  # rounding tolerance
    for bad in ({"throttle": 1.1, "gear": "F"}, {"throttle": float("nan"), "gear": "F"},
                {"throttle": True, "gear": "F"}, {"throttle": 0.5, "gear": "F5"}, {"gear": "F"},
                {"throttle": 0.5, "gear": "F", "extra": 1.0}):
        with pytest.raises(PlantInputError):
            validate_inputs(SPEC, bad)
    for h in (0, -0.01, float("inf"), 0.051):
        with pytest.raises(PlantInputError):
            validate_step(SPEC, h)
    validate_step(SPEC, 0.05)


def test_validate_inputs_quick_path_passes_and_refuses_what_the_policy_does():
    import numpy as np

    # what the every-step shortcut does not take goes through the full checks: ints, numpy floats
    # and values on the tolerance pass; the first violation is named in the same words
    for ok in ({"throttle": 1, "gear": "N"}, {"throttle": np.float64(0.25), "gear": "R"},
               {"throttle": -1e-10, "gear": "F"}):
        validate_inputs(SPEC, ok)
    cases = [
        ({"throttle": 0.5, "extra": 1.0}, "missing input 'gear'"),  # as many keys as inputs, one wrong
        ({"throttle": 1.0 + 1e-6, "gear": "F"}, "input 'throttle' = 1.000001 is outside [0.0, 1.0]"),
        ({"throttle": float("inf"), "gear": "F"}, "must be a finite number, got inf"),
        ({"throttle": "0.5", "gear": "F"}, "must be a finite number, got '0.5'"),
        ({"throttle": 0.5, "gear": 1}, "must be one of F, N, R; got 1"),
        ({"throttle": 0.5, "gear": "F", "extra": 1.0}, "unknown input(s) extra"),
    ]
    for inputs, words in cases:
        with pytest.raises(PlantInputError) as exc:
            validate_inputs(SPEC, inputs)
        assert words in str(exc.value)
    validate_step(SPEC, 0.05 * (1 + 1e-10))  # the tolerance, on the shortcut too
    for h in (float("nan"), True, 1e-3j):
        with pytest.raises(PlantInputError):
            validate_step(SPEC, h)


def test_unknown_plant_has_a_hint():
    with pytest.raises(PlantError, match="unknown plant"):
        load_plant("no-such-plant")


def test_plant_by_module_attribute():
    assert load_plant("tests.ruledsl.plant.test_plant:Cart") is Cart


def test_the_default_plant_comes_from_the_registry(monkeypatch):
    """The default is the one name in ``ruledsl.default_plant``, else the only plant registered."""
    import importlib.metadata
    from importlib.metadata import EntryPoint

    from ruledsl.errors import UnknownPlantError
    from ruledsl.plant.interface import DEFAULT_GROUP, ENTRY_POINT_GROUP, default_plant

    groups = {ENTRY_POINT_GROUP: [EntryPoint("a", "m:A", ENTRY_POINT_GROUP), EntryPoint("b", "m:B", ENTRY_POINT_GROUP)],
              DEFAULT_GROUP: [EntryPoint("b", "m:B", DEFAULT_GROUP)]}
    monkeypatch.setattr(importlib.metadata, "entry_points", lambda group: groups.get(group, []))
    assert default_plant() == "b"
    groups[DEFAULT_GROUP] = []  # none named: two plants are no default
    with pytest.raises(UnknownPlantError, match="no default plant: none is registered.*known plants: a, b"):
        default_plant()
    groups[ENTRY_POINT_GROUP] = groups[ENTRY_POINT_GROUP][:1]  # one plant: that one
    assert default_plant() == "a"
    groups[DEFAULT_GROUP] = [EntryPoint("a", "m:A", DEFAULT_GROUP), EntryPoint("c", "m:C", DEFAULT_GROUP)]
    with pytest.raises(UnknownPlantError, match=r"several are \(a, c\)"):
        default_plant()


def test_a_hook_that_is_not_callable_fails_when_the_spec_is_built_not_when_a_run_ends():
    """Hooks are Python callables: a name (the old ``"module:attr"`` form) or any other value is
    refused by PlantSpec itself, with the way to pass a hook that lives in a heavy module."""
    import dataclasses

    with pytest.raises(ValueError, match="kpis must be callable, got 'tests.toyplant:toy_kpis' "
                                         r"\(pass the function itself; one in a heavy module may be a small function"):
        dataclasses.replace(SPEC, kpis="tests.toyplant:toy_kpis")
    with pytest.raises(ValueError, match="figures must be callable, got 3"):
        dataclasses.replace(SPEC, figures=3)
    with pytest.raises(ValueError, match="machine_model must be callable"):
        dataclasses.replace(SPEC, machine_model="tests.toyplant:ToyMachine")
    with pytest.raises(ValueError, match="default_site must be a non-empty name or a function, got ''"):
        dataclasses.replace(SPEC, default_site="")
    kpis = lambda df, spec, ctx: {}
    assert dataclasses.replace(SPEC, kpis=kpis).resolve("kpis") is kpis


def test_the_hook_check_imports_the_models_and_checks_the_defaults_against_the_built_ins():
    """A model the spec imports when asked for is imported by the conformance suite's hook check
    (the tests run it over every plant), and a default machine or site must be a built-in."""
    import dataclasses

    from ruledsl.plant.conformance import check_hooks

    def broken_model():
        from tests.toyplant import NoSuchMachine  # noqa: F401 - the misspelt import under test

    with pytest.raises(ConformanceFailure, match="spec's machine model cannot be imported: ImportError"):
        check_hooks(dataclasses.replace(SPEC, machine_model=broken_model))
    with pytest.raises(ConformanceFailure, match="spec's site model is not a class"):
        check_hooks(dataclasses.replace(SPEC, site_model=lambda: 3))
    names = lambda kind: {"machine": ["small", "big"], "site": ["yard"]}[kind]
    spec = dataclasses.replace(SPEC, config_names=names, default_machine="smal", default_site=lambda: "yard")
    with pytest.raises(ConformanceFailure, match=r"default machine 'smal' is not one of its built-in machines "
                                                 r"\(small, big\) \(did you mean 'small'\?\)"):
        check_hooks(spec)
    assert check_hooks(dataclasses.replace(spec, default_machine="small")) == "hooks and models resolve"
    from tests.toyplant import ToyMachine

    assert dataclasses.replace(spec, machine_model=lambda: ToyMachine).model("machine") is ToyMachine
    assert dataclasses.replace(spec, machine_model=ToyMachine).model("machine") is ToyMachine


def test_plant_base_gives_the_guards_and_an_exact_clock():
    """A plant on PlantBase passes the conformance suite with no guard of its own; its clock is
    k * h while the steps are equal (0.01 added 100 times is not 1.0; 100 * 0.01 is) and a sum after."""
    from ruledsl.plant.base import PlantBase

    class Still(PlantBase):
        spec = SPEC

        def reset(self, machine=None, site=None, *, seed=0):
            self.begin_episode()
            return StepResult(0.0, {"x": 0.0, "v": 0.0}, {"power": 0.0})

        def step(self, inputs, h):
            self.check_step(inputs, h)
            self.advance_time(h)
            return StepResult(self._t, {"x": 0.0, "v": 0.0}, {"power": float(inputs["throttle"])})

        def close(self):
            self.mark_closed()

    assert len(check_plant(Still)) == 7
    u = {"throttle": 0.0, "gear": "N"}
    p = Still()
    p.reset()
    t = [p.step(u, 0.01).t for _ in range(100)]
    assert t[-1] == 1.0 and sum([0.01] * 100) != 1.0
    assert p.step(u, 0.02).t == 1.0 + 0.02  # mixed sizes: accumulated from here on
    with pytest.raises(PlantError, match=r"plant 'cart': step\(\) before reset"):
        Still().step(u, 0.01)
    assert p.failed_result("jammed").status == "failed"
    with pytest.raises(PlantError, match=r"the episode has failed \(jammed\); call reset"):
        p.step(u, 0.01)
