"""Typing of rule expressions: number or condition, and the unit dimension of every number.

Used by :mod:`ruledsl.lang.check.checker`.  An expression's type is one of ``"num"``, ``"bool"``, ``"gear"``
(a value of a discrete channel such as ``F1``) or ``"error"`` (already reported: stops cascades).
A number's dimension is a tuple of ``ruledsl.lang.units`` or :data:`ANY` for a bare number (and a
param written without a unit), which takes the dimension it is used with.

The typer reports through a callback, so every finding of a file is collected in one pass.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ...errors import Note, Span, did_you_mean
from .. import ast
from ..units import DIMLESS, TIME, UnitError, dim_div, dim_mul, format_dim, parse_unit, suggest_unit

__all__ = ["ANY", "FUNCTIONS", "ExprTyper", "Ty", "const_value", "signal_dim", "unify"]

ANY = "any"  # dimension of a bare number: adopts the dimension of what it meets
FUNCTIONS = (*ast.CALLS, "step", "step5", "latch")
_ARITY = {"abs": (1, 1), "min": (2, None), "max": (2, None), "clamp": (3, 3), "integral": (1, 1), "held": (2, 2),
          "rate": (1, 1), "lag": (2, 2), "delayed": (2, 2)}


@dataclass(frozen=True)
class Ty:
    type: str  # "num" | "bool" | "gear" | "error"
    dim: object = ANY  # for "num": a dimension tuple or ANY

    @property
    def bad(self) -> bool:
        return self.type == "error"


NUM_ANY = Ty("num", ANY)
BOOL = Ty("bool", None)
ERROR = Ty("error", None)


def unify(a, b):
    """The common dimension of a and b, or None when they differ."""
    if a == ANY:
        return b
    if b == ANY or a == b:
        return a
    return None


def _mul_dim(a, b, div: bool):
    if a == ANY and b == ANY:
        return ANY
    da = DIMLESS if a == ANY else a
    db = DIMLESS if b == ANY else b
    return dim_div(da, db) if div else dim_mul(da, db)


def signal_dim(sig) -> object:
    """The dimension of a plant signal's unit (:data:`ANY` when the unit cannot be read)."""
    try:
        return parse_unit(sig.unit or "1")[1]
    except UnitError:
        return ANY


def const_value(expr, params: dict, lets: dict | None = None, _seen: frozenset = frozenset()) -> float | None:
    """The value of a constant expression (numbers, params at their defaults, constant lets), or None."""
    if isinstance(expr, ast.Num):
        return expr.value if expr.dim is not None else None
    if isinstance(expr, ast.Name):
        if expr.name in params:
            return params[expr.name]
        if lets and expr.name in lets and expr.name not in _seen and len(_seen) < 50:
            return const_value(lets[expr.name], params, lets, _seen | {expr.name})
        return None
    if isinstance(expr, ast.Unary) and expr.op == "-":
        v = const_value(expr.operand, params, lets, _seen)
        return None if v is None else -v
    if isinstance(expr, ast.Binary) and expr.op in ast.ARITH_OPS:
        a = const_value(expr.left, params, lets, _seen)
        b = const_value(expr.right, params, lets, _seen)
        if a is None or b is None:
            return None
        try:
            v = ast.ARITH[expr.op](a, b) if expr.op != "/" else a / b
        except ZeroDivisionError:
            return None
        return v if math.isfinite(v) else None
    if isinstance(expr, ast.Call) and expr.func in ast.PURE_CALLS:
        vals = [const_value(a, params, lets, _seen) for a in expr.args]
        if not vals or any(v is None for v in vals):
            return None
        if len(vals) == {"abs": 1, "clamp": 3}.get(expr.func, len(vals)):
            return ast.PURE[expr.func](vals)
    return None


