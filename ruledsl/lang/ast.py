"""AST of the rule language: plain frozen dataclasses with source spans.

The pipeline is text -> (``syntax.parse``) AST -> (``check.check``) checked ruleset ->
(``compile``) compiled operator.  Every node carries the :class:`~ruledsl.errors.Span` of the text
it came from, so any later stage can point at it.  Nodes compare by value; a stage that needs node
identity (e.g. to give every ``latch`` its own state slot) numbers them in walk order.

Literal numbers are already converted to SI by the parser (``Num.value``); ``Num.unit`` keeps the
unit as written for messages and ``Num.dim`` its dimension (see ``ruledsl.lang.units``).
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

from ..errors import Span

__all__ = [
    "ARITH",
    "ARITH_OPS",
    "ASSIGN_OPS",
    "BUILTINS",
    "CALLS",
    "COMPARE",
    "COMPARE_OPS",
    "EXPR_NODES",
    "LOGIC_OPS",
    "PURE",
    "PURE_CALLS",
    "Assign",
    "Binary",
    "Bool",
    "Call",
    "ChannelRate",
    "CheckedRuleset",
    "Example",
    "Expr",
    "ExprVisitor",
    "GearLit",
    "Latch",
    "Let",
    "Name",
    "Num",
    "Param",
    "Phase",
    "React",
    "Rule",
    "Ruleset",
    "Step",
    "Symbol",
    "Transition",
    "Unary",
    "walk",
]

NOSPAN = Span()

ASSIGN_OPS = ("=", "*=", "+=")
ARITH_OPS = ("+", "-", "*", "/")
COMPARE_OPS = ("<", "<=", ">", ">=", "==", "!=")
LOGIC_OPS = ("and", "or")
# Built-in names a rule may read besides signals, params and lets.
BUILTINS = ("time_in_phase",)
# Built-in functions written as calls.  integral(x), held(cond, T), rate(x), lag(x, tau) and
# delayed(x, T) carry state; the others are pure.
CALLS = ("abs", "min", "max", "clamp", "integral", "held", "rate", "lag", "delayed")
# The functions added after users' files could already name a let or param so: such a name is a
# deprecation warning, not an error (see ruledsl.lang.check.checker).
LATER_CALLS = ("rate", "lag", "delayed")
# The stateful calls (each gets its own state slot).
STATEFUL_CALLS = ("integral", "held", "rate", "lag", "delayed")
# The pure calls: known before the run when their arguments are (folded, evaluated in examples).
PURE_CALLS = ("abs", "min", "max", "clamp")
#: The value of a pure call from its argument values (a list), for every evaluator of numbers.
PURE: dict[str, Callable[[Sequence[Any]], Any]] = {
    "abs": lambda v: abs(v[0]),
    "min": min,
    "max": max,
    "clamp": lambda v: min(max(v[0], v[1]), v[2]),
}
#: The value of ``a op b`` for the arithmetic operators but ``/`` (each evaluator says what a
#: division by zero gives) and for the comparisons.
ARITH: dict[str, Callable[[Any, Any], Any]] = {"+": operator.add, "-": operator.sub, "*": operator.mul}
COMPARE: dict[str, Callable[[Any, Any], Any]] = {
    "<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq, "!=": operator.ne,
}


# ---------------------------------------------------------------------------- expressions
@dataclass(frozen=True)
class Num:
    value: float  # SI
    unit: str | None = None  # as written, e.g. "deg", "km/h"; None for a bare number
    dim: tuple = ()  # dimension exponents, see ruledsl.lang.units; () for dimensionless / bare
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Bool:
    value: bool
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Name:
    """A signal, param, named value (let) or built-in (``time_in_phase``); resolved by the checker."""

    name: str
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class GearLit:
    """A value of a discrete channel, e.g. ``F1`` or ``R2`` in ``gear = R2``."""

    name: str
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Unary:
    op: str  # "-" or "not"
    operand: Expr
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Binary:
    op: str  # one of ARITH_OPS, COMPARE_OPS, LOGIC_OPS
    left: Expr
    right: Expr
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Call:
    func: str  # one of CALLS
    args: tuple[Expr, ...]
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Step:
    """``step(x, x0 -> h0, x1 -> h1)`` (cubic) or ``step5`` (quintic)."""

    kind: str  # "step" or "step5"
    x: Expr
    x0: Expr
    h0: Expr
    x1: Expr
    h1: Expr
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Latch:
    """``latch(set, until: reset)``: true from a step where ``set`` holds until one where ``reset`` holds.

    Reset dominates: ``state = (state or set) and not reset``.  Cleared on phase entry.
    """

    set: Expr
    reset: Expr
    span: Span = field(default=NOSPAN, compare=False)


Expr = Num | Bool | Name | GearLit | Unary | Binary | Call | Step | Latch
EXPR_NODES = (Num, Bool, Name, GearLit, Unary, Binary, Call, Step, Latch)


class ExprVisitor:
    """The one dispatch over expression nodes, for every walker of expressions (the checker's
    typer, the code generator, the examples' evaluator): ``visit(e)`` calls the subclass's
    ``visit_<Node>(e)`` (``visit_Num``, ``visit_Binary``, ...), or ``other(e)`` for a node it has
    no method for.  Each method decides how to walk the node's parts (in which order, in which
    context, whether at all), so a walker's messages, generated code and results are its own.
    """

    _table: ClassVar[dict[type, Callable[[Any, Any], Any]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls._table = {n: getattr(cls, f"visit_{n.__name__}") for n in EXPR_NODES if hasattr(cls, f"visit_{n.__name__}")}

    def visit(self, e: Any) -> Any:
        method = self._table.get(type(e))
        return self.other(e) if method is None else method(self, e)

    def other(self, e: Any) -> Any:
        raise TypeError(f"{type(self).__name__} cannot walk {type(e).__name__}")


# ---------------------------------------------------------------------------- statements
@dataclass(frozen=True)
class Assign:
    """A write to a channel.

    * ``throttle = 0.6`` in a phase: the phase's base value of the channel (one per phase);
      at the top level: the default base of every phase that sets none.
    * ``throttle *= e`` / ``throttle += e``: a contribution; ``while cond`` makes it neutral
      (1 or 0) while ``cond`` is false.
    * ``tilt = 1 while cond``: an override that replaces the combined value while ``cond`` holds.
    * ``ramp R``: rate limit (per second) of this statement's value.
    """

    target: str
    op: str  # one of ASSIGN_OPS
    value: Expr
    when: Expr | None = None  # the `while` condition
    ramp: Expr | None = None
    span: Span = field(default=NOSPAN, compare=False)
    target_span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class ChannelRate:
    """``throttle: rate 2.5/s`` (top level): the channel's rate limit, per second.

    Applied to the channel's final value in every phase, after every rule, override and clamp, so
    no statement can make the channel move faster.
    """

    target: str
    rate: Expr
    span: Span = field(default=NOSPAN, compare=False)
    target_span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class React:
    """``react after reaction_time`` (top level): every sensed signal the rules read is delayed by it."""

    delay: Expr
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Let:
    """``let name = expr``: a named intermediate value (unique name in the ruleset)."""

    name: str
    value: Expr
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Rule:
    name: str
    body: tuple[Assign | Let, ...]
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Transition:
    """``-> target when cond``, ``-> target after T`` or ``-> target when cond after T``.

    Fires when ``cond`` holds (true if absent) and ``time_in_phase >= T`` (0 if absent).  A phase's
    transitions are checked in written order; the first that fires wins.
    """

    target: str
    when: Expr | None = None
    after: Expr | None = None
    span: Span = field(default=NOSPAN, compare=False)
    target_span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Phase:
    name: str
    body: tuple[Assign | Let | Rule, ...]
    transitions: tuple[Transition, ...]
    initial: bool = False
    final: bool = False  # entering a final phase ends the run normally
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Param:
    """``param name = 0.15`` or ``param band = 5 deg``: a default that callers may override (SI)."""

    name: str
    value: Num
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Example:
    """A unit test inside the rule file.

    ``example "text" in PHASE [rule RULE]:`` then ``given name = expr, ...`` (signals or params;
    unlisted signals are 0), optionally ``for T`` (hold the givens and step the operator at the
    example rate for T seconds, so ramps, integrals and timers move), and one or more
    ``expect <boolean expr>`` over channels, named values and ``phase``.
    """

    title: str
    phase: str
    rule: str | None
    given: tuple[tuple[str, Expr, Span], ...]
    duration: Expr | None
    expects: tuple[Expr, ...]
    span: Span = field(default=NOSPAN, compare=False)


@dataclass(frozen=True)
class Ruleset:
    name: str
    file: str
    source: str
    allow_unsensed: bool
    params: tuple[Param, ...]
    lets: tuple[Let, ...]  # top-level named values, visible in every phase
    defaults: tuple[Assign, ...]  # top-level `channel = value`
    phases: tuple[Phase, ...]
    examples: tuple[Example, ...]
    span: Span = field(default=NOSPAN, compare=False)
    rates: tuple[ChannelRate, ...] = ()  # top-level `channel: rate R`
    react: React | None = None  # top-level `react after T`


# ---------------------------------------------------------------------------- checked form
@dataclass(frozen=True)
class Symbol:
    """A name a rule can read, as resolved by the checker."""

    name: str
    kind: str  # "signal" | "param" | "value" (a let) | "builtin"
    type: str  # "num" | "bool"
    dim: tuple = ()
    node: object = None  # the Let, Param or ruledsl.plant.interface.Signal it stands for
    phase: str | None = None  # for a let: the phase it belongs to (None: top level)


@dataclass(frozen=True)
class CheckedRuleset:
    """What the checker hands to the compiler: the AST plus everything resolved about it.

    ``lets_in_order`` maps None to the top-level lets and each phase name to that phase's lets
    (those written in the phase and in its rules), topologically sorted so that each refers only to
    earlier ones of its group or to top-level lets.  ``channels`` are the plant's inputs in spec
    order.  ``let_units`` maps each let to the SI unit of its value (``"1"`` for a ratio or a
    flag), or None where the checker could not tell (a value of any unit).  Warnings did not stop the
    check; errors raise CheckError instead.  ``needs`` are the conditions on values (see
    :mod:`ruledsl.lang.check.values`) that the defaults met and that every value given for a param must
    meet too.
    """

    ast: Ruleset
    spec: object  # ruledsl.plant.interface.PlantSpec
    symbols: dict
    channels: tuple
    initial: str
    lets_in_order: dict
    signals_read: frozenset
    warnings: tuple = ()
    needs: tuple = ()  # what the param values must meet (ruledsl.lang.check.values.Need)
    const_lets: tuple = ()  # (name, expr) of the lets that fold before the run, in dependency order
    let_units: dict = field(default_factory=dict)


def walk(node):
    """Yield ``node`` and every node below it, depth first, in written order."""
    yield node
    if isinstance(node, (Num, Bool, Name, GearLit)) or node is None:
        return
    if isinstance(node, Unary):
        yield from walk(node.operand)
    elif isinstance(node, Binary):
        yield from walk(node.left)
        yield from walk(node.right)
    elif isinstance(node, Call):
        for a in node.args:
            yield from walk(a)
    elif isinstance(node, Step):
        for a in (node.x, node.x0, node.h0, node.x1, node.h1):
            yield from walk(a)
    elif isinstance(node, Latch):
        yield from walk(node.set)
        yield from walk(node.reset)
    elif isinstance(node, Assign):
        for a in (node.value, node.when, node.ramp):
            if a is not None:
                yield from walk(a)
    elif isinstance(node, Let):
        yield from walk(node.value)
    elif isinstance(node, ChannelRate):
        yield from walk(node.rate)
    elif isinstance(node, React):
        yield from walk(node.delay)
    elif isinstance(node, Rule):
        for s in node.body:
            yield from walk(s)
    elif isinstance(node, Transition):
        for a in (node.when, node.after):
            if a is not None:
                yield from walk(a)
    elif isinstance(node, Phase):
        for s in node.body:
            yield from walk(s)
        for t in node.transitions:
            yield from walk(t)
    elif isinstance(node, Ruleset):
        for group in (node.params, node.lets, node.defaults, node.rates, node.phases):
            for s in group:
                yield from walk(s)
        if node.react is not None:
            yield from walk(node.react)
