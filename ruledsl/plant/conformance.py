"""The conformance suite: does a plant honour the interface of :mod:`ruledsl.plant.interface`?

:func:`check_plant` builds a plant, runs it and composes the small checks below, each of which
raises :class:`ConformanceFailure` with what is wrong:

* :func:`check_spec`: the spec is well formed (unique names, ordered ranges, a positive step);
* :func:`check_hooks`: every model of the spec a class (those the spec imports when asked for are
  imported here) and the default machine and site built-ins the plant lists;
* :func:`check_step_before_reset`: ``step`` before ``reset`` raises :class:`~ruledsl.errors.PlantError`;
* :func:`check_episode`: every step gives the spec's names, floats, finite values while ``ok``, a
  known status, and time advanced exactly by ``h``;
* :func:`check_determinism`: the same episode again (after ``reset``, and on a fresh instance) is
  bit-identical;
* :func:`check_input_policy`: bad step sizes and out-of-range, missing and unknown inputs are
  refused with :class:`~ruledsl.errors.PlantInputError` and do not advance time;
* :func:`check_close`: ``close`` is idempotent and ``step`` after it raises ``PlantError``.

The tests run it over every plant of the entry-point group ``ruledsl.plants``;
``ruledsl run --check-plant`` runs it on the run's plant, machine and site before the run.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping
from typing import Any

from ..errors import PlantError, PlantInputError, did_you_mean
from .interface import Plant, PlantSpec, StepResult

__all__ = [
    "ConformanceFailure",
    "check_close",
    "check_determinism",
    "check_episode",
    "check_hooks",
    "check_input_policy",
    "check_plant",
    "check_spec",
    "check_step_before_reset",
    "neutral_inputs",
    "same_step",
]


class ConformanceFailure(AssertionError):
    """A plant does not honour the interface."""


def neutral_inputs(spec: PlantSpec) -> dict[str, float | str]:
    """Every input of ``spec`` at its neutral value."""
    return {i.name: i.neutral for i in spec.inputs}


def _fail(msg: str) -> None:
    raise ConformanceFailure(msg)


def _bits(d: Mapping[str, float]) -> dict[str, bytes]:
    return {k: struct.pack("<d", float(v)) for k, v in d.items()}


def same_step(a: StepResult, b: StepResult) -> bool:
    """Two step results bit for bit: time, status, signals and telemetry."""
    return a.t == b.t and a.status == b.status and _bits(a.signals) == _bits(b.signals) \
        and _bits(a.telemetry) == _bits(b.telemetry)


def check_spec(spec: Any) -> str:
    if not isinstance(spec, PlantSpec):
        _fail("plant.spec is not a PlantSpec")
    names = [s.name for s in spec.signals]
    if len(set(names)) != len(names):
        _fail("duplicate signal names in spec")
    if len({i.name for i in spec.inputs}) != len(spec.inputs):
        _fail("duplicate input names in spec")
    if set(names) & {i.name for i in spec.inputs}:
        _fail("a name is both a signal and an input")
    for s in spec.signals:
        if not (s.low <= s.high):
            _fail(f"signal {s.name!r} has low > high")
    if not (math.isfinite(spec.max_step) and spec.max_step > 0):
        _fail("spec.max_step must be a positive finite number")
    return "spec is well formed"


def check_hooks(spec: PlantSpec) -> str:
    """Every model a class (a model the spec imports when asked for is imported here) and every
    default a name the plant's ``config_names`` lists: a mistake fails here, not when a run ends.
    (That each hook is callable the spec itself checks when it is built.)"""
    for kind in ("machine", "site"):
        try:
            model = spec.model(kind)
        except (ImportError, AttributeError) as exc:
            _fail(f"spec's {kind} model cannot be imported: {type(exc).__name__}: {exc}")
        if model is not None and not isinstance(model, type):
            _fail(f"spec's {kind} model is not a class")
        try:
            default = spec.default(kind)
        except (ImportError, AttributeError) as exc:
            _fail(f"spec's default {kind} cannot be imported: {type(exc).__name__}: {exc}")
        if default is None:
            continue
        if not isinstance(default, str) or not default:
            _fail(f"spec's default {kind} is {default!r}, not a name")
        if spec.config_names is not None:
            try:
                names = list(spec.config_names(kind))
            except (ImportError, AttributeError) as exc:
                _fail(f"spec.config_names cannot be imported: {type(exc).__name__}: {exc}")
            if default not in names:
                _fail(f"spec's default {kind} {default!r} is not one of its built-in {kind}s "
                      f"({', '.join(names) or 'none'}){did_you_mean(default, names)}")
    return "hooks and models resolve"


def check_step_before_reset(plant: Plant, h: float) -> str:
    try:
        plant.step(neutral_inputs(plant.spec), h)
    except PlantError:
        return "step before reset raises PlantError"
    _fail("step() before reset() did not raise PlantError")


def check_episode(first: list[StepResult], spec: PlantSpec, h: float, steps: int) -> str:
    """``first``: the reset's result, then one result per step."""
    if first[0].t != 0.0:
        _fail(f"reset() returned t={first[0].t!r}, expected 0.0")
    sensed = {s.name for s in spec.signals if s.sensed}
    tele = {s.name for s in spec.signals if not s.sensed}
    for k, r in enumerate(first):
        if set(r.signals) != sensed:
            miss = sensed - set(r.signals)
            extra = set(r.signals) - sensed
            _fail(f"step {k}: signals differ from spec (missing {sorted(miss)}, extra {sorted(extra)})")
        if set(r.telemetry) != tele:
            miss = tele - set(r.telemetry)
            extra = set(r.telemetry) - tele
            _fail(f"step {k}: telemetry differs from spec (missing {sorted(miss)}, extra {sorted(extra)})")
        for d in (r.signals, r.telemetry):
            for name, v in d.items():
                if not isinstance(v, float):
                    _fail(f"step {k}: {name!r} is {type(v).__name__}, expected float")
                if r.status == "ok" and not math.isfinite(v):
                    _fail(f"step {k}: {name!r} is not finite ({v!r}) while status is ok")
        if r.status not in ("ok", "terminated", "failed"):
            _fail(f"step {k}: bad status {r.status!r}")
        if r.status == "failed" and not r.reason:
            _fail(f"step {k}: failed without a reason")
        # exact time advance on the integer grid
        if r.t != k * h and abs(r.t - k * h) > 1e-12 * max(1.0, k * h):
            _fail(f"step {k}: t={r.t!r}, expected {k * h!r} (exact time advance)")
    if first[-1].status != "ok" and len(first) < steps + 1:
        _fail(f"plant stopped early with status {first[-1].status!r}: {first[-1].reason}")
    return f"{steps} steps: names, types, finiteness and exact time advance"


