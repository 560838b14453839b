"""Any FMI 2.0 co-simulation FMU as a plant (fmpy), under a contract's names.

``FmuPlant("machine.fmu", "map.toml", contract=SPEC)`` reads the FMU's model description, binds its
variables to the contract (:func:`ruledsl.interop.fmu_bind.bind`: names, units, ranges) and offers
the result as an ordinary plant: ``spec``, ``reset``, ``step``, ``close``, following the input policy
of :mod:`ruledsl.plant` (it passes :func:`ruledsl.plant.conformance.check_plant`).  The contract's machine and
site models, KPIs, figures and ``config_loader`` stay as they are: they describe the machine for the
report; the FMU's own parameters come from the map file's ``[parameters]``.

* ``reset`` instantiates the FMU (then ``fmi2Reset`` for later episodes), sets the map's parameters
  and, when the FMU has an Integer parameter ``seed``, the seed; the start time is 0.
* ``step(inputs, h)`` sets the inputs (converted to the FMU's units), calls ``doStep(t, h)`` with
  ``t`` on the integer grid ``k * h``, and reads every bound output.
* The FMU's own failures end the episode as the interface says: a ``doStep`` that returns
  ``Discard``, ``Error`` or ``Fatal`` (or a non-finite output) gives ``status="failed"`` with the
  FMU's log messages as the reason.  An FMU that failed with ``Fatal`` is instantiated anew by the
  next ``reset``.

Not an FMU, FMI 1.0 or 3.0, model exchange only, a needed variable missing, a unit that cannot be
converted: a :class:`~ruledsl.errors.PlantError` (or a ConfigError for the map file) naming the
file, the variable and a close match.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import shutil
import weakref
import zipfile
from collections import deque
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

from ..errors import PlantError, PlantInputError, UsageError
from ..plant.base import PlantBase
from ..plant.interface import PlantSpec, StepResult, default_plant, load_plant
from .fmu_bind import Binding, bind
from .fmu_common import require
from .fmu_map import FmuMap, load_map

__all__ = ["ContractFmuPlant", "FmuPlant", "fmu_contract", "read_description"]

_STATUS = {1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


def read_description(path: str | os.PathLike):
    """fmpy's model description of an FMI 2.0 co-simulation FMU, or a PlantError saying why not."""
    fmpy = require("fmpy", "an FMU plant")
    p = Path(path)
    if not p.is_file():
        raise PlantError(f"{p}: no such FMU file")
    if not zipfile.is_zipfile(p):
        raise PlantError(f"{p}: not an FMU (an FMU is a zip archive with a modelDescription.xml)")
    try:
        with zipfile.ZipFile(p) as z:
            root = ElementTree.fromstring(z.read("modelDescription.xml"))
    except KeyError:
        raise PlantError(f"{p}: not an FMU (the archive has no modelDescription.xml)") from None
    except (ElementTree.ParseError, zipfile.BadZipFile, OSError) as exc:
        raise PlantError(f"{p}: not a readable FMU: {exc}") from None
    version = root.get("fmiVersion")
    if version != "2.0":
        raise PlantError(f"{p}: an FMI {version} FMU; ruledsl runs FMI 2.0 co-simulation FMUs")
    try:
        md = fmpy.read_model_description(str(p))
    except Exception as exc:  # noqa: BLE001 - fmpy raises plain Exceptions for any malformed description
        raise PlantError(f"{p}: not a readable FMU: {exc}") from None
    if md.coSimulation is None:
        raise PlantError(f"{p}: a model-exchange FMU without co-simulation; export it for co-simulation "
                         f"(FMI 2.0 CS, with its own solver)")
    return md


