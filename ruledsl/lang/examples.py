"""Unit tests of single rules: ``evaluate`` and the ``example`` blocks of a rule file.

``evaluate(compiled, phase, signals)`` runs one phase from a fresh state (as if just entered) on
fixed signal values and returns every channel, every named value of the phase, ``"phase"`` and
``"next_phase"``.  Transitions are never taken during an evaluation; ``next_phase`` names the
phase the first firing transition would enter on the last step (None if none would).  With
``duration`` the signals are held and the operator steps at ``rate`` (Hz) for that long, so
ramps, integrals, latches and timers move; the result is that of the last step.

``rule=NAME`` isolates one rule: in that phase only the rule's own writes (contributions and
overrides) apply, on top of the phase's bases and of the overrides written directly in the phase
body; the writes of the phase's other rules are left out.

In an ``example`` block's ``expect``, ``phase`` means where the operator is headed after the
last step: ``next_phase`` when a transition would fire, else the evaluated phase.  So
``expect phase == exit`` checks that the phase is left for ``exit`` and ``expect phase == fill``
(in a ``fill`` example) that it is not left.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping
from dataclasses import dataclass, replace

from ..errors import CheckError, ConfigError, RuledslError, Span, did_you_mean
from . import ast, blends
from .compile import compile_ruleset
from .runtime.operator import CompiledRuleset

__all__ = ["ExampleResult", "eval_expr", "evaluate", "run_examples"]

_VARIANTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _hint(name: str, known: list[str]) -> str:
    return did_you_mean(name, known)


def _variant(compiled: CompiledRuleset, phase: str, rule: str | None) -> CompiledRuleset:
    """The ruleset compiled with only ``rule``'s writes in ``phase`` (cached per ruleset)."""
    if rule is None:
        return compiled
    ph = next(p for p in compiled.ast.phases if p.name == phase)
    rules = [s.name for s in ph.body if isinstance(s, ast.Rule)]
    if rule not in rules:
        raise ConfigError(f"phase {phase!r} has no rule {rule!r}{_hint(rule, rules)}; rules: {', '.join(rules) or 'none'}")
    cache = _VARIANTS.setdefault(compiled, {})
    if (phase, rule) not in cache:
        cache[(phase, rule)] = compile_ruleset(compiled.checked, only_rule=(phase, rule))
    return replace(cache[(phase, rule)], overrides=compiled.overrides)


def evaluate(
    ruleset: CompiledRuleset,
    phase: str,
    signals: Mapping[str, float],
    *,
    rule: str | None = None,
    duration: float = 0.0,
    params: Mapping[str, float] | None = None,
    rate: float = 50.0,
) -> dict:
    """Run ``phase`` from a fresh state on constant ``signals``; see the module docstring.

    Signals not given are 0.  Values are SI.  Returns ``{channel: value, let: value, "phase":
    phase, "next_phase": name or None, "time": t of the last step}`` (gear as its name).
    """
    if phase not in ruleset.phases:
        raise ConfigError(f"ruleset {ruleset.name!r} has no phase {phase!r}{_hint(phase, list(ruleset.phases))}")
    known = [s.name for s in ruleset.spec.signals]
    sig = dict.fromkeys(known, 0.0)
    for name, v in signals.items():
        if name not in sig:
            raise ConfigError(f"plant {ruleset.spec.name!r} has no signal {name!r}{_hint(name, known)}")
        try:
            sig[name] = float(v)
        except (TypeError, ValueError):
            raise ConfigError(f"signal {name!r} must be a number, got {v!r}") from None
    if not (rate > 0.0) or not (duration >= 0.0):
        raise ConfigError(f"evaluate needs rate > 0 and duration >= 0, got rate={rate!r}, duration={duration!r}")
    op = _variant(ruleset, phase, rule).operator(params)
    op.start_in(phase)
    steps = round(duration * rate)
    out: dict = {}
    nxt = None
    for k in range(steps + 1):
        out, nxt = op.hold_step(k / rate, sig)
    result = dict(out)
    result.update(op.values)
    result["phase"] = phase
    result["next_phase"] = nxt
    result["time"] = steps / rate
    return result


# ---------------------------------------------------------------------------- expressions
def eval_expr(e: ast.Expr, env: Mapping[str, object], words: frozenset = frozenset()) -> object:
    """Value of a pure expression over ``env``; names in ``words`` (phases, gears) are strings."""
    return _Evaluator(env, words).visit(e)


