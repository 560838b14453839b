"""What a runner reads of an operator (``DrivenOperator``): both operators of a compiled ruleset and
the scripted operator of the runner's tests provide it, and ``value_names`` names every value."""

from __future__ import annotations

import pytest

from ruledsl.lang.runtime.driven import DrivenOperator
from ruledsl.plant.interface import load_plant
from ruledsl.run.setup import load_configs, load_ruleset, resolve_params
from ruledsl.shipped import default_ruleset
from tests.toyplant import FakeRuleset


@pytest.fixture(scope="module")
def plant():
    p = load_plant("lumped")()
    yield p
    p.close()


@pytest.mark.parametrize("traced", [False, True])
def test_the_operators_of_a_ruleset_are_driven_operators_and_name_all_their_values(plant, traced):
    from ruledsl.lang.compile import compile_traced

    compiled = load_ruleset(default_ruleset(), plant.spec)
    if traced:
        compiled = compile_traced(compiled)
    op = compiled.operator(resolve_params(compiled, {}))
    assert isinstance(op, DrivenOperator)
    machine, site = load_configs(plant.spec, None, None, {})
    r = plant.reset(machine, site, seed=0)
    op.reset()
    assert op.transitions == 0 and not op.final and op.phase == compiled.initial
    names = op.value_names
    assert len(set(names)) == len(names)
    seen = set()
    for k in range(200):  # 4 s at 50 Hz: the first phases and their lets
        op.step(k / 50, r.observation())
        seen |= set(op.values)
    assert seen and seen <= set(names)
    lets = {n for group in compiled.let_names for n in group}
    assert set(names) == (lets | {n for g in compiled.trace_columns for n in g} | {"trace.transition"}
                          if traced else lets)


def test_the_scripted_operator_of_the_tests_is_one_too():
    op = FakeRuleset().operator({"push": 1.0})
    op.reset()
    assert isinstance(op, DrivenOperator)
    op.step(0.0, {"position": 0.0})
    op.step(1.0, {"position": 1.0})  # 'go' lasts 1 s: the operator enters 'back'
    assert op.phase == "back" and op.transitions == 1 and set(op.values) <= set(op.value_names)