class FmuPlant(PlantBase):
    """An FMI 2.0 co-simulation FMU behind the plant interface (see the module docstring)."""

    def __init__(self, fmu: str | os.PathLike | None = None, map: str | os.PathLike | FmuMap | None = None, *,
                 contract: PlantSpec, required: Iterable[str] | None = None, name: str = "fmu",
                 instance_name: str = "plant") -> None:
        if fmu is None:
            raise UsageError(f"plant {name!r} needs an FMU file (--fmu FILE)")
        self.path = Path(fmu)
        self._md = read_description(self.path)
        fmap = map if isinstance(map, FmuMap) else (load_map(map) if map is not None else FmuMap())
        self._bind: Binding = bind(self._md, str(self.path), fmap, contract, required=required, name=name)
        self.spec = self._bind.spec
        self.plant_label = self.spec.name  # errors say "<name>: step() after close()"
        self._instance_name = instance_name
        self._dir: str | None = None
        self._fmu = None
        self._alive = False  # an instance that may be reset (not after Fatal)
        self._log: deque = deque(maxlen=50)
        self._prepare_values()

    # ------------------------------------------------------------------ set-up
    def _prepare_values(self) -> None:
        import ctypes

        b = self._bind
        real_in = [p for p in b.inputs if p.type == "Real"]
        int_in = [p for p in b.inputs if p.type != "Real"]
        self._real_in = [(p.name, 1.0 / p.factor) for p in real_in]
        self._int_in = [(p.name, p.values) for p in int_in]
        self._rin_vr, self._rin_val = self._arrays(ctypes.c_uint, ctypes.c_double, [p.vr for p in real_in])
        self._iin_vr, self._iin_val = self._arrays(ctypes.c_uint, ctypes.c_int, [p.vr for p in int_in])
        groups = {"Real": [], "Integer": [], "Boolean": []}
        for p in b.signals:
            groups["Integer" if p.type == "Enumeration" else p.type].append(p)
        self._outs = []  # (fmi2GetX, value references, values, names, factors or None for Boolean)
        for kind, ports in groups.items():
            if not ports:
                continue
            ctype = ctypes.c_double if kind == "Real" else ctypes.c_int
            vr, val = self._arrays(ctypes.c_uint, ctype, [p.vr for p in ports])
            factors = None if kind == "Boolean" else [float(p.factor) for p in ports]
            self._outs.append((kind, vr, val, [p.name for p in ports], factors))
        sensed = {s.name for s in self.spec.signals if s.sensed}
        self._out_names = [n for *_, names, _f in self._outs for n in names]
        idx_s = [i for i, n in enumerate(self._out_names) if n in sensed]
        idx_t = [i for i, n in enumerate(self._out_names) if n not in sensed]
        self._split = ([self._out_names[i] for i in idx_s], idx_s, [self._out_names[i] for i in idx_t], idx_t)

    @staticmethod
    def _arrays(vr_type, value_type, vrs: list[int]):
        return (vr_type * len(vrs))(*vrs), (value_type * len(vrs))()

    def _logger(self, env, instance, status, category, message) -> None:
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        self._log.append((int(status), text))

    def _instantiate(self) -> None:
        fmpy = require("fmpy", "an FMU plant")
        from ctypes import byref

        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        if self._dir is None:
            try:
                self._dir = fmpy.extract(str(self.path))
            except Exception as exc:  # noqa: BLE001
                raise PlantError(f"{self.path}: cannot unpack the FMU: {exc}") from None
            # a plant nobody closed still leaves no unpacked copy behind
            self._cleanup = weakref.finalize(self, shutil.rmtree, self._dir, ignore_errors=True)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(byref(cb))  # formats the FMU's printf-style messages
        except Exception:  # noqa: BLE001, S110 - without the proxy the messages stay unformatted
            pass
        self._callbacks = cb
        md = self._md
        try:
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=self._dir, modelIdentifier=md.coSimulation.modelIdentifier,
                            instanceName=self._instance_name)
            fmu.instantiate(callbacks=cb, loggingOn=True)
        except Exception as exc:  # noqa: BLE001
            raise PlantError(f"{self.path}: cannot instantiate the FMU: {exc}{self._messages(0)}") from None
        self._fmu = fmu
        self._gets = [getattr(fmu, f"fmi2Get{kind}") for kind, *_ in self._outs]
        self._alive = True

    def _messages(self, at_least: int = 2) -> str:
        picked = [m for s, m in self._log if s >= at_least] or [m for _, m in list(self._log)[-3:]]
        return ("; FMU says: " + " | ".join(picked)) if picked else ""

    # ------------------------------------------------------------------ interface
    def reset(self, machine: Any = None, site: Any = None, *, seed: int = 0) -> StepResult:
        self._log.clear()
        try:
            if self._alive:
                self._fmu.reset()
            else:
                self._instantiate()
            fmu = self._fmu
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            for _name, vr, kind, value in self._bind.parameters:
                getattr(fmu, f"set{'Integer' if kind == 'Enumeration' else kind}")([vr], [value])
            if self._bind.seed_vr is not None:
                fmu.setInteger([self._bind.seed_vr], [int(seed)])
            fmu.exitInitializationMode()
        except PlantError:
            raise
        except Exception as exc:  # noqa: BLE001 - fmpy's FMICallException and friends
            self._alive = False
            raise PlantError(f"{self.path}: the FMU failed to initialise: {exc}{self._messages()}") from None
        self.begin_episode()
        obs = self._read()
        if isinstance(obs, str):
            return self._fail(obs)
        return self._result(obs)

    def step(self, inputs: Mapping[str, float | str], h: float) -> StepResult:
        self.check_step(inputs, h)
        if self._bind.fixed_step and h != self.spec.max_step:
            raise PlantInputError(f"{self.path} takes only steps of {self.spec.max_step!r} s (it cannot handle "
                                  f"other communication steps), got {h!r}")
        fmu = self._fmu
        self._log.clear()
        try:
            if self._real_in:
                self._rin_val[:] = [float(inputs[n]) * inv for n, inv in self._real_in]
                fmu.fmi2SetReal(fmu.component, self._rin_vr, len(self._real_in), self._rin_val)
            if self._int_in:
                self._iin_val[:] = [values[inputs[n]] for n, values in self._int_in]
                fmu.fmi2SetInteger(fmu.component, self._iin_vr, len(self._int_in), self._iin_val)
            fmu.fmi2DoStep(fmu.component, self._t, h, 1)
        except Exception as exc:  # noqa: BLE001 - FMICallException: Discard, Error or Fatal
            status = getattr(exc, "status", None)
            if status == 4:
                self._alive = False
            self.advance_time(h)
            what = _STATUS.get(status, "an error")
            return self._fail(f"the FMU returned {what} from doStep at t = {self._t - h:.6g} s"
                              f"{self._messages()}" if status else f"the FMU failed: {exc}{self._messages()}")
        self.advance_time(h)
        obs = self._read()
        if isinstance(obs, str):
            return self._fail(obs)
        return self._result(obs)

    def close(self) -> None:
        if self._fmu is not None and self._alive:
            try:
                self._fmu.terminate()
            except Exception:  # noqa: BLE001, S110 - closing: a failed terminate changes nothing
                pass
            try:
                self._fmu.freeInstance()
            except Exception:  # noqa: BLE001, S110
                pass
        self._fmu = None
        self._alive = False
        self.mark_closed()
        if self._dir is not None:
            self._cleanup()
            self._dir = None

    # ------------------------------------------------------------------ internals
    def _read(self) -> tuple[dict[str, float], dict[str, float]] | str:
        """(sensed signals, telemetry) from the FMU's outputs, or the reason they cannot be had."""
        fmu = self._fmu
        values: list[float] = []
        try:
            for (_, vr, val, names, factors), get in zip(self._outs, self._gets):
                get(fmu.component, vr, len(names), val)
                if factors is None:  # Boolean
                    values += [1.0 if v else 0.0 for v in val]
                else:
                    values += [v * f for v, f in zip(val, factors)]
        except Exception as exc:  # noqa: BLE001
            return f"the FMU failed to report its outputs: {exc}{self._messages()}"
        if not math.isfinite(sum(values)):
            bad = next(n for n, v in zip(self._out_names, values) if not math.isfinite(v))
            return f"the FMU's output for {bad!r} is not finite at t = {self._t:.6g} s"
        split = self._split
        return (dict(zip(split[0], [values[i] for i in split[1]])),
                dict(zip(split[2], [values[i] for i in split[3]])))

    def _result(self, obs: tuple[dict[str, float], dict[str, float]]) -> StepResult:
        return StepResult(self._t, obs[0], obs[1])

    def _fail(self, reason: str) -> StepResult:
        return self.failed_result(reason)


