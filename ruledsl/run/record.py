"""The run recorder and the atomic file writers.

:class:`Recorder` keeps one row per operator step in flat ``array('d')`` buffers (8 bytes a value,
cheap to extend, no pandas on the per-step path: an hour at 50 Hz with 50 channels is ~70 MB) and
turns them into a pandas DataFrame at the end: ``t``, ``phase``, ``cycle``, every input, every
signal and telemetry channel in spec order, then ``op.<let>`` for the operator's named values.
A let belongs to a phase, so a let column holds NaN in the rows of phases that do not have it; let
columns come in the order given, then as first seen.  Numbers are float64 (bools 0.0 / 1.0);
``phase`` and discrete inputs (``gear``) are strings.

:func:`write_parquet` replaces its target atomically (:func:`ruledsl.files.atomic_write`), so a
reader (or a crash, or Ctrl-C) never sees half a file; ``atomic_write``, ``jsonable`` and
``write_json`` are re-exported from :mod:`ruledsl.files`.
"""

from __future__ import annotations

import math
import os
import struct
from array import array
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..files import atomic_write, jsonable, write_json

__all__ = ["Recorder", "atomic_write", "jsonable", "write_json", "write_parquet"]


class Recorder:
    """Rows of a run: operator inputs, plant observation, phase and cycle per operator step."""

    def __init__(self, inputs: Sequence[Any], signals: Sequence[Any], lets: Sequence[str] = ()):
        self.discrete = [i.name for i in inputs if getattr(i, "choices", None) is not None]
        self.continuous = [i.name for i in inputs if getattr(i, "choices", None) is None]
        self.input_order = [i.name for i in inputs]
        self.signal_names = [s.name for s in signals]
        self.t = array("d")
        self.phase: list[str] = []
        self.cycle = array("q")
        self._num = array("d")  # continuous inputs + signals, row after row
        self._disc: list[tuple[str, ...]] = []
        self._let_names: list[str] = list(dict.fromkeys(lets))
        self._let_set = set(self._let_names)
        self._lets = array("d")  # len(_let_names) values per row
        self._nan_lets = [math.nan] * len(self._let_names)
        self._pick_inputs = _picker(self.continuous)
        self._pick_signals = _picker(self.signal_names)
        self._pick_disc = _picker(self.discrete)
        self._let_pickers: dict[tuple[str, ...], Callable[[tuple], tuple]] = {}
        # a row's numbers packed at once (array.extend converts a tuple item by item, ~5x slower)
        self._pack_num = struct.Struct(f"{self.width}d").pack
        self._pack_lets = struct.Struct(f"{len(self._let_names)}d").pack

    @property
    def lets(self) -> list[str]:
        return list(self._let_names)

    @property
    def width(self) -> int:
        return len(self.continuous) + len(self.signal_names)

    def __len__(self) -> int:
        return len(self.t)

    def add(
        self,
        t: float,
        phase: str,
        cycle: int,
        inputs: Mapping[str, Any],
        observation: Mapping[str, float],
        values: Mapping[str, Any] | None = None,
    ) -> None:
        """Append one row; a missing signal or let becomes NaN.  Values must be numbers (or bools)."""
        nan = math.nan
        picked = self._pick_inputs(inputs)
        try:
            row = (*picked, *self._pick_signals(observation))  # every signal there: the fast path
        except KeyError:
            get = observation.get
            row = (*picked, *[get(n, nan) for n in self.signal_names])
        try:
            self._num.frombytes(self._pack_num(*row))
        except struct.error:  # not all floats (or ints, or bools): array says which it cannot take
            self._num.extend(row)
        if values:
            names = tuple(values)
            pick = self._let_pickers.get(names)
            if pick is None:
                if not values.keys() <= self._let_set:  # a let seen for the first time: a new column
                    self._widen([n for n in values if n not in self._let_set])
                pick = self._let_picker(names)
            lets = pick((*values.values(), nan))  # each let's value, NaN for those the phase lacks
            try:
                self._lets.frombytes(self._pack_lets(*lets))
            except struct.error:
                self._lets.extend(lets)
        elif self._nan_lets:
            self._lets.extend(self._nan_lets)
        self.t.append(t)
        self.phase.append(phase)
        self.cycle.append(cycle)
        if self.discrete:
            self._disc.append(tuple(map(str, self._pick_disc(inputs))))

    def _let_picker(self, names: tuple[str, ...]) -> Callable[[tuple], tuple]:
        """``(*values, nan) -> every let's value in column order`` for a step whose lets are ``names``
        in this order (one per phase: the operator names a phase's lets in the same order each step)."""
        where = {n: i for i, n in enumerate(names)}
        pick = _picker([where.get(n, len(names)) for n in self._let_names])
        self._let_pickers[names] = pick
        return pick

    def _widen(self, new: list[str]) -> None:
        """Add let columns (NaN in the rows so far); rare, so rebuilding the buffer is fine."""
        import numpy as np

        old = len(self._let_names)
        rows = len(self.t)
        grid = np.full((rows, old + len(new)), np.nan)
        if old and rows:
            grid[:, :old] = np.frombuffer(self._lets, dtype=float).reshape(rows, old)
        self._lets = array("d", grid.ravel().tolist())
        self._let_names.extend(new)
        self._let_set.update(new)
        self._nan_lets = [math.nan] * len(self._let_names)
        self._pack_lets = struct.Struct(f"{len(self._let_names)}d").pack
        self._let_pickers.clear()

    def _complete_rows(self) -> int:
        """Rows present in every buffer: a Ctrl-C in the middle of :meth:`add` leaves a partial row."""
        n = min(len(self.t), len(self.phase), len(self.cycle), len(self._num) // max(1, self.width))
        if self._let_names:
            n = min(n, len(self._lets) // len(self._let_names))
        if self.discrete:
            n = min(n, len(self._disc))
        return n

    def columns(self) -> list[str]:
        return ["t", "phase", "cycle", *self.input_order, *self.signal_names, *map(_let_column, self.lets)]

    def column(self, name: str) -> list[float]:
        """One continuous input, signal or let (``op.NAME``) as a list, without building a frame."""
        if name.startswith("op.") and name[3:] in self._let_set or name.startswith("trace.") and name in self._let_set:
            w = len(self._let_names)
            key = name if name.startswith("trace.") else name[3:]
            return list(self._lets[self._let_names.index(key) :: w])
        w = self.width
        return list(self._num[[*self.continuous, *self.signal_names].index(name) :: w])

    def frame(self):
        """The rows as a pandas DataFrame in :meth:`columns` order (the arrays are copies)."""
        import numpy as np
        import pandas as pd

        n = self._complete_rows()
        n_cont = len(self.continuous)
        n_lets = len(self._let_names)
        num = np.array(self._num[: n * self.width], dtype=float).reshape(n, self.width)
        data: dict[str, Any] = {
            "t": np.array(self.t[:n], dtype=float),
            "phase": pd.Series(self.phase[:n], dtype=object),
            "cycle": np.array(self.cycle[:n], dtype=np.int64),
        }
        cont_index = {name: j for j, name in enumerate(self.continuous)}
        disc_index = {name: j for j, name in enumerate(self.discrete)}
        for name in self.input_order:
            if name in cont_index:
                data[name] = num[:, cont_index[name]]
            else:
                j = disc_index[name]
                data[name] = pd.Series([r[j] for r in self._disc[:n]], dtype=object)
        for j, name in enumerate(self.signal_names):
            data[name] = num[:, n_cont + j]
        lets = np.array(self._lets[: n * n_lets], dtype=float).reshape(n, n_lets)
        for j, name in enumerate(self._let_names):
            data[_let_column(name)] = lets[:, j]
        return pd.DataFrame(data, columns=self.columns())


def _let_column(name: str) -> str:
    """``op.<let>``; the parts of a traced run (``trace.<rule>.<channel>``, ...) keep their names
    (a let's name has no dot, so the two never meet)."""
    return name if name.startswith("trace.") else f"op.{name}"


def _picker(names: Sequence[Any]) -> Callable[[Any], tuple]:
    """``mapping -> tuple of mapping[name] for names`` (itemgetter, always a tuple); names may be
    indices into a sequence too."""
    from operator import itemgetter

    if not names:
        return lambda mapping: ()
    if len(names) == 1:
        one = itemgetter(names[0])
        return lambda mapping: (one(mapping),)
    return itemgetter(*names)


def _num(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def write_parquet(path: str | os.PathLike[str], df: Any, units: Mapping[str, str] | None = None) -> Path:
    """Write a DataFrame as parquet (pyarrow), atomically.

    ``units`` maps column names to unit texts; each such column's field in the Parquet schema gets
    the metadata ``{"unit": ...}`` (read it with ``pyarrow.parquet.read_schema(path).field(name)
    .metadata``).  Columns not in ``units`` get none.
    """
    if not units:
        return atomic_write(path, lambda tmp: df.to_parquet(tmp, index=False, engine="pyarrow"))
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    fields = []
    for f in table.schema:
        unit = units.get(f.name)
        fields.append(f.with_metadata({**(f.metadata or {}), b"unit": str(unit).encode()}) if unit else f)
    table = table.cast(pa.schema(fields, metadata=table.schema.metadata))
    return atomic_write(path, lambda tmp: pq.write_table(table, tmp))
