"""``ruledsl.load`` keeps what it loaded: a second load of the same text for the same spec is the
same compiled ruleset, with the same diagnostics, and anything that changes the result misses."""

from __future__ import annotations

import pytest

from ruledsl import api
from ruledsl.errors import CheckError
from ruledsl.lang import syntax
from tests.ruledsl.lang_util import HEADER, SPEC

# two deprecated names (a param named like rate(...), a let named like lag(...)) and an unused param
WARNED = HEADER + """\
param rate = 0.5
param unused = 2
let lag = rate * 2
phase a initial:
    throttle = lag
    -> a after 1 s
"""


@pytest.fixture(autouse=True)
def fresh_cache():
    api.clear_cache()
    yield
    api.clear_cache()


@pytest.fixture
def parses(monkeypatch):
    """How many times the parser was asked to parse, counted."""
    count = {"n": 0}
    real = syntax.parse_bytes

    def counting(data, file="<input>"):
        count["n"] += 1
        return real(data, file)

    monkeypatch.setattr(syntax, "parse_bytes", counting)
    return count


def shown(compiled) -> list[str]:
    return [str(w) for w in compiled.warnings]


def test_a_second_load_of_the_same_file_is_the_same_compiled_ruleset_with_the_same_warnings(tmp_path, parses):
    path = tmp_path / "warned.rules"
    path.write_text(WARNED)
    first = api.load(path, plant=SPEC)
    second = api.load(str(path), plant=SPEC)
    fresh = api.load(path, plant=SPEC, cache=False)
    assert second is first and fresh is not first
    assert parses["n"] == 2  # the first load and the one with cache=False
    # the diagnostics come out word for word, with file, line and column, as on a fresh load
    assert shown(second) == shown(fresh) == shown(first)
    deprecated = [w for w in second.warnings if "deprecated" in w.message]
    assert [(w.span.line, w.span.column) for w in deprecated] == [(8, 1), (10, 1)]
    assert all(w.span.file == str(path) for w in second.warnings)
    assert any("param 'unused' is never used" in w for w in shown(second))
    assert second.python_source == fresh.python_source


def test_a_changed_file_a_renamed_copy_or_another_spec_is_loaded_anew(tmp_path, parses):
    from plants.contract import wheel_loader_spec

    path = tmp_path / "a.rules"
    path.write_text(WARNED)
    first = api.load(path, plant=SPEC)
    path.write_text(WARNED.replace("param unused = 2", "param unused = 3"))
    changed = api.load(path, plant=SPEC)
    assert changed is not first and changed.params["unused"][0] == 3.0
    copy = tmp_path / "b.rules"
    copy.write_text(WARNED)
    renamed = api.load(copy, plant=SPEC)
    assert renamed is not first and {w.span.file for w in renamed.warnings} == {str(copy)}
    other = api.load(path, plant=wheel_loader_spec("other", 0.02))
    assert other is not changed and other.spec.name == "other"
    assert parses["n"] == 4


def test_params_given_to_one_load_do_not_change_what_the_next_load_gets(tmp_path):
    path = tmp_path / "a.rules"
    path.write_text(WARNED)
    tuned = api.load(path, plant=SPEC, params={"unused": 7.0})
    plain = api.load(path, plant=SPEC)
    assert tuned.params["unused"][0] == 7.0 and plain.params["unused"][0] == 2.0


def test_rule_text_is_kept_too_and_an_error_is_reported_on_every_load():
    first = api.load(WARNED, plant=SPEC)
    assert api.load(WARNED, plant=SPEC) is first
    bad = WARNED.replace("throttle = lag", "throttle = lagg")
    for _ in range(2):
        with pytest.raises(CheckError) as exc:
            api.load(bad, plant=SPEC)
        assert any("lagg" in d.message and (d.span.line, d.span.column) == (12, 16) for d in exc.value.diagnostics)


def test_the_cache_holds_a_few_rulesets_and_drops_the_oldest(tmp_path):
    texts = [WARNED.replace("param unused = 2", f"param unused = {k}") for k in range(api.CACHE_SIZE + 2)]
    loaded = [api.load(t, plant=SPEC) for t in texts]
    assert api._compiled.cache_info().currsize == api.CACHE_SIZE
    assert api.load(texts[-1], plant=SPEC) is loaded[-1]
    assert api.load(texts[0], plant=SPEC) is not loaded[0]
