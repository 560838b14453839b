"""Fuzzing the front end: random text and mutated rule files give success or a RuledslError, nothing else.

Derandomised, so CI sees the same cases every run; the whole module takes well under 30 s.
Checked rulesets are also compiled: whatever passes the checker must compile or fail cleanly.
"""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ruledsl.check import check
from ruledsl.errors import RuledslError
from ruledsl.syntax import parse_bytes, parse_text
from tests.ruledsl.lang_util import SPEC, VALID

SETTINGS = settings(derandomize=True, deadline=None, max_examples=250,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# Pieces of the language, so random text often gets past the lexer.
TOKENS = [
    "ruleset", '"x"', "allow", "unsensed", "param", "let", "phase", "initial", "final", "rule", "example",
    "in", "given", "for", "expect", "when", "after", "while", "ramp", "and", "or", "not", "true", "false",
    "step", "step5", "latch", "until", "abs", "min", "max", "clamp", "integral", "held", "time_in_phase",
    "throttle", "brake", "steer", "lift", "tilt", "gear", "F1", "N", "R2", "wheel_slip", "speed",
    "edge_in_pile", "converter_slip", "lift_angle", "a", "b", "fill",
    "=", "*=", "+=", "->", "(", ")", ",", ":", "+", "-", "*", "/", "<", "<=", ">", ">=", "==", "!=",
    "0", "1", "0.15", "2.5", "1e3", "5 deg", "0.8/s", "2 s", "10 km/h", "50%", "3 furlong",
    "\n", "\n    ", "\n        ", " ", "  ", "\t", "#", "# c\n", "\r\n", "\x00", "é",
]


def outcome(text: str) -> str:
    """Run text through parse and check (and compile when it checks); only RuledslError may escape."""
    try:
        checked = check(parse_text(text, "fuzz.rules"), SPEC)
    except RuledslError as exc:
        str(exc)  # formatting the message must not fail either
        assert exc.file == "fuzz.rules" or any(d.span and d.span.file == "fuzz.rules" for d in exc.diagnostics)
        return "error"
    from ruledsl.compile import compile_ruleset

    try:
        compile_ruleset(checked)
    except RuledslError as exc:
        str(exc)
        return "compile-error"
    return "ok"


@SETTINGS
@given(st.text(max_size=300))
def test_random_unicode_text(text):
    outcome(text)


@SETTINGS
@given(st.lists(st.sampled_from(TOKENS), max_size=60).map(" ".join))
def test_random_token_soup(text):
    outcome(text)


@SETTINGS
@given(st.lists(st.sampled_from(TOKENS), max_size=60).map("".join))
def test_random_token_soup_on_a_valid_header(text):
    outcome('ruleset "f"\n' + text)


@SETTINGS
@given(st.binary(max_size=300))
def test_random_bytes(data):
    try:
        parse_bytes(data, "fuzz.rules")
    except RuledslError as exc:
        assert exc.file == "fuzz.rules"


LINES = VALID.splitlines(keepends=True)


@st.composite
def mutated(draw) -> str:
    """VALID with a few edits: cut, duplicate, drop or swap lines, insert tokens, flip characters."""
    text = VALID
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["cut", "dup", "drop", "swap", "insert", "replace", "truncate", "indent"]))
        n = len(text)
        if n == 0:
            break
        i = draw(st.integers(0, n - 1))
        j = draw(st.integers(i, min(n, i + 40)))
        if kind == "cut":
            text = text[:i] + text[j:]
        elif kind == "dup":
            text = text[:j] + text[i:j] + text[j:]
        elif kind == "insert":
            text = text[:i] + draw(st.sampled_from(TOKENS)) + text[i:]
        elif kind == "replace":
            text = text[:i] + draw(st.characters(codec="utf-8")) + text[i + 1:]
        elif kind == "truncate":
            text = text[:i]
        else:
            lines = text.splitlines(keepends=True)
            a = draw(st.integers(0, len(lines) - 1))
            b = draw(st.integers(0, len(lines) - 1))
            if kind == "drop":
                del lines[a]
            elif kind == "swap":
                lines[a], lines[b] = lines[b], lines[a]
            else:
                lines[a] = "    " + lines[a]
            text = "".join(lines)
    return text


@SETTINGS
@given(mutated())
def test_mutated_valid_file(text):
    outcome(text)


def test_the_unmutated_file_is_ok():
    assert outcome(VALID) == "ok"


