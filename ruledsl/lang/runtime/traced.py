"""The operator of a ruleset compiled with a trace (``ruledsl run --trace``): the same steps, and
each step's values also hold every part of every channel; :mod:`ruledsl.run.explain` reads them
back."""

from __future__ import annotations

from collections.abc import Mapping

from ...errors import RunError
from .operator import Operator, signal_error

__all__ = ["TracedOperator"]


class TracedOperator(Operator):
    """An operator of a ruleset compiled with a trace (:func:`ruledsl.compile.compile_traced`):
    the same steps, and ``values`` also holds every part of every channel of the last step
    (``trace.<rule>.<channel>``, ...) and ``trace.transition``, the line of the transition taken
    (0: none)."""

    def reset(self) -> None:
        super().reset()
        self._T = [0]

    def step(self, t: float, signals: Mapping[str, float]) -> dict[str, float | str]:
        dt = self._times(t)
        if self._react is not None:
            signals = self._react(t, signals)
        T = self._T = [0]
        try:
            r = self._fns[self._ph](signals, self._st, t, dt, t - self._t_entry, True, T)
            if r.__class__ is int:
                self._enter(r, t)
                r = self._fns[r](signals, self._st, t, 0.0, 0.0, False, T)
        except KeyError as exc:
            raise signal_error(exc) from None
        except TypeError as exc:
            raise RunError(f"operator step at t = {t!r} failed: {exc} (signal values must be numbers)") from None
        self._last = r
        return r[0]

    def hold_step(self, t: float, signals: Mapping[str, float]) -> tuple[dict, str | None]:
        raise RunError("a traced operator runs whole runs (ruledsl run --trace), not examples")

    @property
    def values(self) -> dict[str, float]:
        if self._last is None:
            return {}
        out = dict(zip(self.compiled.let_names[self._ph], self._last[1]))
        out.update(zip(self.compiled.trace_columns[self._ph], self._last[2]))
        out["trace.transition"] = float(self._T[0])
        return out

    @property
    def value_names(self) -> tuple[str, ...]:
        """The lets, every part of every channel (``trace.*``) and ``trace.transition``."""
        names = dict.fromkeys(n for group in self.compiled.let_names for n in group)
        names.update(dict.fromkeys(n for group in self.compiled.trace_columns for n in group))
        names["trace.transition"] = None
        return tuple(names)
