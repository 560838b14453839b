"""The operator at run time: a compiled ruleset plus its state, stepped by the runner.

:class:`CompiledRuleset` (made by :func:`ruledsl.lang.compile.compile_ruleset`) holds the generated
phase functions and what the runner and the CLI need to know (phases, params, channels).  It makes

* :class:`Operator`, one operator on plain floats: ``step(t, signals) -> {channel: value}`` with
  gear as its choice name; phase, latches, held timers, integrals and ramps are carried in a flat
  list of floats (see :class:`ruledsl.lang.codegen.Slots`);
* :class:`BatchOperator`, ``n`` operators at once (each its own params and state) on numpy
  arrays, with the same results as ``n`` scalar operators.

One step follows ``docs/language.md``: ``dt = t - t_prev`` (0 on the first step), ``time_in_phase
= t - t_entry``; the current phase's transitions are checked in written order and the first that
fires enters its target; entering a phase resets every latch, timer, integral and ramp (a ramped
contribution restarts at its neutral value, a ramped base or override at the channel's previous
value) and the new phase is evaluated with ``time_in_phase = 0`` and ``dt = 0`` in the same step.
At most one transition is taken per step.  ``transitions`` counts the transitions taken since
``reset`` (the initial entry is not counted).  After ``reset`` the "previous value" of every
channel is its neutral value (levers at rest), so a ramped base starts from there.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from operator import index as operator_index

import numpy as np

from ...errors import ConfigError, ParamError, RunError, did_you_mean
from .. import ast
from ..check.values import findings, fold
from ..units import UnitError, parse_unit
from .timing import BatchHistory, signal_delay

__all__ = ["BatchOperator", "CompiledRuleset", "Operator"]


def _step_dt(t_prev: float | None, t: float) -> float:
    """The step since ``t_prev`` (0 on the first step); time may not run backwards."""
    if t_prev is None:
        return 0.0
    dt = t - t_prev
    if not dt >= 0.0:
        raise RunError(f"operator time went backwards: t = {t!r} after {t_prev!r}")
    return dt


@dataclass(frozen=True, eq=False)
class CompiledRuleset:
    """A ruleset compiled once; ``operator()`` and ``batch()`` make runnable operators from it."""

    checked: ast.CheckedRuleset
    python_source: str
    numpy_source: str
    scalar_factory: object  # make(P) -> the scalar phase functions with those param values
    numpy_phases: tuple
    slot_init: tuple
    slot_kind: tuple
    from_prev: tuple
    let_names: tuple
    code_signals: frozenset = frozenset()
    prev_channels: tuple = ()  # channels whose last value a ramp may start from
    phase_signals: tuple = ()  # per phase: the signals its numpy function reads
    phase_slots: tuple = ()  # per phase: the state slots (rows) its numpy function reads and writes
    only_rule: tuple | None = None
    overrides: Mapping[str, float] = field(default_factory=dict)  # param defaults set by load(params=)
    rebuild: Callable | None = None  # rebuild(checked, only_rule, overrides): the compiler, for unpickling
    trace_columns: tuple | None = None  # per phase, the trace's columns (a ruleset compiled with a trace)
    operator_type: type | None = None  # the scalar operator's class when not Operator (the traced one)

    def __reduce__(self):
        """Pickle as the checked ruleset; the receiving process compiles it again (generated
        functions do not pickle), so a compiled ruleset can be sent to sweep workers."""
        return (self.rebuild, (self.checked, self.only_rule, dict(self.overrides)))

    # ----------------------------------------------------------------- description
    @property
    def ast(self) -> ast.Ruleset:
        return self.checked.ast

    @property
    def name(self) -> str:
        return self.checked.ast.name

    @property
    def file(self) -> str:
        return self.checked.ast.file

    @property
    def spec(self):
        return self.checked.spec

    @cached_property
    def phases(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.checked.ast.phases)

    @cached_property
    def phase_index(self) -> dict[str, int]:
        """name -> index into ``phases`` (worked out once: a ruleset may have thousands of phases)."""
        return {name: k for k, name in enumerate(self.phases)}

    def phase_number(self, phase: str) -> int:
        """The index of ``phase``; a ConfigError with a did-you-mean for a name the ruleset lacks."""
        try:
            return self.phase_index[phase]
        except (KeyError, TypeError):
            hint = did_you_mean(str(phase), self.phases)
            raise ConfigError(f"ruleset {self.name!r} has no phase {phase!r}{hint}") from None

    @property
    def initial(self) -> str:
        return self.checked.initial

    @property
    def final_phases(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.checked.ast.phases if p.final)

    @property
    def let_units(self) -> dict[str, str | None]:
        """let -> the SI unit of its value as the checker inferred it (None: any unit)."""
        return dict(getattr(self.checked, "let_units", None) or {})

    @property
    def params(self) -> dict[str, tuple[float, str]]:
        """name -> (SI default, unit as written, "" for a bare number)."""
        return {p.name: (float(self.overrides.get(p.name, p.value.value)), p.value.unit or "")
                for p in self.checked.ast.params}

    @property
    def inputs(self) -> tuple:
        return tuple(self.checked.channels or self.checked.spec.inputs)

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.inputs)

    @property
    def warnings(self) -> tuple:
        return tuple(self.checked.warnings)

    @property
    def signals_read(self) -> frozenset:
        return frozenset(self.checked.signals_read or self.code_signals)

    @property
    def examples(self) -> tuple:
        return self.checked.ast.examples

    def with_params(self, params: Mapping[str, float] | None) -> CompiledRuleset:
        """The same compiled code with other param defaults (no recompilation)."""
        if not params:
            return self
        self.param_values(params)  # validates names and values, as the checker judged the defaults
        return replace(self, overrides={**self.overrides, **{k: float(v) for k, v in params.items()}})

    # ----------------------------------------------------------------- timing
    @cached_property
    def react_signals(self) -> tuple[str, ...]:
        """The sensed signals the rules read, which ``react after T`` delays (none without it)."""
        if self.checked.ast.react is None:
            return ()
        sensed = {s.name for s in self.spec.signals if s.sensed}
        return tuple(sorted(n for n in self.signals_read if n in sensed))

    @cached_property
    def has_delays(self) -> bool:
        """Whether any ``delayed(x, T)`` needs the batch's history."""
        return "delay" in self.slot_kind

    def reaction_time(self, P: list) -> float | np.ndarray | None:
        """The delay of ``react after`` for param values ``P`` (an array when a param is one per operator)."""
        react = self.checked.ast.react
        if react is None:
            return None
        names = [p.name for p in self.checked.ast.params]
        arrays = [i for i, v in enumerate(P) if isinstance(v, np.ndarray)]
        if not arrays:
            return fold(react.delay, dict(zip(names, map(float, P))), self.checked.const_lets)
        n = len(P[arrays[0]])
        return np.array([fold(react.delay, {k: float(v[j]) if isinstance(v, np.ndarray) else float(v)
                                            for k, v in zip(names, P)}, self.checked.const_lets) for j in range(n)])

    # ----------------------------------------------------------------- params
    def _check_names(self, params: Mapping[str, object]) -> None:
        known = [p.name for p in self.checked.ast.params]
        for name in params:
            if name not in known:
                hint = did_you_mean(str(name), known)
                have = ", ".join(known) or "none"
                raise ConfigError(f"ruleset {self.name!r} has no param {name!r}{hint}; params: {have}")

    def _refuse_values(self, values: dict[str, float], given: set[str]) -> None:
        """Judge the values by what the checker judged the file's defaults by (ruledsl.lang.check.values).

        A value the rules cannot take is a ParamError naming the given params, their values in
        the unit the file wrote, the checker's reason, and where the rules use them.
        """
        found = findings(self.checked.needs, values, self.checked.const_lets, rules_only=True)
        if not found:
            return
        f = found[0]
        names = [n for n in f.params if n in given] or list(f.params)
        units = {p.name: p.value.unit or "" for p in self.checked.ast.params}
        shown = ", ".join(f"{n!r} = {_in_unit(values[n], units.get(n, ''))}" for n in names)
        what = f"param{'s' if len(names) > 1 else ''} {shown}" if names else "the literals"
        raise ParamError(f"{what}: {f.message}", f.span, names=tuple(names), reason=f.message)

    def param_values(self, params: Mapping[str, float] | None = None) -> list[float]:
        """Param values in declaration order (defaults overridden by ``params``), checked."""
        params = dict(params or {})
        self._check_names(params)
        values = {name: d for name, (d, _) in self.params.items()}
        for name, v in params.items():
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise ConfigError(f"param {name!r} must be a number, got {v!r}") from None
            if not math.isfinite(f):
                raise ConfigError(f"param {name!r} must be finite, got {v!r}")
            values[name] = f
        given = set(self.overrides) | set(params)
        if given:  # the file's own defaults passed the checker
            self._refuse_values(values, given)
        return [values[p.name] for p in self.checked.ast.params]

    # ----------------------------------------------------------------- factories
    def operator(self, params: Mapping[str, float] | None = None) -> Operator:
        return (self.operator_type or Operator)(self, self.param_values(params))

    def batch(self, n: int, params: Mapping[str, float | np.ndarray] | None = None) -> BatchOperator:
        """``n`` operators; a param may be one number for all or an array of ``n`` values."""
        try:
            n = operator_index(n)
        except TypeError:
            raise ConfigError(f"a batch needs a whole number of operators, got {n!r}") from None
        if n < 1:
            raise ConfigError(f"a batch needs n >= 1 operators, got {n!r}")
        params = dict(params or {})
        self._check_names(params)
        scalars = {k: v for k, v in params.items() if np.ndim(v) == 0}
        base = self.param_values(scalars)
        names = [p.name for p in self.checked.ast.params]
        P: list = list(base)
        for k, v in params.items():
            if np.ndim(v) == 0:
                continue
            arr = np.asarray(v, dtype=float)
            if arr.shape != (n,):
                raise ConfigError(f"param {k!r}: expected {n} values, got shape {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ConfigError(f"param {k!r} must be finite")
            P[names.index(k)] = arr
        arrays = [i for i, p in enumerate(P) if isinstance(p, np.ndarray)]
        if arrays:  # the static checks for each operator's own combination
            combos = {tuple(float(P[i][j]) for i in arrays) for j in range(n)}
            given = set(self.overrides) | set(params)
            for combo in sorted(combos):
                values = dict(zip(names, base))
                values.update({names[i]: c for i, c in zip(arrays, combo)})
                self._refuse_values(values, given)
        return BatchOperator(self, n, P)


def _in_unit(value: float, unit: str) -> str:
    """An SI value as the file would write it: ``-5 s``, ``7 deg``, ``2.5/s``, ``0.3``."""
    if not unit:
        return f"{value:g}"
    try:
        scale = parse_unit(unit)[0]
    except UnitError:
        return f"{value:g}"
    return f"{value / scale:g}{'' if unit.startswith(('/', '%')) else ' '}{unit}"


def signal_error(exc: KeyError) -> RunError:
    return RunError(f"signal {exc.args[0]!r} is missing from the signals given to the operator")


class Operator:
    """One operator on plain floats; see the module docstring for the step semantics.  It is a
    :class:`~ruledsl.lang.runtime.driven.DrivenOperator`: what a runner reads of it."""

    def __init__(self, compiled: CompiledRuleset, P: list[float]):
        self.compiled = compiled
        self._P = P
        self._fns = compiled.scalar_factory(P)
        self._init = list(compiled.slot_init)
        self._nprev = len(compiled.inputs)
        self._from_prev = compiled.from_prev
        self._initial = compiled.phase_index[compiled.initial]
        self._final = frozenset(compiled.phase_index[p] for p in compiled.final_phases)
        self._react = signal_delay(compiled, P)
        self.reset()

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        del state["_fns"]  # generated functions do not pickle; the compiled ruleset rebuilds them
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._fns = self.compiled.scalar_factory(self._P)

    def retune(self, params: Mapping[str, float]) -> None:
        """Give params new SI values in the middle of a run, keeping the phase and all state.

        The phase functions are bound to the new values (no recompilation); latches, held timers,
        integrals and ramps go on from where they are.  Names and values are checked as
        :meth:`CompiledRuleset.operator` checks them; on an error nothing changes.
        """
        values = self.params
        values.update(params)
        P = self.compiled.param_values(values)
        self._fns = self.compiled.scalar_factory(P)
        self._P = P
        react = signal_delay(self.compiled, P)
        if react is not None and self._react is not None:
            react.times, react.samples = self._react.times, self._react.samples  # what was seen so far
        self._react = react

    def reset(self) -> None:
        """Back to the initial phase with fresh state (levers at neutral)."""
        self._st = list(self._init)
        self._ph = self._initial
        self._t_entry = 0.0
        self._t_prev: float | None = None
        self._transitions = 0
        self._last: tuple | None = None
        if self._react is not None:
            self._react.reset()

    def _enter(self, k: int, t: float) -> None:
        st, init = self._st, self._init
        for i in range(self._nprev, len(st)):
            st[i] = init[i]
        for s, c in self._from_prev:
            st[s] = st[c]
        self._ph = k
        self._t_entry = t
        self._transitions += 1

    def _times(self, t: float) -> float:
        if self._t_prev is None:
            self._t_entry = t
        dt = _step_dt(self._t_prev, t)
        self._t_prev = t
        return dt

    def step(self, t: float, signals: Mapping[str, float]) -> dict[str, float | str]:
        """Advance to time ``t`` with the sensed ``signals``; return every channel's value."""
        dt = self._times(t)
        if self._react is not None:
            signals = self._react(t, signals)
        try:
            r = self._fns[self._ph](signals, self._st, t, dt, t - self._t_entry, True)
            if r.__class__ is int:
                self._enter(r, t)
                r = self._fns[r](signals, self._st, t, 0.0, 0.0, False)
        except KeyError as exc:
            raise signal_error(exc) from None
        except TypeError as exc:
            raise RunError(f"operator step at t = {t!r} failed: {exc} (signal values must be numbers)") from None
        self._last = r
        return r[0]

    # ----------------------------------------------------------------- used by evaluate
    def start_in(self, phase: str) -> None:
        """Fresh state, as if the operator had just entered ``phase`` (not counted as a transition)."""
        self.reset()
        self._ph = self.compiled.phase_number(phase)

    def hold_step(self, t: float, signals: Mapping[str, float]) -> tuple[dict, str | None]:
        """A step that never leaves the phase; also returns the phase a transition would enter."""
        dt = self._times(t)
        if self._react is not None:
            signals = self._react(t, signals)
        fn = self._fns[self._ph]
        tip = t - self._t_entry
        try:
            probe = fn(signals, list(self._st), t, dt, tip, True)
            r = fn(signals, self._st, t, dt, tip, False)
        except KeyError as exc:
            raise signal_error(exc) from None
        self._last = r
        nxt = self.compiled.phases[probe] if probe.__class__ is int else None
        return r[0], nxt

    # ----------------------------------------------------------------- observation
    @property
    def phase(self) -> str:
        return self.compiled.phases[self._ph]

    @property
    def phase_index(self) -> int:
        return self._ph

    @property
    def time_in_phase(self) -> float:
        return 0.0 if self._t_prev is None else self._t_prev - self._t_entry

    @property
    def values(self) -> dict[str, float]:
        """The named values (lets) of the last step's phase."""
        if self._last is None:
            return {}
        return dict(zip(self.compiled.let_names[self._ph], self._last[1]))

    @property
    def value_names(self) -> tuple[str, ...]:
        """Every name ``values`` may hold over a run: the lets of every phase, in order."""
        return tuple(dict.fromkeys(n for group in self.compiled.let_names for n in group))

    @property
    def outputs(self) -> dict[str, float | str] | None:
        return None if self._last is None else dict(self._last[0])

    @property
    def final(self) -> bool:
        return self._ph in self._final

    @property
    def transitions(self) -> int:
        return self._transitions

    @property
    def params(self) -> dict[str, float]:
        return dict(zip((p.name for p in self.compiled.ast.params), self._P))


class BatchOperator:
    """``n`` operators stepped together on numpy arrays (same results as ``n`` Operators)."""

    def __init__(self, compiled: CompiledRuleset, n: int, P: list):
        self.compiled = compiled
        self.n = n
        self._P = P
        self._fns = compiled.numpy_phases
        self._init = np.asarray(compiled.slot_init, dtype=float)
        self._nprev = len(compiled.inputs)
        self._initial = compiled.phase_index[compiled.initial]
        self._discrete = [c.discrete for c in compiled.inputs]
        self._rows = [np.asarray(r, dtype=np.intp) for r in compiled.phase_slots]
        self._array_params = [i for i, p in enumerate(P) if isinstance(p, np.ndarray)]
        self._history = BatchHistory(n) if compiled.has_delays else None
        self._react = signal_delay(compiled, P)
        self.reset()

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        del state["_fns"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._fns = self.compiled.numpy_phases

    def reset(self) -> None:
        self._S = np.repeat(self._init[:, None], self.n, axis=1)
        self._phase = np.full(self.n, self._initial, dtype=np.int64)
        self._t_entry = np.zeros(self.n)
        self._t_prev: float | None = None
        self._transitions = np.zeros(self.n, dtype=np.int64)
        if self._history is not None:
            self._history.reset()
        if self._react is not None:
            self._react.reset()

    def start_in(self, phase: str | np.ndarray) -> None:
        """Fresh state with every operator in ``phase`` (a name, or an array of phase indices)."""
        self.reset()
        if isinstance(phase, str):
            self._phase[:] = self.compiled.phase_number(phase)
        else:
            idx = np.asarray(phase, dtype=np.int64)
            if idx.shape != (self.n,) or idx.min() < 0 or idx.max() >= len(self.compiled.phases):
                raise ConfigError(f"start_in needs {self.n} phase indices in 0..{len(self.compiled.phases) - 1}")
            self._phase[:] = idx

    def _gather(self, k: int, signals: Mapping, P: list, idx: np.ndarray):
        g = {}
        for name in self.compiled.phase_signals[k]:
            v = signals[name]
            g[name] = v[idx] if isinstance(v, np.ndarray) and v.ndim else v
        if not self._array_params:
            return g, P
        P = list(P)
        for i in self._array_params:
            P[i] = P[i][idx]
        return g, P

    def _run(self, k, signals, idx, t, dt, tip, trans, outs):
        """Run phase ``k`` for the operators ``idx`` (None: all); scatter outputs; return targets."""
        fn = self._fns[k]
        rows = self._rows[k]
        H = None if self._history is None else self._history.bind(idx, t)
        if idx is None:
            S = self._S[rows]
            tg, chans = fn(signals, self._P, S, t, dt, tip, trans, H)
            self._S[rows] = S
            for out, v in zip(outs, chans):
                out[:] = v
            return tg
        g, P = self._gather(k, signals, self._P, idx)
        where = np.ix_(rows, idx)
        S = self._S[where]
        tg, chans = fn(g, P, S, t, dt, tip if np.ndim(tip) == 0 else tip[idx], trans, H)
        self._S[where] = S
        for out, v in zip(outs, chans):
            out[idx] = v
        return tg

    def step(self, t: float, signals: Mapping[str, np.ndarray | float]) -> dict[str, np.ndarray]:
        """Advance every operator to ``t``; return each channel as an array (gear: choice index)."""
        n = self.n
        if self._t_prev is None:
            self._t_entry[:] = t
        dt = _step_dt(self._t_prev, t)
        self._t_prev = t
        if self._react is not None:
            signals = self._react(t, signals)
        outs = [np.empty(n, dtype=np.int64 if d else float) for d in self._discrete]
        moved_idx, moved_tg = [], []
        try:
            with np.errstate(all="ignore"):
                tip = t - self._t_entry
                for k in range(len(self._fns)):
                    mask = self._phase == k
                    cnt = int(np.count_nonzero(mask))
                    if cnt == 0:
                        continue
                    idx = None if cnt == n else np.flatnonzero(mask)
                    tg = self._run(k, signals, idx, t, dt, tip, True, outs)
                    if tg is None:
                        continue
                    tg = np.broadcast_to(tg, (cnt,))
                    fired = tg >= 0
                    if fired.any():
                        moved_idx.append((np.arange(n) if idx is None else idx)[fired])
                        moved_tg.append(tg[fired])
                if moved_idx:
                    idx = np.concatenate(moved_idx)
                    tg = np.concatenate(moved_tg).astype(np.int64)
                    self._enter(idx, tg, t)
                    for k in np.unique(tg):
                        sub = idx[tg == k]
                        self._run(int(k), signals, None if len(sub) == n else sub, t, 0.0, 0.0, False, outs)
        except KeyError as exc:
            raise signal_error(exc) from None
        for ci in self.compiled.prev_channels:
            self._S[ci] = outs[ci]
        return dict(zip(self.compiled.channels, outs))

    def _enter(self, idx: np.ndarray, tg: np.ndarray, t: float) -> None:
        S = self._S
        S[self._nprev:, idx] = self._init[self._nprev:, None]
        for s, c in self.compiled.from_prev:
            S[s, idx] = S[c, idx]
        self._phase[idx] = tg
        self._t_entry[idx] = t
        self._transitions[idx] += 1

    # ----------------------------------------------------------------- observation
    @property
    def phase(self) -> np.ndarray:
        """Each operator's phase index (into ``compiled.phases``)."""
        return self._phase.copy()

    def phase_names(self) -> list[str]:
        return [self.compiled.phases[i] for i in self._phase]

    @property
    def transitions(self) -> np.ndarray:
        return self._transitions.copy()

    @property
    def time_in_phase(self) -> np.ndarray:
        if self._t_prev is None:
            return np.zeros(self.n)
        return self._t_prev - self._t_entry

    def choice_names(self, channel: str, indices: np.ndarray) -> list[str]:
        """Map an array of choice indices of a discrete channel (gear) to their names."""
        inp = self.compiled.inputs[self.compiled.channels.index(channel)]
        return [inp.choices[int(i)] for i in indices]
