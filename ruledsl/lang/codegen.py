"""Expressions of the rule language -> Python source text, in a scalar and a numpy dialect.

This is the only place that turns rule-file content into code, so it carries the injection
guarantee of the design: the text it produces is built from

* fixed operator tokens and helper names chosen here,
* mangled identifiers (``s_`` signal, ``p_`` param, ``v_`` let) of names that match
  ``[A-Za-z_][A-Za-z0-9_]*`` (re-checked here even though the checker already did), and
* numbers written with ``repr(float(x))`` and slot indices written with ``repr(int(i))``.

No string from the rule file is ever copied into the code, not even into a comment.

Stateful nodes (``latch``, ``held``, ``integral``) and STEP blends are *hoisted*: each becomes a
few statements before the expression that uses it and is evaluated unconditionally, so ``and`` /
``or`` short-circuits in the scalar dialect can never skip a timer update, and the scalar and
numpy dialects perform the same float operations in the same order (bit-identical results).
"""

from __future__ import annotations

import math
import re

from ..errors import CheckError, Span
from . import ast

__all__ = ["IDENT", "TIME_EPS", "Emitter", "Slots", "ident", "is_static", "num"]

IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
# Tolerance of time comparisons (``after T``, ``held(c, T)``): t is k*h in floats, so elapsed times
# may miss T by an ulp; 1 ns is far below any operator rate.
TIME_EPS = 1e-9
_NUMBER = re.compile(r"-?[0-9][0-9.e+-]*\Z")  # what num() writes for a finite float
PREFIX = {"signal": "s_", "param": "p_", "value": "v_"}


def ident(name: object, span: Span | None = None) -> str:
    """``name`` if it is a plain identifier; else a CheckError (it would not be safe in code)."""
    if not isinstance(name, str) or not IDENT.match(name):
        raise CheckError(f"name {name!r} is not an identifier; it cannot be compiled", span)
    return name


