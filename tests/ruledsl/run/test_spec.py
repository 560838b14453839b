"""One run description: every field of :class:`RunSpec` reaches a run from each front end.

The test walks ``dataclasses.fields(RunSpec)``: for each field it takes a value other than the
default and sets it through ``ruledsl run``'s command line (the option the field's ``Option``
names), through a sweep plan (the setting of the same name, or the sweep's own arguments for a
placement: the rule file, the output) and through ``compare`` (its base RunSpec), and checks that
the RunSpec the run gets carries it, also after a pickle round trip of the study's task.  Values
are derived from the field's type; only fields whose values must name something (a file, a
machine, a plant, a profile) take one from ``NAMED`` below, and a new field of such a kind fails
here until it has one.
"""

from __future__ import annotations

import json
import os
import pickle
from dataclasses import fields, replace
from pathlib import Path

import pytest

from ruledsl.cli.lang import fill_default_plant
from ruledsl.cli.main import build_parser
from ruledsl.cli.run import run_spec
from ruledsl.run.spec import RunSpec, option_of, plan_fields, study_defaults
from ruledsl.studies.compare import compare
from ruledsl.studies.executors import RunTask
from ruledsl.studies.sweep import Plan, expand, make_tasks, parse_plan
from tests.studies_toy import write_rules

TOY = "tests.studies_toy:ToyPlant"
RECORDER = "tests.ruledsl.run.test_spec:record_run"

# Values that name something the front ends check (a toy machine, a profile, a file) and, for the
# NAME=VALUE fields, how a plan writes the same value (TOML); ruleset and out are set per test.
NAMED = {
    "plant": "tests.studies_toy:ToyPlant",
    "machine": "toy-heavy",
    "site": "long-track",
    "operator": "novice",
    "params": ({"push": "0.5"}, '[params]\npush = "0.5"\n'),
    "sets": ({"machine.mass_kg": "1600"}, '[set]\n"machine.mass_kg" = 1600\n'),
    "plant_options": ({"animate": True}, "[plant_options]\nanimate = true\n"),
}
# How ruledsl run sets the fields it declares itself ("own"), from their value
OWN_WORDS = {
    "ruleset": lambda v: [str(v)],
    "plant": lambda v: ["--plant", v],
    "out": lambda v: ["--out", str(v)],
    "plant_options": lambda v: ["--animate"] if v == {"animate": True} else pytest.fail(f"no words for {v}"),
}

RECORDED: list[RunSpec] = []


def record_run(spec: RunSpec, *, plant=None, compiled=None) -> dict:
    """A runner that runs nothing: it keeps the spec it was given (compare runs tasks in-process)."""
    RECORDED.append(spec)
    return {"completed": True}


def sample(name: str, tmp_path: Path, defaults: dict | None = None):
    """A value of field ``name`` other than its default (``defaults``: a study's, where they differ)."""
    if name in ("ruleset", "out"):
        return str(tmp_path / f"{name}-sample")
    if name in NAMED:
        v = NAMED[name]
        return v[0] if isinstance(v, tuple) else v
    default = (defaults or {}).get(name, getattr(RunSpec(), name))
    if isinstance(default, bool):
        return not default
    if isinstance(default, int):
        return default + 2
    if isinstance(default, float):
        return default * 2
    pytest.fail(f"RunSpec.{name}: give it a value in NAMED (its type tells none)")


def with_required(name: str, value, tmp_path: Path) -> dict:
    """``{name: value}`` and the fields it needs to have an effect (``Option.requires``)."""
    out = {r: sample(r, tmp_path) for r in option_of(name).requires}
    out[name] = value
    return out


def expected(given: dict, defaults: dict | None = None) -> RunSpec:
    """What a study's run gets: the operator drawn into the params (RunSpec.drawn)."""
    return replace(RunSpec(plant=TOY), **{**(defaults or {}), **given}).drawn()


FIELDS = [f.name for f in fields(RunSpec)]


def test_every_field_has_an_option_and_the_plan_has_every_setting():
    for name in FIELDS:
        o = option_of(name)
        assert o.help, name
        assert o.cli == "own" or o.flag, f"RunSpec.{name} has no command-line flag"
    settings = {name for name in FIELDS if not option_of(name).placement}
    assert settings <= set(Plan.model_fields) and set(plan_fields()) == settings