class ExprTyper(ast.ExprVisitor):
    """Types expressions in one scope (an algebra of :class:`~ruledsl.lang.ast.ExprVisitor`).

    ``lookup(name) -> (Ty | None, kind)`` resolves a name (kind: "signal", "param", "value",
    "builtin", "channel", "phase-ref", ... or None if unknown); ``unknown(name, span)`` reports an
    unknown name with its did-you-mean; ``report(severity, message, span)`` records a finding.
    """

    def __init__(
        self,
        lookup: Callable[[str, Span], Ty | None],
        report: Callable[[str, str, Span], None],
        params: dict[str, float],
        const_lets: dict | None = None,
        symbol_names: Callable[[], list[str]] | None = None,
        origin: Callable[[str], tuple | None] | None = None,
    ):
        self.lookup = lookup
        self.report = report
        self.params = params
        self.const_lets = const_lets or {}
        self.symbol_names = symbol_names or (list)
        self.origin = origin

    def err(self, message: str, span: Span, notes: tuple[Note, ...] = ()) -> Ty:
        if notes:
            self.report("error", message, span, notes)
        else:
            self.report("error", message, span)
        return ERROR

    def unit_notes(self, *operands: tuple[object, object]) -> tuple[Note, ...]:
        """Where the units of a mismatch come from: for each ``(expression, its dimension)``, a
        note on every param, let or signal in it that has that dimension itself (its unit is the
        expression's), at the line that gives it (``'approach_speed' is m/s (param at line 75)``)."""
        if self.origin is None:
            return ()
        notes: list[Note] = []
        seen: set[str] = set()
        for expr, dim in operands:
            if dim == ANY or dim is None:
                continue
            for n in ast.walk(expr):
                if not isinstance(n, ast.Name) or n.name in seen:
                    continue
                found = self.origin(n.name)
                if found is None or found[0] != dim:
                    continue
                seen.add(n.name)
                notes.append(Note(f"'{n.name}' is {format_dim(dim)} ({found[1]})", found[2]))
        return tuple(notes)

    # ---- entry points
    def number(self, expr, what: str) -> Ty:
        """Type ``expr`` where a number is required."""
        t = self.infer(expr)
        if t.type == "bool":
            return self.err(f"{what} must be a number, but this is a condition (true/false)", expr.span)
        if t.type == "gear":
            return self.err(f"{what} must be a number, but '{expr.name}' is a gear", expr.span)
        return t

    def condition(self, expr, what: str) -> Ty:
        """Type ``expr`` where a condition (true/false) is required."""
        t = self.infer(expr)
        if t.type == "num":
            return self.err(f"{what} must be a condition (true/false), but this is a number; compare it, e.g. 'x > 0'",
                            expr.span)
        if t.type == "gear":
            return self.err(f"{what} must be a condition, but '{expr.name}' is a gear; compare it, e.g. 'gear == F1'",
                            expr.span)
        return t

    def time(self, expr, what: str) -> Ty:
        t = self.number(expr, what)
        if t.type == "num" and unify(t.dim, TIME) is None:
            return self.err(f"{what} must be a time (e.g. 2 s), not {format_dim(t.dim)}", expr.span,
                            self.unit_notes((expr, t.dim)))
        return t

    # ---- inference
    def infer(self, e) -> Ty:
        return self.visit(e)

    def visit_Num(self, e: ast.Num) -> Ty:
        if e.dim is None:
            return self._unknown_unit(e)
        return Ty("num", ANY if e.unit is None else e.dim)

    def visit_Bool(self, e: ast.Bool) -> Ty:
        return BOOL

    def visit_GearLit(self, e: ast.GearLit) -> Ty:
        return Ty("gear", None)

    def visit_Name(self, e: ast.Name) -> Ty:
        t = self.lookup(e.name, e.span)
        return ERROR if t is None else t

    def visit_Unary(self, e: ast.Unary) -> Ty:
        if e.op == "not":
            t = self.condition(e.operand, "the operand of 'not'")
            return BOOL if not t.bad else ERROR
        return self.number(e.operand, "the operand of '-'")

    def visit_Latch(self, e: ast.Latch) -> Ty:
        a = self.condition(e.set, "the condition of latch")
        b = self.condition(e.reset, "the reset ('until:') of latch")
        return ERROR if a.bad or b.bad else BOOL

    def other(self, e) -> Ty:
        return self.err(f"not an expression: {type(e).__name__}", getattr(e, "span", Span()))

    def _unknown_unit(self, e: ast.Num) -> Ty:
        unit = e.unit or ""
        head = unit.split("*")[0].split("/")[0].split("^")[0]
        if head in self.symbol_names():
            number = f"{e.value:g}"
            return self.err(f"unknown unit '{unit}' after {number}; to multiply, write '{number} * {head}'", e.span)
        hint = suggest_unit(head) if head else None
        msg = f"unknown unit '{unit}'" + (f" (did you mean '{hint}'?)" if hint else "")
        return self.err(msg, e.span)

    def visit_Binary(self, e: ast.Binary) -> Ty:
        op = e.op
        if op in ast.LOGIC_OPS:
            a = self.condition(e.left, f"the left side of '{op}'")
            b = self.condition(e.right, f"the right side of '{op}'")
            return ERROR if a.bad or b.bad else BOOL
        if op in ast.COMPARE_OPS:
            a, b = self.infer(e.left), self.infer(e.right)
            if a.bad or b.bad:
                return ERROR
            if a.type != b.type:
                return self.err(f"cannot compare {_what(a)} with {_what(b)} using '{op}'", e.span)
            if a.type in ("bool", "gear") and op not in ("==", "!="):
                return self.err(f"'{op}' compares numbers; {_what(a)}s take only '==' and '!='", e.span)
            if a.type == "num" and unify(a.dim, b.dim) is None:
                return self.err(
                    f"cannot compare {format_dim(a.dim)} with {format_dim(b.dim)} using '{op}'", e.span,
                    self.unit_notes((e.left, a.dim), (e.right, b.dim)),
                )
            return BOOL
        # arithmetic
        a = self.number(e.left, f"the left side of '{op}'")
        b = self.number(e.right, f"the right side of '{op}'")
        if a.bad or b.bad:
            return ERROR
        if op in ("+", "-"):
            d = unify(a.dim, b.dim)
            if d is None:
                verb = "add" if op == "+" else "subtract"
                return self.err(f"cannot {verb} {format_dim(a.dim)} and {format_dim(b.dim)} ('{op}')", e.span,
                                self.unit_notes((e.left, a.dim), (e.right, b.dim)))
            return Ty("num", d)
        # a constant divisor of 0 is judged with the other values (ruledsl.lang.check.values)
        return Ty("num", _mul_dim(a.dim, b.dim, op == "/"))

    def visit_Step(self, e: ast.Step) -> Ty:
        x = self.number(e.x, f"the value blended by {e.kind}")
        x0 = self.number(e.x0, f"x0 of {e.kind}")
        x1 = self.number(e.x1, f"x1 of {e.kind}")
        h0 = self.number(e.h0, f"h0 of {e.kind}")
        h1 = self.number(e.h1, f"h1 of {e.kind}")
        if any(t.bad for t in (x, x0, x1, h0, h1)):
            return ERROR
        for name, t, node in (("x0", x0, e.x0), ("x1", x1, e.x1)):
            if unify(x.dim, t.dim) is None:
                self.err(f"{name} of {e.kind} is {format_dim(t.dim)} but its value is {format_dim(x.dim)}", node.span,
                         self.unit_notes((e.x, x.dim), (node, t.dim)))
                return ERROR
        # constant ends (x0 != x1, no overflow) are judged with the other values: ruledsl.lang.check.values
        d = unify(h0.dim, h1.dim)
        if d is None:
            self.err(f"h0 and h1 of {e.kind} differ in unit: {format_dim(h0.dim)} and {format_dim(h1.dim)}", e.h1.span,
                     self.unit_notes((e.h0, h0.dim), (e.h1, h1.dim)))
            return ERROR
        return Ty("num", d)

    def visit_Call(self, e: ast.Call) -> Ty:
        f = e.func
        if f not in _ARITY:
            hint = did_you_mean(f, FUNCTIONS)
            return self.err(f"unknown function '{f}'{hint}", e.span)
        lo, hi = _ARITY[f]
        n = len(e.args)
        if n < lo or (hi is not None and n > hi):
            want = {"abs": "abs(x)", "min": "min(a, b, ...)", "max": "max(a, b, ...)", "clamp": "clamp(x, lo, hi)",
                    "integral": "integral(x)", "held": "held(COND, DURATION)", "rate": "rate(x)",
                    "lag": "lag(x, TAU)", "delayed": "delayed(x, T)"}[f]
            return self.err(f"{f} takes {lo if lo == hi else f'at least {lo}'} argument(s): {want}", e.span)
        if f == "held":
            c = self.condition(e.args[0], "the condition of held")
            t = self.time(e.args[1], "the duration of held")
            return ERROR if c.bad or t.bad else BOOL
        if f == "delayed":  # a number or a condition, as it was T ago
            x = self.infer(e.args[0])
            t = self.time(e.args[1], "the delay of delayed")
            if x.type == "gear":
                return self.err("delayed takes a number or a condition, not a gear", e.args[0].span)
            return ERROR if x.bad or t.bad else x
        if f == "lag":
            x = self.number(e.args[0], "the value lagged by lag")
            t = self.time(e.args[1], "the time constant of lag")
            return ERROR if x.bad or t.bad else x
        if f == "rate":
            x = self.infer(e.args[0])
            if x.type == "bool":
                return self.err("rate(x) is the time derivative of a number; a condition (a discrete signal) "
                                "has none", e.args[0].span)
            if x.type == "gear":
                return self.err("rate(x) is the time derivative of a number, not of a gear", e.args[0].span)
            if x.bad:
                return ERROR
            return Ty("num", _mul_dim(x.dim if x.dim != ANY else DIMLESS, TIME, True))
        ts = [self.number(a, f"an argument of {f}") for a in e.args]
        if any(t.bad for t in ts):
            return ERROR
        if f == "integral":
            return Ty("num", _mul_dim(ts[0].dim if ts[0].dim != ANY else DIMLESS, TIME, False))
        d = ts[0].dim
        for i, (a, t) in enumerate(zip(e.args[1:], ts[1:]), 1):
            nd = unify(d, t.dim)
            if nd is None:
                earlier = [(x, tx.dim) for x, tx in zip(e.args[:i], ts[:i])]
                return self.err(f"the arguments of {f} differ in unit: {format_dim(d)} and {format_dim(t.dim)}", a.span,
                                self.unit_notes(*earlier, (a, t.dim)))
            d = nd
        return Ty("num", d)


def _what(t: Ty) -> str:
    return {"num": "a number", "bool": "a condition", "gear": "a gear"}.get(t.type, t.type)