def num(x: float) -> str:
    """A float literal that reads back as exactly ``x`` (``repr`` of a float never injects text)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise CheckError(f"a number was expected, got {type(x).__name__}")
    x = float(x)
    if not math.isfinite(x):
        return f"float({str(x)!r})"  # 'nan', 'inf', '-inf': fixed words, not user text
    return repr(x)


class Slots:
    """The operator's state vector: one float slot per latch, held timer, integral and ramp.

    The first ``len(channels)`` slots hold each channel's value of the previous step (gear as its
    choice index); ramps of bases and overrides start from them.  ``init[i]`` is the value a slot
    takes on phase entry; ``from_prev`` lists ``(slot, channel slot)`` pairs whose entry value is
    the channel's previous value instead.
    """

    def __init__(self, neutral: list[float]):
        self.init: list[float] = list(neutral)
        self.kind: list[str] = ["prev"] * len(neutral)
        self.from_prev: list[tuple[int, int]] = []
        self._by_node: dict[tuple[int, str], int] = {}

    def get(self, node: object, kind: str, init: float, prev_of: int | None = None) -> int:
        key = (id(node), kind)
        if key not in self._by_node:
            self._by_node[key] = len(self.init)
            self.init.append(float(init))
            self.kind.append(kind)
            if prev_of is not None:
                self.from_prev.append((len(self.init) - 1, prev_of))
        return self._by_node[key]

    def __len__(self) -> int:
        return len(self.init)


def is_static(e: ast.Expr, kinds: dict[str, str]) -> bool:
    """True if ``e`` depends only on numbers and params (known before the run starts)."""
    if isinstance(e, ast.Num):
        return True
    if isinstance(e, ast.Name):
        return kinds.get(e.name) == "param"
    if isinstance(e, ast.Unary):
        return e.op == "-" and is_static(e.operand, kinds)
    if isinstance(e, ast.Binary):
        return e.op in ast.ARITH_OPS and is_static(e.left, kinds) and is_static(e.right, kinds)
    if isinstance(e, ast.Call):
        return e.func in ast.PURE_CALLS and all(is_static(a, kinds) for a in e.args)
    return False


class Emitter(ast.ExprVisitor):
    """Compiles expressions of one generated function into source text (an algebra of
    :class:`~ruledsl.lang.ast.ExprVisitor`).

    ``lines`` receives hoisted statements (at the function's top indentation); ``expr`` returns
    the text of an expression.  ``used`` collects the ``(kind, name)`` of every signal, param and
    let read, so the function can read each signal once at its start.
    """

    def __init__(self, kinds: dict[str, str], slots: Slots, numpy: bool):
        self.kinds = kinds
        self.slots = slots
        self.np = numpy
        self.lines: list[str] = []
        self.used: set[tuple[str, str]] = set()
        self._n = 0
        self.st = "S" if numpy else "st"
        self.local_slots: dict[int, int] = {}  # numpy: global slot -> row of the S passed in
        self.watched: list[tuple[str, Span, str]] = []  # (kind, where, variable) of each latch and held

    # ----------------------------------------------------------------- helpers
    def tmp(self, stem: str = "t") -> str:
        self._n += 1
        return f"_{stem}{self._n}"

    def emit(self, line: str) -> None:
        self.lines.append(line)

    def keep(self, var: str, text: str) -> str:
        """``text`` itself if it is a plain name or number (read it again for free), else ``var``
        assigned from it once."""
        if IDENT.match(text) or _NUMBER.match(text):
            return text
        self.emit(f"{var} = {text}")
        return var

    def slot(self, i: int) -> str:
        """The text of state slot ``i``.

        The numpy dialect numbers the slots a function uses locally (0, 1, ... in order of first
        use; see ``local_slots``): the batch hands each phase only the rows it touches, which
        makes gathering a subset of operators cheap.
        """
        if self.np:
            i = self.local_slots.setdefault(int(i), len(self.local_slots))
        return f"{self.st}[{int(i)!r}]"

    def name(self, n: str, span: Span | None = None) -> str:
        ident(n, span)
        if n == "time_in_phase":
            return "tip"
        kind = self.kinds.get(n)
        if kind not in PREFIX:
            raise CheckError(f"unknown name {n!r}", span)
        self.used.add((kind, n))
        return PREFIX[kind] + n

    def where(self, cond: str, a: str, b: str) -> str:
        return f"_where({cond}, {a}, {b})"

    # ----------------------------------------------------------------- expressions
    def expr(self, e: ast.Expr) -> str:
        return self.visit(e)

    def visit_Num(self, e: ast.Num) -> str:
        return num(e.value)

    def visit_Bool(self, e: ast.Bool) -> str:
        return "True" if e.value else "False"

    def visit_Name(self, e: ast.Name) -> str:
        return self.name(e.name, e.span)

    def visit_GearLit(self, e: ast.GearLit) -> str:
        raise CheckError("a gear name is only a value of the gear channel", e.span)

    def visit_Unary(self, e: ast.Unary) -> str:
        a = self.expr(e.operand)
        if e.op == "-":
            return f"(-{a})"
        if e.op == "not":
            return f"_lnot({a})" if self.np else f"(not {a})"
        raise CheckError(f"unknown operator {e.op!r}", e.span)

    def other(self, e) -> str:
        raise CheckError(f"cannot compile {type(e).__name__}", getattr(e, "span", None))

    def visit_Binary(self, e: ast.Binary) -> str:
        a = self.expr(e.left)
        b = self.expr(e.right)
        op = e.op
        if op in ("+", "-", "*") or op in ast.COMPARE_OPS:
            return f"({a} {op} {b})"
        if op == "/":
            if self.np or (isinstance(e.right, ast.Num) and e.right.value != 0.0):
                return f"({a} / {b})"
            return f"_div({a}, {b})"
        if op in ("and", "or"):
            if self.np:
                return f"_l{op}({a}, {b})"
            return f"({a} {op} {b})"
        raise CheckError(f"unknown operator {op!r}", e.span)

    def visit_Call(self, e: ast.Call) -> str:
        f = e.func
        if f == "integral":
            return self.integral(e)
        if f == "held":
            return self.held(e)
        if f == "rate":
            return self.rate(e)
        if f == "lag":
            return self.lag(e)
        if f == "delayed":
            return self.delayed(e)
        args = [self.expr(a) for a in e.args]
        if f == "abs":
            return f"_abs({args[0]})" if self.np else f"abs({args[0]})"
        if f in ("min", "max"):
            if not self.np:
                return f"{f}({', '.join(args)})"
            out = args[0]
            for a in args[1:]:
                out = f"_{f}({out}, {a})"
            return out
        if f == "clamp":
            if self.np:
                return f"_min(_max({args[0]}, {args[1]}), {args[2]})"
            return f"min(max({args[0]}, {args[1]}), {args[2]})"
        raise CheckError(f"unknown function {f!r}", e.span)

    # ----------------------------------------------------------------- hoisted nodes
    def visit_Step(self, e: ast.Step) -> str:
        """Inline STEP/STEP5 with exactly the float operations of :mod:`ruledsl.lang.blends`."""
        x, x0, h0, x1, h1 = (self.expr(a) for a in (e.x, e.x0, e.h0, e.x1, e.h1))
        tx, ta, tw, td, tv = (self.tmp(s) for s in ("x", "a", "w", "d", "b"))
        tx = self.keep(tx, x)
        ta = self.keep(ta, x0)
        self.emit(f"{tw} = {x1} - {ta}")
        static = is_static(e.x0, self.kinds) and is_static(e.x1, self.kinds)
        if e.kind == "step5":
            poly = f"({td} * {td} * {td} * (10.0 - 15.0 * {td} + 6.0 * {td} * {td}))"
        else:
            poly = f"({td} * {td} * (3.0 - 2.0 * {td}))"
        if self.np:
            if static:  # x0 != x1 was checked when the operator was built
                self.emit(f"{td} = ({tx} - {ta}) / {tw}")
            else:
                self.emit(
                    f"{td} = _where({tw} != 0.0, ({tx} - {ta}) / _where({tw} != 0.0, {tw}, 1.0), "
                    f"_where({tx} >= {ta}, 1.0, 0.0))"
                )
            # d below 0 is raised to 0, where the polynomial is exactly 0 and the sum exactly h0:
            # one operation fewer than a second where, same values as the scalar branches
            self.emit(f"{td} = _max({td}, 0.0)")
            self.emit(f"{tv} = _where({td} >= 1.0, {h1}, {h0} + ({h1} - {h0}) * {poly})")
        else:
            if static:
                self.emit(f"{td} = ({tx} - {ta}) / {tw}")
            else:
                self.emit(f"{td} = ({tx} - {ta}) / {tw} if {tw} != 0.0 else (1.0 if {tx} >= {ta} else 0.0)")
            self.emit(f"if {td} <= 0.0: {tv} = {h0}")
            self.emit(f"elif {td} >= 1.0: {tv} = {h1}")
            self.emit(f"else: {tv} = {h0} + ({h1} - {h0}) * {poly}")
        return tv

    def visit_Latch(self, e: ast.Latch) -> str:
        s = self.expr(e.set)
        r = self.expr(e.reset)
        i = self.slots.get(e, "latch", 0.0)
        v = self.tmp("l")
        if self.np:
            self.emit(f"{v} = _land(_lor({self.slot(i)} != 0.0, {s}), _lnot({r}))")
        else:
            self.emit(f"{v} = bool({self.slot(i)} or {s}) and not {r}")
        self.emit(f"{self.slot(i)} = {v}")
        self.watched.append(("latch", e.span, v))
        return v

    def integral(self, e: ast.Call) -> str:
        x = self.expr(e.args[0])
        i = self.slots.get(e, "integral", 0.0)
        v = self.tmp("i")
        self.emit(f"{v} = {self.slot(i)} + {x} * dt")
        self.emit(f"{self.slot(i)} = {v}")
        return v

    def held(self, e: ast.Call) -> str:
        c = self.expr(e.args[0])
        dur = e.args[1]
        lim = num(float(dur.value) - TIME_EPS) if isinstance(dur, ast.Num) else f"({self.expr(dur)} - {num(TIME_EPS)})"
        i = self.slots.get(e, "held", float("inf"))
        tc, ts, v = self.tmp("c"), self.tmp("s"), self.tmp("h")
        tc = self.keep(tc, c)
        if self.np:
            self.emit(f"{ts} = _where({tc}, _min({self.slot(i)}, t), _INF)")
            self.emit(f"{v} = _land({tc}, (t - {ts}) >= {lim})")
        else:
            self.emit(f"{ts} = ({self.slot(i)} if {self.slot(i)} <= t else t) if {tc} else _INF")
            self.emit(f"{v} = bool({tc}) and (t - {ts}) >= {lim}")
        self.emit(f"{self.slot(i)} = {ts}")
        self.watched.append(("held", e.span, v))
        return v

    def rate(self, e: ast.Call) -> str:
        """``rate(x)``: the backward difference ``(x - x_prev) / dt``; 0 on a step with ``dt = 0``
        and on the step that enters the phase (no earlier value: the slot holds NaN)."""
        x = self.expr(e.args[0])
        i = self.slots.get(e, "rate", math.nan)
        tx, tp, v = self.tmp("x"), self.tmp("p"), self.tmp("d")
        tx = self.keep(tx, x)
        self.emit(f"{tp} = {self.slot(i)}")
        if self.np:
            self.emit(f"{v} = _where({tp} == {tp}, ({tx} - {tp}) / dt, 0.0) if dt > 0.0 else _where({tp} == {tp}, 0.0, 0.0)")
        else:
            self.emit(f"{v} = ({tx} - {tp}) / dt if dt > 0.0 and {tp} == {tp} else 0.0")
        self.emit(f"{self.slot(i)} = {tx}")
        return v

    def lag(self, e: ast.Call) -> str:
        """``lag(x, tau)``: first-order lag, exact for x held over each step (zero-order hold):
        ``y += (x - y) * (1 - exp(-dt / tau))``; y starts at x on phase entry; tau = 0 passes x."""
        x = self.expr(e.args[0])
        tau = self.expr(e.args[1])
        i = self.slots.get(e, "lag", math.nan)
        tx, tt, v = self.tmp("x"), self.tmp("k"), self.tmp("y")
        tx = self.keep(tx, x)
        tt = self.keep(tt, tau)
        self.emit(f"{v} = {self.slot(i)}")
        if self.np:
            self.emit(f"{v} = _where({v} != {v}, {tx}, {v} + ({tx} - {v}) * _lagc(dt, {tt}))")
        else:
            self.emit(f"{v} = {tx} if {v} != {v} else {v} + ({tx} - {v}) * _lagc(dt, {tt})")
        self.emit(f"{self.slot(i)} = {v}")
        return v

    def delayed(self, e: ast.Call) -> str:
        """``delayed(x, T)``: x as it was T ago (the phase-entry value until T has passed).

        The history lives outside the float state: in the scalar dialect a buffer the runtime keeps
        in the slot (``_delay``), in the numpy dialect the batch's history object ``H``; the slot
        itself is what phase entry resets."""
        x = self.expr(e.args[0])
        T = self.expr(e.args[1])
        i = self.slots.get(e, "delay", math.nan)
        v = self.tmp("z")
        if self.np:
            row = self.local_slots.setdefault(int(i), len(self.local_slots))
            self.emit(f"{v} = H({int(i)!r}, S, {int(row)!r}, {x}, {T}, tip)")
        else:
            self.emit(f"{v} = _delay(st, {int(i)!r}, t, {x}, {T})")
        return v

    def ramp(self, target: str, rate: ast.Expr, slot: int, store: bool = True) -> str:
        """Rate-limit ``target`` by ``rate`` per second, from the value held in ``slot`` (and
        write the result back there unless ``store`` is False)."""
        tx, tr, tl, tdd, tv = (self.tmp(s) for s in ("x", "r", "m", "e", "v"))
        tx = self.keep(tx, target)
        self.emit(f"{tr} = {self.slot(slot)}")
        self.emit(f"{tl} = {self.expr(rate)} * dt")
        self.emit(f"{tdd} = {tx} - {tr}")
        if self.np:
            # r + copysign(lim, e) is r + lim or r - lim exactly: the scalar branches in fewer operations
            self.emit(f"{tv} = _where(_abs({tdd}) > {tl}, {tr} + _copysign({tl}, {tdd}), {tx})")
        else:
            self.emit(f"if {tdd} > {tl}: {tv} = {tr} + {tl}")
            self.emit(f"elif {tdd} < -{tl}: {tv} = {tr} - {tl}")
            self.emit(f"else: {tv} = {tx}")
        if store:
            self.emit(f"{self.slot(slot)} = {tv}")
        return tv
