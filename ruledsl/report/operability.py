"""Operability measures of a run (the paper's section 7): how hard the operator works the levers.

Two numbers per continuous input channel, from the operator's inputs sampled at the operator rate:

* **Operator input dose**, after the vibration dose value (VDV, ISO 2631) that weights peaks with
  the fourth power: ``dose = (integral of |du/dt|^4 dt)^(1/4)``.  ``du/dt`` is the forward
  difference of the samples, ``(u[k+1] - u[k]) / h``, and the integral sums over the intervals, so a
  ramp ``u = a t`` held for ``T`` seconds has dose ``a * T^(1/4)`` exactly.  The unit is
  ``[u] s^-3/4`` (for a lever in -1..1: ``1/s^(3/4)``).  Fast, jerky lever work scores high; a
  slow sweep scores low, and the fourth power makes a few snaps count more than many small moves.
* **Lever reversals**: the number of times the direction of movement (the sign of ``du/dt``)
  changes.  Moves smaller than a dead band are ignored: after a turning point the lever must move at
  least ``dead_band`` (in the channel's units, default :data:`DEAD_BAND` = 0.02, i.e. 2 % of a
  0..1 pedal stroke) the other way before the change counts, so numerical jitter and a hand's
  tremor do not count as reversals.  Holding still does not end a direction.

Both are plain functions of arrays; :func:`operability` applies them to every continuous channel of
a recorded time series.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

__all__ = ["DEAD_BAND", "flat_operability", "input_dose", "operability", "reversals"]

DEAD_BAND = 0.02


def input_dose(u: Sequence[float] | np.ndarray, h: float) -> float:
    """``(sum over intervals of |du/dt|^4 * h)^(1/4)`` for samples ``u`` spaced ``h`` seconds apart.

    Fewer than two samples give 0.  Non-finite samples make the result NaN (the caller decides).
    """
    if not (h > 0 and math.isfinite(h)):
        raise ValueError(f"sample spacing h must be a finite number > 0, got {h!r}")
    x = np.asarray(u, dtype=float)
    if x.size < 2:
        return 0.0
    rate = np.diff(x) / h
    return float(np.sum(rate**4) * h) ** 0.25


def reversals(u: Sequence[float] | np.ndarray, dead_band: float = DEAD_BAND) -> int:
    """How often the direction of ``u`` changes by more than ``dead_band`` (see the module doc)."""
    if dead_band < 0 or not math.isfinite(dead_band):
        raise ValueError(f"dead_band must be a finite number >= 0, got {dead_band!r}")
    x = np.asarray(u, dtype=float)
    x = x[np.isfinite(x)]  # a NaN sample says nothing about the direction: skip it
    if x.size < 2:
        return 0
    count = 0
    direction = 0  # +1 rising, -1 falling, 0 not yet moved past the dead band
    lo = hi = float(x[0])  # before the first move: the range seen so far
    ext = float(x[0])  # after it: the extreme of the current move
    for v in x[1:].tolist():
        if direction == 0:
            lo, hi = min(lo, v), max(hi, v)
            if v - lo > dead_band:
                direction, ext = 1, v
            elif hi - v > dead_band:
                direction, ext = -1, v
        elif direction > 0:
            if v > ext:
                ext = v
            elif ext - v > dead_band:
                count += 1
                direction, ext = -1, v
        else:
            if v < ext:
                ext = v
            elif v - ext > dead_band:
                count += 1
                direction, ext = 1, v
    return count


def operability(
    columns: Mapping[str, Sequence[float] | np.ndarray],
    channels: Iterable[str],
    h: float,
    *,
    dead_band: float = DEAD_BAND,
) -> dict:
    """The operability block of a run summary for ``channels`` (continuous inputs) of ``columns``.

    ``columns`` is anything indexable by channel name (a pandas DataFrame or a dict of arrays).
    Returns ``{"dose": {ch: float}, "reversals": {ch: int}, "dead_band": ..., "dose_unit": ...}``.
    """
    chans = list(channels)
    return {
        "dose": {c: input_dose(np.asarray(columns[c], dtype=float), h) for c in chans},
        "reversals": {c: reversals(np.asarray(columns[c], dtype=float), dead_band) for c in chans},
        "dead_band": dead_band,
        "dose_unit": "input unit * s^-3/4",
    }


def flat_operability(block: Mapping) -> dict[str, float]:
    """``{"dose_throttle": ..., "reversals_throttle": ...}``: the block as flat columns for a table."""
    out: dict[str, float] = {}
    for c, v in block.get("dose", {}).items():
        out[f"dose_{c}"] = v
    for c, v in block.get("reversals", {}).items():
        out[f"reversals_{c}"] = v
    return out
