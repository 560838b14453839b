"""What a runner may read from an operator: :class:`DrivenOperator`.

The runner (:mod:`ruledsl.run.loop`) steps an operator and reads back exactly these, and nothing
else: its ``phase``, whether that phase is ``final``, how many ``transitions`` it has taken
since ``reset`` (a transition of a phase to itself counts: the runner sees the phase re-entered),
the named ``values`` of the last step and ``value_names``, every name those values may have over
a run, in the order of the time series' columns.  Both operators of a compiled ruleset
(:class:`~ruledsl.lang.runtime.operator.Operator` and the traced one) provide them; so must any
other object handed to the runner as an operator (the scripted operators of the tests).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol, runtime_checkable

__all__ = ["DrivenOperator"]


@runtime_checkable
class DrivenOperator(Protocol):
    """An operator as a runner drives it (see the module docstring)."""

    @property
    def phase(self) -> str: ...

    @property
    def final(self) -> bool: ...

    @property
    def transitions(self) -> int: ...

    @property
    def values(self) -> Mapping[str, float]: ...

    @property
    def value_names(self) -> tuple[str, ...]: ...

    def reset(self) -> None: ...

    def step(self, t: float, signals: Mapping[str, float]) -> Mapping[str, float | str]: ...