class _Evaluator(ast.ExprVisitor):
    """The values of pure expressions (an algebra of :class:`~ruledsl.lang.ast.ExprVisitor`)."""

    def __init__(self, env: Mapping[str, object], words: frozenset) -> None:
        self.env = env
        self.words = words

    def visit_Num(self, e: ast.Num) -> object:
        return float(e.value)

    def visit_Bool(self, e: ast.Bool) -> object:
        return bool(e.value)

    def visit_Name(self, e: ast.Name | ast.GearLit) -> object:
        if e.name in self.env:
            return self.env[e.name]
        if e.name in self.words or isinstance(e, ast.GearLit):
            return e.name
        raise CheckError(f"unknown name {e.name!r} in an example{_hint(e.name, list(self.env))}", e.span)

    visit_GearLit = visit_Name

    def visit_Unary(self, e: ast.Unary) -> object:
        v = self.visit(e.operand)
        return (not v) if e.op == "not" else -v

    def visit_Binary(self, e: ast.Binary) -> object:
        a = self.visit(e.left)
        if e.op == "and":
            return bool(a) and bool(self.visit(e.right))
        if e.op == "or":
            return bool(a) or bool(self.visit(e.right))
        b = self.visit(e.right)
        if isinstance(a, str) or isinstance(b, str):
            if e.op not in ("==", "!="):
                raise CheckError(f"'{e.op}' cannot compare names", e.span)
            return (a == b) == (e.op == "==")
        if e.op == "/":
            return a / b if b != 0 else float("nan")
        return (ast.ARITH.get(e.op) or ast.COMPARE[e.op])(a, b)

    def visit_Call(self, e: ast.Call) -> object:
        if e.func not in ast.PURE_CALLS:
            return self.other(e)
        return ast.PURE[e.func]([self.visit(a) for a in e.args])

    def visit_Step(self, e: ast.Step) -> object:
        x, x0, h0, x1, h1 = (float(self.visit(a)) for a in (e.x, e.x0, e.h0, e.x1, e.h1))
        return (blends.step5 if e.kind == "step5" else blends.step)(x, x0, h0, x1, h1)

    def other(self, e) -> object:
        raise CheckError("an example may only use pure expressions (no latch, held or integral)", getattr(e, "span", None))


def _text(e: ast.Expr) -> str:
    """The expression as written (from its span), for messages."""
    sp: Span = getattr(e, "span", None) or Span()
    if sp.source_line and sp.column and sp.end_line == sp.line and sp.end_column:
        return sp.source_line[sp.column - 1 : sp.end_column - 1].strip()
    return type(e).__name__


def _seen(e: ast.Expr, env: Mapping[str, object]) -> str:
    names = []
    for n in ast.walk(e):
        if isinstance(n, ast.Name) and n.name in env and n.name not in names:
            names.append(n.name)
    return ", ".join(f"{n} = {_fmt(env[n])}" for n in names)


def _fmt(v: object) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


# ---------------------------------------------------------------------------- examples
@dataclass(frozen=True)
class ExampleResult:
    title: str
    passed: bool
    message: str
    span: Span | None
    phase: str = ""
    rule: str | None = None

    def __str__(self) -> str:
        where = self.span.prefix() if self.span else "<input>"
        return f"{where}: {'ok' if self.passed else 'FAIL'}: {self.title}" + ("" if self.passed else f": {self.message}")


def run_example(compiled: CompiledRuleset, ex: ast.Example) -> ExampleResult:
    """Run one ``example`` block; a failing expect or a user error gives ``passed=False``."""
    params = {name: d for name, (d, _) in compiled.params.items()}
    words = frozenset(compiled.phases) | frozenset(c for i in compiled.inputs for c in (i.choices or ()))

    def result(passed: bool, msg: str, span: Span | None = ex.span) -> ExampleResult:
        return ExampleResult(ex.title, passed, msg, span, ex.phase, ex.rule)

    try:
        signals: dict[str, float] = {}
        given_params: dict[str, float] = {}
        known = {s.name for s in compiled.spec.signals}
        for name, expr, span in ex.given:
            value = float(eval_expr(expr, params, words))
            if name in params:
                given_params[name] = value
            elif name in known:
                signals[name] = value
            else:
                hint = _hint(name, sorted(known | set(params)))
                return result(False, f"given {name!r} is neither a signal nor a param{hint}", span)
        duration = float(eval_expr(ex.duration, params, words)) if ex.duration is not None else 0.0
        out = evaluate(compiled, ex.phase, signals, rule=ex.rule, duration=duration, params=given_params)
    except RuledslError as exc:
        return result(False, exc.message, exc.span or ex.span)
    env = {**params, **given_params, **signals, **out}
    env["phase"] = out["next_phase"] or out["phase"]
    failed = []
    for e in ex.expects:
        try:
            ok = bool(eval_expr(e, env, words))
        except RuledslError as exc:
            return result(False, exc.message, exc.span or getattr(e, "span", None))
        if not ok:
            failed.append((e, f"expect {_text(e)} failed: {_seen(e, env)}"))
    if failed:
        return result(False, "; ".join(m for _, m in failed), getattr(failed[0][0], "span", None) or ex.span)
    return result(True, f"{len(ex.expects)} expectation(s) hold")


def run_examples(compiled: CompiledRuleset) -> list[ExampleResult]:
    """Run every ``example`` block of the ruleset, in written order."""
    return [run_example(compiled, ex) for ex in compiled.examples]