# ----------------------------------------------------------------------------------------------
# The plant "fmu": an FMU under the contract of a registered plant


def fmu_contract(plant: str | None = None) -> PlantSpec:
    """The contract of the plant ``fmu``: the spec of the registered plant ``plant`` (None: the
    default plant), its signals, inputs, hooks and headline KPIs, renamed ``fmu``.

    Its ``max_step`` (1 s) is what ``ruledsl check`` reads before any FMU is opened; the spec bound
    to an FMU takes the FMU's own default step instead (or the map file's ``max_step``).
    """
    return _contract(default_plant() if plant is None else plant)


@functools.cache
def _contract(plant: str) -> PlantSpec:
    if plant == "fmu":
        raise UsageError("the plant 'fmu' takes the contract of another plant, not its own")
    spec = getattr(load_plant(plant), "spec", None)
    if not isinstance(spec, PlantSpec):
        raise PlantError(f"plant {plant!r} has no spec before it is built, so it cannot be the contract of an FMU")
    doc = (f"any FMI 2.0 co-simulation FMU (--fmu FILE) under the signals and inputs of the plant {plant!r}, "
           f"matched by name or map file; the FMU's own default step size bounds the sub-steps")
    return dataclasses.replace(spec, name="fmu", max_step=1.0, doc=doc)


class _ContractSpec:
    """The class attribute ``spec`` of :class:`ContractFmuPlant`: the default contract, looked up
    when first read (an instance's own ``spec``, bound to its FMU, hides it)."""

    def __get__(self, instance: Any, owner: type) -> PlantSpec:
        return fmu_contract()


class ContractFmuPlant(FmuPlant):
    """The plant ``fmu`` (entry-point group ``ruledsl.plants``): the FMU file ``fmu`` (``--fmu``),
    an optional map file ``map`` (``--fmu-map``), under the contract of the registered plant
    ``contract`` (None: the default plant, see :func:`fmu_contract`).

    Every input of the contract and every sensed signal must be in the FMU: they are what a ruleset
    drives and reads; telemetry is optional (a KPI whose telemetry is missing is reported as None).
    The class's ``spec`` is the default contract (what ``ruledsl check``, ``plants`` and
    ``signals`` read before any FMU is opened); each instance's ``spec`` is the one bound to its FMU.
    """

    spec = _ContractSpec()

    def __init__(self, fmu: str | os.PathLike | None = None, map: str | os.PathLike | FmuMap | None = None, *,
                 contract: str | None = None, instance_name: str = "plant") -> None:
        spec = fmu_contract(contract)
        super().__init__(fmu, map, contract=spec, required=[s.name for s in spec.sensed], name="fmu",
                         instance_name=instance_name)