@pytest.mark.parametrize("name", FIELDS)
def test_the_command_line_reaches_the_field(name, tmp_path):
    value = sample(name, tmp_path)
    given = with_required(name, value, tmp_path)
    argv = ["run", "--allow-plant", TOY]
    for n, v in given.items():
        o = option_of(n)
        if o.cli == "own":
            argv += OWN_WORDS[n](v)
        elif o.cli == "value":
            argv += [o.flag, str(v)]
        elif o.cli in ("switch", "no"):
            assert v is (o.cli == "switch"), f"{n}: a {o.cli} option sets {o.cli == 'switch'}"
            argv += [o.flag]
        elif o.cli == "assign":
            for k, x in v.items():
                argv += [o.flag, f"{k}={x}"]
    if "plant" not in given:
        argv += ["--plant", TOY]
    args = build_parser().parse_args(argv)
    fill_default_plant(args)
    spec = run_spec(args)
    got = getattr(spec, name)
    assert (str(got) if isinstance(got, Path) else got) == value


def _plan_text(given: dict) -> str:
    head, tables = [], []
    for n, v in given.items():
        o = option_of(n)
        key = o.plan or n
        named = NAMED.get(n)
        if isinstance(named, tuple):
            tables.append(named[1])
        else:
            head.append(f"{key} = {json.dumps(v)}")
    if "plant" not in given:
        head.insert(0, f"plant = {json.dumps(TOY)}")
    return "\n".join(head) + "\n" + "".join(tables)


@pytest.mark.parametrize("name", FIELDS)
def test_a_sweep_plan_reaches_the_field_and_the_task_pickles(name, tmp_path):
    value = sample(name, tmp_path, study_defaults())
    given = with_required(name, value, tmp_path)
    rules, out = str(tmp_path / "toy.rules"), str(tmp_path / "sweep")
    if option_of(name).placement:  # the sweep places it: its RULESET and --out arguments
        rules = value if name == "ruleset" else rules
        out = value if name == "out" else out
        plan = parse_plan(_plan_text({}), "plan.toml")
    else:
        plan = parse_plan(_plan_text(given), "plan.toml")
    (task,) = make_tasks(plan, expand(plan), rules, out)
    assert pickle.loads(pickle.dumps(task)) == task and isinstance(task, RunTask)
    got = task.spec
    if name == "out":
        assert Path(got.out).parent.parent == Path(value)  # runs/<run id> under --out
    elif name == "ruleset":
        assert got.ruleset == os.path.abspath(value)
    else:
        want = expected(given, study_defaults())
        assert getattr(got, name) == getattr(want, name) and got.params == want.params


@pytest.mark.parametrize("name", FIELDS)
def test_compare_reaches_the_field(name, tmp_path):
    rules = write_rules(tmp_path)
    value = sample(name, tmp_path)
    given = with_required(name, value, tmp_path)
    out = tmp_path / "cmp"
    base = RunSpec(ruleset=str(rules), plant=TOY)
    machines, rulesets = ["toy", "toy-heavy"], ()
    if name == "machine":  # the columns are then two rule files on the base's machine
        machines, rulesets = [], [str(rules), str(rules)]
    if name == "ruleset":
        Path(value).write_text(rules.read_text())
    if name == "out":
        out = Path(value)
    else:
        base = replace(base, **given)
    RECORDED.clear()
    # no comparison figures (the recorder makes no data); the runs' figures as the base says
    compare(base, machines, out, rulesets=rulesets, figures=False, run_figures=True, runner=RECORDER)
    got = RECORDED[0]
    if name == "out":
        assert Path(got.out).is_relative_to(out)  # runs/<column> under compare's directory
    else:
        want = expected(given)
        assert getattr(got, name) == getattr(want, name) and got.params == want.params


@pytest.mark.parametrize("name", FIELDS)
def test_the_python_api_reaches_the_field(name, tmp_path, monkeypatch):
    """``ruledsl.run(...)`` takes every RunSpec field by name: its own keywords and, for the rest,
    the field's name (so a new field needs no edit there); a name that is no field is a TypeError."""
    import pandas as pd

    from ruledsl.run import loop, outdir
    from ruledsl.run.results import run as api_run

    seen: list[RunSpec] = []

    def fake_run_frame(spec, prepare_out=None):
        seen.append(spec)
        return {"completed": True}, pd.DataFrame({"t": [0.0]})

    monkeypatch.setattr(loop, "run_frame", fake_run_frame)
    monkeypatch.setattr(outdir, "record", lambda *a, **k: None)
    value = sample(name, tmp_path)
    given = with_required(name, value, tmp_path)
    api_run(**{"plant": TOY, **given})
    got = seen[0]
    want = replace(RunSpec(plant=TOY), **given)
    if name in ("ruleset", "out", "machine", "site"):  # a path or a name: run() takes either form
        assert str(getattr(got, name)) == str(getattr(want, name))
    else:
        assert getattr(got, name) == getattr(want, name)
    with pytest.raises(TypeError, match="did you mean 'trace'"):
        api_run(plant=TOY, trcae=True)
