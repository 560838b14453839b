"""The one dispatch over expression nodes (``ast.ExprVisitor``) and the tables its algebras share."""

from __future__ import annotations

import math

import pytest

from ruledsl.errors import CheckError
from ruledsl.lang import ast
from ruledsl.lang.check.expr import ExprTyper, const_value
from ruledsl.lang.codegen import Emitter
from ruledsl.lang.examples import eval_expr


def test_the_typer_and_the_generator_have_a_method_for_every_node_and_the_evaluator_for_every_pure_one():
    assert set(ExprTyper._table) == set(ast.EXPR_NODES)
    assert set(Emitter._table) == set(ast.EXPR_NODES)
    one = {ast.Num: ast.Num(2.0), ast.Bool: ast.Bool(True), ast.Name: ast.Name("x"), ast.GearLit: ast.GearLit("F1"),
           ast.Unary: ast.Unary("-", ast.Num(2.0)), ast.Binary: ast.Binary("*", ast.Name("x"), ast.Num(3.0)),
           ast.Call: ast.Call("max", (ast.Num(1.0), ast.Name("x"))),
           ast.Step: ast.Step("step", ast.Num(0.5), ast.Num(0.0), ast.Num(0.0), ast.Num(1.0), ast.Num(1.0))}
    assert set(one) == set(ast.EXPR_NODES) - {ast.Latch}
    # by hand: 2, true, x = 4, the gear's name, -2, 4 * 3, max(1, 4), the cubic at its midpoint 0.5
    assert [eval_expr(one[n], {"x": 4.0}) for n in one] == [2.0, True, 4.0, "F1", -2.0, 12.0, 4.0, 0.5]


def test_a_node_without_a_method_goes_to_other():
    class Numbers(ast.ExprVisitor):
        def visit_Num(self, e):
            return e.value

        def visit_Binary(self, e):
            return self.visit(e.left) + self.visit(e.right)

    assert Numbers().visit(ast.Binary("+", ast.Num(1.5), ast.Num(2.0))) == 3.5
    with pytest.raises(TypeError, match="Numbers cannot walk Bool"):
        Numbers().visit(ast.Binary("+", ast.Num(1.0), ast.Bool(True)))


def test_latch_and_stateful_calls_are_refused_by_the_evaluator_and_pure_calls_agree_with_folding():
    latch = ast.Latch(ast.Bool(True), ast.Bool(False))
    for e in (latch, ast.Call("integral", (ast.Num(1.0),))):
        with pytest.raises(CheckError, match="an example may only use pure expressions"):
            eval_expr(e, {})
    # clamp(7, 0, 3) = 3, min(2, -1, 5) = -1, abs(-4) = 4, max(1, 2) = 2: by hand
    cases = [("clamp", (7.0, 0.0, 3.0), 3.0), ("min", (2.0, -1.0, 5.0), -1.0), ("abs", (-4.0,), 4.0),
             ("max", (1.0, 2.0), 2.0)]
    for func, args, want in cases:
        e = ast.Call(func, tuple(ast.Num(a) for a in args))
        assert eval_expr(e, {}) == want and const_value(e, {}) == want
    div = ast.Binary("/", ast.Num(1.0), ast.Num(0.0))
    assert math.isnan(eval_expr(div, {})) and const_value(div, {}) is None  # each says what 1/0 gives
    assert const_value(ast.Call("abs", (ast.Num(1.0), ast.Num(2.0))), {}) is None  # wrong arity: not folded