CLI_SETTINGS = settings(derandomize=True, deadline=None, max_examples=60,
                        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@CLI_SETTINGS
@given(st.one_of(st.binary(max_size=200), mutated().map(str.encode)), st.sampled_from(["check", "compile", "test"]))
def test_cli_on_random_files(data, command):
    import tempfile
    from pathlib import Path

    from tests.ruledsl.lang_util import PLANT, run_cli

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "fuzz.rules"
        path.write_bytes(data)
        code, out, err = run_cli(command, "--plant", PLANT, str(path))
    assert code in (0, 1), (code, out, err)
    assert "Traceback" not in out + err
    if code == 1 and command != "test":
        assert str(path) in err


# ---------------------------------------------------------------- well-formed random rulesets
NUM_SIGNALS = ("wheel_slip", "bucket_fill")  # dimensionless signals
BOOL_SIGNALS = ("edge_in_pile", "bucket_tilted_back", "lift_at_top")


def num_expr(depth: int):
    leaf = st.one_of(
        st.floats(-3, 3, allow_nan=False).map(lambda v: repr(round(v, 3))),
        st.sampled_from(NUM_SIGNALS + ("p", "q")),
        st.sampled_from(["(speed / (1 m/s))", "(lift_angle / (10 deg))", "(time_in_phase / (1 s))"]),
    )
    if depth <= 0:
        return leaf
    sub = num_expr(depth - 1)
    cond = bool_expr(depth - 1)
    return st.one_of(
        leaf,
        st.tuples(sub, st.sampled_from("+-*/"), sub).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
        sub.map(lambda e: f"-{e}"),
        sub.map(lambda e: f"abs({e})"),
        st.tuples(sub, sub).map(lambda t: f"min({t[0]}, {t[1]})"),
        st.tuples(sub, sub, sub).map(lambda t: f"clamp({t[0]}, {t[1]}, {t[2]})"),
        sub.map(lambda e: f"integral({e}) / (1 s)"),
        st.tuples(st.sampled_from(["step", "step5"]), sub, st.floats(-2, 2, allow_nan=False), sub,
                  st.floats(-2, 2, allow_nan=False), sub)
        .map(lambda t: f"{t[0]}({t[1]}, {t[2]:.3f} -> {t[3]}, {t[4]:.3f} -> {t[5]})"),
        st.tuples(sub, cond).map(lambda t: f"step({t[0]}, 0 -> 0, 1 -> 1)"),
    )


def bool_expr(depth: int):
    leaf = st.one_of(st.sampled_from(BOOL_SIGNALS + ("true", "false")),
                     st.sampled_from(["time_in_phase > 0.5 s", "wheel_slip > p", "speed < 1 km/h"]))
    if depth <= 0:
        return leaf
    sub = bool_expr(depth - 1)
    num = num_expr(depth - 1)
    return st.one_of(
        leaf,
        st.tuples(num, st.sampled_from(["<", "<=", ">", ">=", "==", "!="]), num).map(" ".join),
        sub.map(lambda e: f"not ({e})"),
        st.tuples(sub, st.sampled_from(["and", "or"]), sub).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
        st.tuples(sub, sub).map(lambda t: f"latch({t[0]}, until: {t[1]})"),
        sub.map(lambda e: f"held({e}, 0.1 s)"),
    )


@st.composite
def well_formed(draw) -> str:
    lines = ['ruleset "gen"', "param p = 0.3", "param q = -0.7", "throttle = 0", "brake = 0", "steer = 0",
             "lift = 0", "tilt = 0", "gear = N"]
    n_phases = draw(st.integers(1, 3))
    for k in range(n_phases):
        lines.append(f"phase ph{k}{' initial' if k == 0 else ''}:")
        for ch in draw(st.lists(st.sampled_from(["throttle", "brake", "steer", "lift", "tilt"]), max_size=4,
                                unique=True)):
            op = draw(st.sampled_from(["=", "*=", "+=", "= ... while"]))
            value = draw(num_expr(2))
            ramp = draw(st.sampled_from(["", " ramp 2/s", " ramp p"]))
            if op == "= ... while":
                lines.append(f"    {ch} = {value} while {draw(bool_expr(1))}{ramp}")
            else:
                lines.append(f"    {ch} {op} {value}{ramp}")
        lines.append(f"    -> ph{(k + 1) % n_phases} when {draw(bool_expr(2))}")
        lines.append(f"    -> ph{(k + 1) % n_phases} after 5 s")
    lines += ['example "gen" in ph0:', f"    given wheel_slip = {draw(st.sampled_from(['0', '0.2', '1']))}",
              "    for 0.2 s", "    expect throttle >= 0 and throttle <= 1"]
    return "\n".join(lines) + "\n"


@settings(derandomize=True, deadline=None, max_examples=120,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(well_formed())
def test_well_formed_rulesets_check_compile_and_run_their_examples(text):
    from ruledsl.compile import compile_ruleset
    from ruledsl.examples import run_examples

    try:
        checked = check(parse_text(text, "gen.rules"), SPEC)
    except RuledslError as exc:
        # only the checks that depend on values may refuse a generated file
        assert all("step" in d.message or "division by zero" in d.message for d in exc.diagnostics
                   if d.severity == "error"), str(exc)
        return
    try:
        compiled = compile_ruleset(checked)
    except RuledslError:
        return
    for r in run_examples(compiled):
        # the clamp keeps throttle in 0..1 whatever the rules say; a 0/0 at run time is NaN, reported
        assert r.passed or "nan" in r.message, (r.message, text)
