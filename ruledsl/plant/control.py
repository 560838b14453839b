"""One control period: the inputs a controller holds, clamped and handed to a plant in sub-steps.

The runner (:mod:`ruledsl.run`), the Gymnasium environment (:mod:`ruledsl.interop.gym_env`), the
rule policy (:mod:`ruledsl.gym`) and the FMUs (:mod:`ruledsl.interop`) all drive a plant the same
way, so the rules for doing it live here once:

* a controller's outputs are *clamped* to the plant's declared ranges (a rule can never push a
  plant out of range; the plant itself rejects, it does not clamp); a continuous output that is
  missing takes the input's neutral value, a NaN is refused; a discrete output that is missing
  takes its neutral choice;
* the control period ``h = 1 / rate`` is split into ``n_sub`` equal sub-steps of at most the
  plant's ``max_step``; the inputs are held over all of them, and the sub-stepping stops at the
  first result whose status is not ``"ok"``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

__all__ = ["ControlStep", "substeps"]


def substeps(h: float, max_step: float) -> tuple[int, float]:
    """``(n, h / n)``: the fewest equal sub-steps of ``h`` none longer than ``max_step``."""
    n = max(1, math.ceil(h / max_step - 1e-9))
    return n, h / n


class ControlStep:
    """The clamping and sub-stepping of one control period for a plant spec at ``rate`` Hz."""

    def __init__(self, spec: Any, rate: float):
        self.spec = spec
        self.rate = float(rate)
        self.h = 1.0 / self.rate
        self.n_sub, self.h_sub = substeps(self.h, spec.max_step)
        self.continuous = [(i.name, float(i.low), float(i.high), i.neutral) for i in spec.inputs if i.choices is None]
        self.discrete = [(i.name, i.neutral, tuple(i.choices)) for i in spec.inputs if i.choices is not None]

    def clamp(self, raw: Mapping[str, Any]) -> tuple[dict[str, Any], str | None]:
        """``(inputs, None)``: every input of the spec, continuous ones clamped to their range.

        ``(partial inputs, name)`` when the continuous output ``name`` is NaN: the caller fails.
        """
        u: dict[str, Any] = {}
        for name, lo, hi, neutral in self.continuous:
            v = float(raw.get(name, neutral))
            if math.isnan(v):
                return u, name
            u[name] = lo if v < lo else (hi if hi < v else v)  # lo if v < lo else min(v, hi)
        for name, neutral, _choices in self.discrete:
            u[name] = raw.get(name, neutral)
        return u, None

    def advance(self, plant: Any, u: Mapping[str, Any]) -> Any:
        """Hold ``u`` over one control period; the last sub-step's result (or the first not ok)."""
        r = None
        for _ in range(self.n_sub):
            r = plant.step(u, self.h_sub)
            if r.status != "ok":
                break
        return r
