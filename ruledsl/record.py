"""The run recorder and the atomic file writers.

:class:`Recorder` keeps one row per operator step in plain Python lists (cheap to append, no pandas
on the per-step path) and turns them into a pandas DataFrame at the end: ``t``, ``phase``,
``cycle``, every input, every signal and telemetry channel in spec order, then ``op.<let>`` for
the operator's named values.  A let belongs to a phase, so a let column holds NaN in the rows of
phases that do not have it; let columns appear in the order they are first seen (or as given).  Numbers are float64 (bools as 0.0 / 1.0); ``phase`` and discrete
inputs (``gear``) are strings.

Writers replace their target atomically: they write a temporary file in the same directory and
``os.replace`` it over the target, so a reader (or a crash, or Ctrl-C) never sees half a file.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = ["Recorder", "atomic_write", "jsonable", "write_json", "write_parquet"]


class Recorder:
    """Rows of a run: operator inputs, plant observation, phase and cycle per operator step."""

    def __init__(self, inputs: Sequence[Any], signals: Sequence[Any], lets: Sequence[str] = ()):
        self.discrete = [i.name for i in inputs if getattr(i, "choices", None) is not None]
        self.continuous = [i.name for i in inputs if getattr(i, "choices", None) is None]
        self.input_order = [i.name for i in inputs]
        self.signal_names = [s.name for s in signals]
        self.t: list[float] = []
        self.phase: list[str] = []
        self.cycle: list[int] = []
        self._num: list[list[float]] = []  # continuous inputs + signals, per row
        self._disc: list[list[str]] = []
        self._let_names: list[str] = list(dict.fromkeys(lets))
        self._let_set = set(self._let_names)
        self._let_rows: list[list[float]] = []  # may be shorter than _let_names: padded with NaN

    @property
    def lets(self) -> list[str]:
        return list(self._let_names)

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
        """Append one row; a missing signal or let becomes NaN.

        Kept lean (it runs once per operator step): values are stored as given and converted to
        float64 once, in :meth:`frame`.
        """
        nan = math.nan
        row = [inputs[n] for n in self.continuous]
        get = observation.get
        row.extend([get(n, nan) for n in self.signal_names])
        if values:
            if not values.keys() <= self._let_set:  # a let seen for the first time: a new column
                for name in values:
                    if name not in self._let_set:
                        self._let_set.add(name)
                        self._let_names.append(name)
            vget = values.get
            self._let_rows.append([vget(n, nan) for n in self._let_names])
        else:
            self._let_rows.append([])
        self.t.append(t)
        self.phase.append(phase)
        self.cycle.append(cycle)
        self._num.append(row)
        if self.discrete:
            self._disc.append([str(inputs[n]) for n in self.discrete])

    def columns(self) -> list[str]:
        return ["t", "phase", "cycle", *self.input_order, *self.signal_names, *(f"op.{n}" for n in self.lets)]

    def column(self, name: str) -> list[float]:
        """One continuous input, signal or let (``op.NAME``) as a list, without building a frame."""
        if name.startswith("op.") and name[3:] in self._let_set:
            j = self._let_names.index(name[3:])
            return [_num(r[j]) if j < len(r) else math.nan for r in self._let_rows]
        j = [*self.continuous, *self.signal_names].index(name)
        return [_num(row[j]) for row in self._num]

    def frame(self):
        """The rows as a pandas DataFrame in :meth:`columns` order."""
        import numpy as np
        import pandas as pd

        n_cont = len(self.continuous)
        n_sig = len(self.signal_names)
        width = n_cont + n_sig
        num = _floats(self._num).reshape(len(self.t), width)
        data: dict[str, Any] = {
            "t": np.array(self.t, dtype=float),
            "phase": pd.Series(self.phase, dtype=object),
            "cycle": np.array(self.cycle, dtype=np.int64),
        }
        cont_index = {n: j for j, n in enumerate(self.continuous)}
        disc_index = {n: j for j, n in enumerate(self.discrete)}
        for name in self.input_order:
            if name in cont_index:
                data[name] = num[:, cont_index[name]]
            else:
                j = disc_index[name]
                data[name] = pd.Series([r[j] for r in self._disc], dtype=object)
        for j, name in enumerate(self.signal_names):
            data[name] = num[:, n_cont + j]
        n_lets = len(self._let_names)
        padded = [r if len(r) == n_lets else r + [math.nan] * (n_lets - len(r)) for r in self._let_rows]
        lets = _floats(padded).reshape(len(self.t), n_lets)
        for j, name in enumerate(self._let_names):
            data[f"op.{name}"] = lets[:, j]
        return pd.DataFrame(data, columns=self.columns())


def _floats(rows: list[list[Any]]):
    """Rows of numbers (floats, ints, bools) as a float64 array; anything else becomes NaN."""
    import numpy as np

    try:
        return np.array(rows, dtype=float)
    except (TypeError, ValueError):
        return np.array([[_num(v) for v in r] for r in rows], dtype=float)


def _num(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


# ---------------------------------------------------------------------------------------------
# Atomic writers


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` on a temporary path next to ``path``, then ``os.replace`` it into place.

    On any error (or KeyboardInterrupt) the temporary file is removed and ``path`` is untouched.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def jsonable(x: Any) -> Any:
    """``x`` with numpy scalars made Python numbers, tuples lists, and NaN / inf made None."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, int):
        return x
    if hasattr(x, "item") and callable(x.item):  # numpy scalar
        return jsonable(x.item())
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    return str(x)


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` (via :func:`jsonable`) as indented, key-ordered-as-given JSON, atomically."""
    text = json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n"
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_parquet(path: str | os.PathLike[str], df: Any) -> Path:
    """Write a DataFrame as parquet (pyarrow), atomically."""
    return atomic_write(path, lambda tmp: df.to_parquet(tmp, index=False, engine="pyarrow"))