def check_determinism(first: list[StepResult], again: list[StepResult], fresh: list[StepResult]) -> str:
    """``again``: the same episode on the same instance after ``reset``; ``fresh``: on a new instance."""
    for k, (a, b, c) in enumerate(zip(first, again, fresh)):
        if not same_step(a, b):
            _fail(f"step {k}: not bitwise reproducible after reset() on the same instance")
        if not same_step(a, c):
            _fail(f"step {k}: not bitwise reproducible on a fresh instance")
    return "bitwise determinism (same instance after reset, fresh instance)"


def check_input_policy(plant: Plant, good: Mapping[str, float | str], h: float) -> str:
    """On a freshly reset ``plant``: refusals that do not advance time, then one good step to ``h``."""
    spec = plant.spec

    def must_reject(inputs: Mapping[str, Any], hh: float, what: str) -> None:
        try:
            plant.step(inputs, hh)
        except PlantInputError:
            return
        _fail(f"plant accepted {what}")

    good = dict(good)
    for bad_h in (0.0, -h, float("nan"), float("inf"), spec.max_step * 2):
        must_reject(good, bad_h, f"step size {bad_h!r}")
    for inp in spec.inputs:
        if inp.discrete:
            bad = dict(good)
            bad[inp.name] = "no-such-choice"
            must_reject(bad, h, f"{inp.name}='no-such-choice'")
        else:
            for v in (inp.high + 0.5 * (inp.high - inp.low) + 1, inp.low - 0.5 * (inp.high - inp.low) - 1, float("nan")):
                bad = dict(good)
                bad[inp.name] = v
                must_reject(bad, h, f"{inp.name}={v!r}")
        missing = dict(good)
        del missing[inp.name]
        must_reject(missing, h, f"inputs without {inp.name!r}")
    extra = dict(good)
    extra["no_such_input"] = 0.0
    must_reject(extra, h, "an unknown input")
    # a rejected step must not advance time
    r = plant.step(good, h)
    if r.t != h:
        _fail(f"after rejected steps the first good step ended at t={r.t!r}, expected {h!r}")
    return "rejects bad step sizes and out-of-range, missing and unknown inputs without advancing"


def check_close(plant: Plant, good: Mapping[str, float | str], h: float) -> str:
    plant.close()
    plant.close()
    try:
        plant.step(good, h)
    except PlantError:
        return "close is idempotent; step after close raises PlantError"
    _fail("step() after close() did not raise PlantError")


def check_plant(
    factory: Callable[[], Plant],
    machine: Any = None,
    site: Any = None,
    *,
    steps: int = 50,
    h: float | None = None,
    input_script: Callable[[int, PlantSpec], Mapping[str, float | str]] | None = None,
    seed: int = 0,
) -> list[str]:
    """Run the conformance suite against ``factory()``; raise ConformanceFailure or return the checks done.

    ``machine`` and ``site`` default to ``spec.model("machine")()`` / ``spec.model("site")()``.
    ``input_script(k, spec)`` gives the inputs of step ``k`` (default: every input at its default),
    so a plant can be exercised beyond idling.
    """
    plant = factory()
    spec = getattr(plant, "spec", None)
    done = [check_spec(spec), check_hooks(spec)]
    if machine is None and spec.model("machine") is not None:
        machine = spec.model("machine")()
    if site is None and spec.model("site") is not None:
        site = spec.model("site")()
    h = spec.max_step if h is None else h

    def script(k: int) -> Mapping[str, float | str]:
        if input_script is not None:
            return input_script(k, spec)
        return neutral_inputs(spec)

    def episode(p: Plant) -> list[StepResult]:
        out = [p.reset(machine, site, seed=seed)]
        for k in range(steps):
            r = p.step(script(k), h)
            out.append(r)
            if r.status != "ok":
                break
        return out

    done.append(check_step_before_reset(plant, h))
    first = episode(plant)
    done.append(check_episode(first, spec, h, steps))
    again = episode(plant)
    other = factory()
    done.append(check_determinism(first, again, episode(other)))
    other.close()
    plant.reset(machine, site, seed=seed)
    good = dict(script(0))
    done.append(check_input_policy(plant, good, h))
    done.append(check_close(plant, good, h))
    return done
