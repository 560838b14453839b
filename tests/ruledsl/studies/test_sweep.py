"""Sweeps: plan parsing and errors, expansion, stable run ids, the results table, failures, resume.

The runs go through the real runner with the toy cart and ruleset of ``tests.studies_toy``, so
every KPI in the table can be checked against a hand calculation (cycle time ``t1 (2 + sqrt 2)``,
work ``2 u F d``, fuel = work / (eta LHV)).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

from ruledsl.errors import ConfigError, UsageError
from ruledsl.studies.executors import local_pool
from ruledsl.studies.sweep import ResultStore, expand, parse_plan, run_id, summary_columns
from ruledsl.studies.sweep_run import run_sweep
from tests.studies_toy import ETA, LHV, hand_cycle, write_rules

ROOT = Path(__file__).resolve().parents[3]
TOY = "tests.studies_toy:ToyPlant"
H = 1 / 50.0


def plan_text(body: str) -> str:
    return f'plant = "{TOY}"\n' + textwrap.dedent(body)


# ------------------------------------------------------------------------------------------------
# Plans


def test_grid_expands_to_every_combination_in_file_order():
    plan = parse_plan(plan_text("""
        [grid]
        machine = ["toy", "toy-heavy"]
        "param.throttle" = [0.5, 1.0]
        seed = [1, 2, 3]
    """))
    pts = expand(plan)
    assert len(pts) == 12
    assert plan.axes == ["machine", "param.throttle", "seed"]
    assert pts[0].values == {"machine": "toy", "param.throttle": 0.5, "seed": 1}
    assert pts[-1].values == {"machine": "toy-heavy", "param.throttle": 1.0, "seed": 3}
    assert len({p.run_id for p in pts}) == 12


def test_dotted_keys_quoted_or_not_are_the_same_axis():
    a = parse_plan(plan_text('[grid]\n"set.machine.mass_kg" = [1.0, 2.0]\n'))
    b = parse_plan(plan_text("[grid]\nset.machine.mass_kg = [1.0, 2.0]\n"))
    assert a.grid == b.grid == {"set.machine.mass_kg": [1.0, 2.0]}
    assert [p.run_id for p in expand(a)] == [p.run_id for p in expand(b)]


def test_random_samples_are_reproducible_within_bounds_and_crossed_with_the_grid():
    text = plan_text("""
        [grid]
        machine = ["toy", "toy-heavy"]
        [random]
        samples = 50
        seed = 3
        "param.throttle" = { dist = "uniform", low = 0.4, high = 0.9 }
        "set.site.goal_m" = { dist = "normal", mean = 5.0, std = 0.5 }
        site = { dist = "choice", values = ["track", "long-track"] }
    """)
    pts = expand(parse_plan(text))
    again = expand(parse_plan(text))
    assert [p.values for p in pts] == [p.values for p in again]
    assert len(pts) == 100
    u = [p.values["param.throttle"] for p in pts]
    assert all(0.4 <= x < 0.9 for x in u)
    goals = [p.values["set.site.goal_m"] for p in pts[:50]]
    mean = sum(goals) / 50
    assert abs(mean - 5.0) < 4 * 0.5 / math.sqrt(50)  # the sample mean of N(5, 0.5), 4 sigma
    assert {p.values["site"] for p in pts} == {"track", "long-track"}
    # the same samples under each grid value
    assert [p.values["param.throttle"] for p in pts[:50]] == [p.values["param.throttle"] for p in pts[50:]]
    other_seed = expand(parse_plan(text.replace("seed = 3", "seed = 4")))
    assert [p.values for p in other_seed] != [p.values for p in pts]


def test_repeated_choice_points_are_one_run():
    pts = expand(parse_plan(plan_text("""
        [random]
        samples = 20
        machine = { dist = "choice", values = ["toy", "toy-heavy"] }
    """)))
    assert sorted(p.values["machine"] for p in pts) == ["toy", "toy-heavy"]


def test_run_id_depends_on_axis_values_only():
    assert run_id({"a": 1, "b": "x"}) == run_id({"b": "x", "a": 1})
    assert run_id({"a": 1}) != run_id({"a": 2})
    assert run_id({"a": 1.0}) != run_id({"a": 1.0000000001})
    small = parse_plan(plan_text('[grid]\n"param.throttle" = [0.5, 1.0]\n'))
    big = parse_plan(plan_text('[grid]\n"param.throttle" = [0.25, 0.5, 0.75, 1.0]\n'))
    assert {p.run_id for p in expand(small)} <= {p.run_id for p in expand(big)}


def test_a_plan_without_axes_is_one_run():
    pts = expand(parse_plan(plan_text("cycles = 2\n")))
    assert len(pts) == 1 and pts[0].values == {}


@pytest.mark.parametrize(
    "body, needle",
    [
        ('[grid]\nsed = [1, 2]\n', "field 'grid.sed': unknown axis 'sed' (did you mean 'seed'?)"),
        ('[grid]\n"parm.x" = [1]\n', "unknown axis 'parm.x'"),
        ('[grid]\n"param.x" = 3\n', "field 'grid.param.x': a grid axis takes a list"),
        ('[grid]\n"param.x" = []\n', "has no values"),
        ('[grid]\nseed = [1.5]\n', "'seed' takes integers"),
        ('cycles = 0\n', "field 'cycles': Input should be greater than or equal to 1"),
        ('cycels = 2\n', "field 'cycels': unknown setting (did you mean 'cycles'?)"),
        ('[random]\nsamples = 4\n"param.x" = { dist = "uniform", low = 2, high = 1 }\n',
         "field 'random.param.x': uniform needs low < high"),
        ('[random]\nsamples = 4\n"param.x" = { dist = "normal", mean = 2 }\n',
         "field 'random.param.x': dist 'normal' needs std"),
        ('[random]\nsamples = 4\n"param.x" = { dist = "gauss", mean = 2, std = 1 }\n', "field 'random.param.x.dist'"),
        ('[random]\nsamples = 4\n"param.x" = 3\n', "field 'random.param.x': a random axis is a table"),
        ('[random]\nsamples = 0\n', "field 'random.samples'"),
        ('[random]\nsamples = 2\nmachine = { dist = "uniform", low = 0, high = 1 }\n',
         "field 'random.machine': the axis 'machine' takes dist = \"choice\""),
        ('[grid]\nmachine = ["toy"]\n[random]\nsamples = 2\nmachine = { dist = "choice", values = ["toy"] }\n',
         "in both [grid] and [random]"),
    ],
)
def test_bad_plans_name_the_file_and_the_key(body, needle):
    with pytest.raises(ConfigError) as err:
        parse_plan(plan_text(body), "study.toml")
    text = str(err.value)
    assert text.startswith("study.toml: error: ")
    assert needle in text


def test_toml_syntax_error_has_line_and_column(tmp_path):
    from ruledsl.studies.sweep import load_plan

    p = tmp_path / "bad.toml"
    p.write_text('plant = "lumped"\n[grid]\nmachine = ["a" "b"]\ncycles = 1\n')
    with pytest.raises(ConfigError) as err:
        load_plan(p)
    assert (err.value.line, err.value.column) == (3, 16)
    # line, column and reason, but no text of a file that is not TOML (it could be anything)
    assert str(err.value) == f"{p}:3:16: error: invalid TOML: Unclosed array"
    p.write_text('plant = "lumped"\n[grid]\nmachine = ["a", \n')
    with pytest.raises(ConfigError) as err:
        load_plan(p)
    assert err.value.line == 3
    with pytest.raises(ConfigError, match="cannot read plan"):
        load_plan(tmp_path / "missing.toml")


def test_summary_columns_flatten_tables_and_keep_sweep_columns_free():
    cols = summary_columns(
        {"cycle_time_s": 30.0, "cycles": [{}, {}], "operability": {"lift": {"dose": 1.5, "reversals": 3}},
         "machine": "medium", "wall_time_s": 2.0, "sets": {"a": "1"}},
        ["machine"],
    )
    assert cols == {"cycle_time_s": 30.0, "n_cycles": 2, "operability.lift.dose": 1.5,
                    "operability.lift.reversals": 3, "summary.machine": "medium", "summary.wall_time_s": 2.0}


# ------------------------------------------------------------------------------------------------
# Running


PLAN = """
    [grid]
    machine = ["toy", "toy-heavy"]
    "param.push" = [0.5, 1.0]
    "set.site.goal_m" = [2.0, 8.0]
"""


def sweep(tmp_path, body=PLAN, workers=2, **kw):
    plan = parse_plan(plan_text(body), str(tmp_path / "plan.toml"))
    rules = write_rules(tmp_path)
    with local_pool(workers) as handle:
        rep = run_sweep(plan, str(rules), tmp_path / "out", handle, **kw)
    return plan, rep


def test_sweep_table_holds_every_run_with_hand_checked_kpis(tmp_path):
    plan, rep = sweep(tmp_path)
    assert (rep.total, rep.ran, rep.failed, rep.skipped) == (8, 8, 0, 0)
    df = pd.read_parquet(tmp_path / "out" / "results.parquet")
    assert list(df.columns[:8]) == ["run_id", "machine", "param.push", "set.site.goal_m",
                                    "status", "error", "wall_time_s", "worker"]
    assert list(df["run_id"]) == [p.run_id for p in expand(plan)]
    assert (df["status"] == "ok").all() and df["error"].isna().all()
    for row in df.to_dict("records"):
        mass = 2000.0 if row["machine"] == "toy-heavy" else 1000.0
        t, work = hand_cycle(mass, 2000.0, row["set.site.goal_m"], row["param.push"])
        # The way out ends up to a step late, which the way back carries (2 + sqrt 2) times, and the
        # way back ends up to one more step late.
        assert t <= row["cycle_time_s"] <= t + (3 + math.sqrt(2)) * H
        assert row["energy_kJ"] * 1e3 == pytest.approx(work, rel=0.03)
        assert row["fuel_g"] == pytest.approx(row["energy_kJ"] * 1e3 / (ETA * LHV) * 1e3, rel=1e-12)
        assert row["params.push"] == row["param.push"]  # the runner used the axis value
        summary = json.loads((tmp_path / "out" / "runs" / row["run_id"] / "summary.json").read_text())
        assert summary["cycle_time_s"] == row["cycle_time_s"] and summary["machine"] == row["machine"]
    # operability measures travel into the table
    assert {"operability.dose.throttle", "operability.reversals.brake"} <= set(df.columns)
    # the plant is built once per worker process and reused for every run there
    assert (df["plant_builds"] == 1).all()
    assert df["worker"].nunique() <= 2
    assert not (tmp_path / "out" / "runs" / df["run_id"][0] / "timeseries.parquet").exists()


def test_keep_timeseries_keeps_them(tmp_path):
    sweep(tmp_path, '[grid]\n"param.push" = [1.0]\n', workers=1, keep_timeseries=True)
    (run,) = (tmp_path / "out" / "runs").iterdir()
    ts = pd.read_parquet(run / "timeseries.parquet")
    assert len(ts) > 10 and "power" in ts


def test_a_failing_run_records_its_error_and_the_sweep_goes_on(tmp_path):
    body = '[grid]\n"set.machine.raise_at_s" = [0.5, 100.0]\n"set.machine.fail_at_s" = [1.0, 100.0]\n'
    _, rep = sweep(tmp_path, body)
    df = pd.read_parquet(tmp_path / "out" / "results.parquet")
    df = df.set_index(["set.machine.raise_at_s", "set.machine.fail_at_s"])
    assert rep.ran == 4 and rep.failed == 3
    assert df.loc[(100.0, 100.0), "status"] == "ok"
    assert df.loc[(100.0, 1.0), "status"] == "failed"  # ran and failed: the summary says why
    assert "the toy was told to fail at 1.0 s" in df.loc[(100.0, 1.0), "error"]
    for fail in (1.0, 100.0):  # the plant raised: recorded, the sweep went on
        assert df.loc[(0.5, fail), "status"] == "failed"
        assert "the toy was told to raise at 0.5 s" in df.loc[(0.5, fail), "error"]
    assert df["wall_time_s"].notna().all() and df["worker"].notna().all()


def test_a_bad_machine_is_a_failed_run_with_the_config_error(tmp_path):
    sweep(tmp_path, '[grid]\nmachine = ["toy", "no-such-toy"]\n', workers=1)
    df = pd.read_parquet(tmp_path / "out" / "results.parquet").set_index("machine")
    assert df.loc["toy", "status"] == "ok"
    assert "unknown machine 'no-such-toy'" in df.loc["no-such-toy", "error"]


def test_resume_skips_finished_runs_and_a_grown_plan_runs_only_new_points(tmp_path):
    sweep(tmp_path)
    _, again = sweep(tmp_path)
    assert (again.skipped, again.ran) == (8, 0)
    grown = PLAN.replace('"param.push" = [0.5, 1.0]', '"param.push" = [0.5, 0.75, 1.0]')
    _, more = sweep(tmp_path, grown)
    assert (more.total, more.skipped, more.ran) == (12, 8, 4)
    df = pd.read_parquet(tmp_path / "out" / "results.parquet")
    assert len(df) == 12 and (df["status"] == "ok").all()


def test_failed_runs_are_kept_unless_retried(tmp_path):
    body = '[grid]\n"set.machine.fail_at_s" = [0.5, 100.0]\n'
    sweep(tmp_path, body)
    _, rep = sweep(tmp_path, body)
    assert rep.ran == 0
    _, rep = sweep(tmp_path, body, retry_failed=True)
    assert (rep.ran, rep.failed) == (1, 1)


def test_changed_settings_or_rules_refuse_to_mix_results(tmp_path):
    sweep(tmp_path, PLAN)
    with pytest.raises(UsageError, match=r"other fixed settings \(cycles differ\); use another --out, or --overwrite"):
        sweep(tmp_path, "cycles = 2\n" + PLAN)
    with pytest.raises(UsageError, match=r"holds a sweep over other axes \(machine, param.push, set.site.goal_m; "
                                         r"this plan: seed\)"):
        sweep(tmp_path, "[grid]\nseed = [1, 2]\n")
    rules = tmp_path / "toy.rules"
    plan = parse_plan(plan_text(PLAN))
    rules.write_text(rules.read_text().replace("param push = 1.0", "param push = 0.9"))
    with pytest.raises(UsageError, match=r"ruleset_sha256 differ"), local_pool(1) as handle:
        run_sweep(plan, str(rules), tmp_path / "out", handle)
    assert len(pd.read_parquet(tmp_path / "out" / "results.parquet")) == 8  # nothing was touched


def test_a_journal_cut_short_by_a_kill_is_read_up_to_the_cut(tmp_path):
    plan, _ = sweep(tmp_path)
    journal = tmp_path / "out" / "results.jsonl"
    lines = journal.read_text().splitlines(keepends=True)
    journal.write_text("".join(lines[:5]) + lines[5][: len(lines[5]) // 2])
    store = ResultStore(tmp_path / "out", plan, expand(plan), plan.fingerprint(str(tmp_path / "toy.rules")))
    assert len(store.finished()) == 5


def test_progress_line_counts_runs_and_estimates_the_time_left():
    from ruledsl.cli.common import ProgressBar

    p = ProgressBar(enabled=False, width=10)
    assert p.line(2, 0, 10, now=100.0) == "sweep [##--------] 2/10 done, 0 failed, -- left"
    # 3 runs in 30 s since the start: 5 left take 50 s
    assert p.line(5, 1, 10, now=130.0) == "sweep [#####-----] 5/10 done, 1 failed, 0m50s left"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_an_interrupted_sweep_keeps_what_finished_and_resumes(tmp_path, sig):
    rules = write_rules(tmp_path)
    plan_file = tmp_path / "plan.toml"
    # 1 s a run, 2 workers: the 9 runs after the third take >= 4.5 s, time enough to land the kill
    # on a loaded machine (at 0.2 s a run, all 12 finished first there)
    plan_file.write_text(plan_text('[set]\n"machine.slow_reset_s" = 1.0\n[grid]\n'
                                   '"param.push" = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0]\n"set.site.goal_m" = [1.0, 2.0]\n'))
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "ruledsl.cli.main", "sweep", str(rules), "--plan", str(plan_file), "--out", str(out),
           "--workers", "2", "--allow-plant", TOY]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    journal = out / "results.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not journal.exists() or len(journal.read_text().splitlines()) < 3):
        time.sleep(0.05)
    os.killpg(proc.pid, sig)  # the whole group, as a terminal's Ctrl-C (or a kill of the job) does
    _, err = proc.communicate(timeout=30)
    done = len(journal.read_text().splitlines())
    assert 3 <= done < 12
    if sig == signal.SIGINT:  # Ctrl-C writes the table before leaving, and says so
        assert proc.returncode == 130 and b"ruledsl: interrupted" in err
        assert len(pd.read_parquet(out / "results.parquet")) >= 3
    else:
        assert proc.returncode == -signal.SIGKILL
    plan = parse_plan(plan_file.read_text())
    with local_pool(2) as handle:
        rep = run_sweep(plan, str(rules), out, handle)
    assert rep.skipped >= done and rep.skipped + rep.ran == 12 and rep.failed == 0
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == 12 and (df["status"] == "ok").all()


def test_the_sweep_command_runs_resumes_and_reports_plan_errors(tmp_path, capsys):
    from ruledsl.cli.main import main

    rules = write_rules(tmp_path)
    plan = tmp_path / "plan.toml"
    plan.write_text(plan_text('[grid]\n"param.push" = [0.5, 1.0]\n"set.machine.fail_at_s" = [0.2, 100.0]\n'))
    args = ["sweep", str(rules), "--plan", str(plan), "--out", str(tmp_path / "o"), "--workers", "1", "--quiet",
            "--allow-plant", TOY]
    assert main(args) == 0  # failed runs are results, not a failed sweep
    out = capsys.readouterr().out
    assert "4 runs: 0 already done, 4 run now (2 failed)" in out and "the toy was told to fail" in out
    assert main([*args, "--retry-failed"]) == 0
    assert "4 runs: 2 already done, 2 run now (2 failed)" in capsys.readouterr().out
    assert main([*args, "--restart"]) == 0
    assert "4 runs: 0 already done, 4 run now" in capsys.readouterr().out
    plan.write_text(plan_text('[grid]\n"prm.push" = [0.5]\n'))
    assert main(args) == 1
    assert f"{plan}: error: field 'grid.prm.push': unknown axis" in capsys.readouterr().err
    assert main([*args, "--workers", "0"]) == 2


def test_a_run_that_kills_its_worker_is_no_result_and_the_others_finish(tmp_path):
    # four runs make their worker process exit on the spot; the pool is rebuilt, the runs that were
    # in flight with them rerun one at a time, and the culprits are singled out: a dead worker is
    # the environment's failure, not a result of the run, so they are not recorded (a resume retries them)
    body = ('[grid]\n"set.machine.exit_at_s" = [0.2, 100.0, 0.3]\n"param.push" = [0.5, 1.0]\n'
            '"set.site.goal_m" = [1.0]\n')
    plan, rep = sweep(tmp_path, body)
    assert (rep.ran, rep.failed, len(rep.errors)) == (2, 0, 4)  # exit_at_s 0.2 and 0.3, each with both pushes
    culprits = {p.run_id for p in expand(plan) if p.values["set.machine.exit_at_s"] < 1}
    assert {rid for rid, _ in rep.errors} == culprits
    assert all("the worker process died while running it" in err for _, err in rep.errors)
    df = pd.read_parquet(tmp_path / "out" / "results.parquet")
    assert sorted(df["set.machine.exit_at_s"]) == [100.0, 100.0] and (df["status"] == "ok").all()


def test_workers_and_scheduler_together_are_a_usage_error(tmp_path, capsys):
    from ruledsl.cli.main import main

    plan = tmp_path / "plan.toml"
    plan.write_text(plan_text("cycles = 1\n"))
    code = main(["sweep", str(write_rules(tmp_path)), "--plan", str(plan), "--out", str(tmp_path / "o"),
                 "--workers", "2", "--scheduler", "tcp://127.0.0.1:9"])
    assert code == 2 and "--workers sizes the local pool" in capsys.readouterr().err


def test_a_misspelt_param_or_a_broken_ruleset_stops_the_sweep_before_any_run(tmp_path, capsys):
    from ruledsl.cli.main import main

    rules = write_rules(tmp_path)
    plan = tmp_path / "plan.toml"
    plan.write_text(plan_text('[grid]\n"param.psuh" = [0.5, 1.0]\n'))
    args = ["sweep", str(rules), "--plan", str(plan), "--out", str(tmp_path / "o"), "--quiet", "--allow-plant", TOY]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "field 'grid.param.psuh': the ruleset has no param 'psuh' (did you mean 'push'?)" in err
    assert not (tmp_path / "o").exists()
    plan.write_text(plan_text('[grid]\n"param.push" = [0.5, 1.0]\n'))
    rules.write_text(rules.read_text().replace("-> back when at_goal", "-> back when at_gaol"))
    assert main(args) == 1
    err = capsys.readouterr().err
    assert f"{rules}:" in err and "at_gaol" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("body", "field"), [
    ('[grid]\n"param.settle" = [0.2, -1]\n', "grid.param.settle"),
    ('[params]\nsettle = -1\n', "params.settle"),
    ('[random]\nsamples = 20\n"param.settle" = { dist = "uniform", low = -1, high = 1 }\n', "random.param.settle"),
])
def test_a_param_value_the_rules_cannot_take_is_a_plan_error_before_any_run(tmp_path, capsys, body, field):
    from ruledsl.cli.main import main

    rules = write_rules(tmp_path)
    rules.write_text(rules.read_text().replace("param push = 1.0\n", "param push = 1.0\nparam settle = 0.1 s\n")
                     .replace("-> back when at_goal", "-> back when at_goal after settle"))
    plan = tmp_path / "plan.toml"
    plan.write_text(plan_text(body))
    out = tmp_path / "o"
    assert main(["sweep", str(rules), "--plan", str(plan), "--out", str(out), "--quiet",
                 "--allow-plant", TOY]) == 1
    err = capsys.readouterr().err
    # the plan file, the field, the value, the checker's reason for it, and where the rules use it
    assert f"{plan}: error: field '{field}' = -" in err
    assert ": 'after' must not be negative (it is -" in err and f"(the rules use it at {rules}:11:32)" in err
    assert not out.exists()


def test_axis_values_reach_the_run_as_typed(tmp_path):
    # strings go to --set as TOML strings, numbers as numbers, params as given; the summary shows
    # what the run used
    body = '[grid]\n"set.machine.name" = ["cart-a", "true"]\n"set.machine.mass_kg" = [1500]\n"param.push" = [0.25]\n'
    sweep(tmp_path, body, workers=1)
    df = pd.read_parquet(tmp_path / "out" / "results.parquet")
    assert df["machine"].tolist() == ["cart-a", "true"]  # "true" stayed a string, not a TOML boolean
    assert (df["params.push"] == 0.25).all()
    t, _ = hand_cycle(1500.0, 2000.0, 5.0, 0.25)
    assert ((df["cycle_time_s"] >= t) & (df["cycle_time_s"] <= t + (3 + math.sqrt(2)) * H)).all()


def test_a_column_of_mixed_types_is_written_as_text(tmp_path):
    plan = parse_plan(plan_text('[grid]\n"set.machine.name" = ["a", 2]\n'))
    pts = expand(plan)
    store = ResultStore(tmp_path, plan, pts, plan.fingerprint("none.rules"))
    for p, extra in zip(pts, ("x", 3.5)):
        store.add({"run_id": p.run_id, "set.machine.name": p.values["set.machine.name"], "status": "ok",
                   "error": None, "wall_time_s": 1.0, "worker": "w", "note": extra})
    store.flush()
    df = pd.read_parquet(tmp_path / "results.parquet")
    assert df["set.machine.name"].tolist() == ["a", "2"] and df["note"].tolist() == ["x", "3.5"]
    assert df["wall_time_s"].tolist() == [1.0, 1.0]


def test_a_worker_uses_its_shipped_copy_only_where_its_own_file_is_missing_or_different(tmp_path):
    from dataclasses import replace

    from ruledsl.studies.executors import _localise, file_digest, shared_path
    from ruledsl.studies.sweep import make_tasks

    rules = write_rules(tmp_path)
    plan = parse_plan(plan_text("cycles = 1\n"))
    (task,) = make_tasks(plan, expand(plan), str(rules), tmp_path / "out")
    digest = file_digest(rules)
    copy = Path(shared_path(digest, str(rules)))
    copy.parent.mkdir(parents=True, exist_ok=True)
    copy.write_bytes(rules.read_bytes())
    task = replace(task, shared={str(rules): digest})
    assert _localise(task).spec.ruleset == str(rules)  # the worker's own file is the same: use it
    rules.write_text(rules.read_text() + "\n# edited on the worker's disk\n")
    assert _localise(task).spec.ruleset == str(copy)  # different here: the client's version wins
    rules.unlink()
    assert _localise(task).spec.ruleset == str(copy)  # missing here


def test_dry_run_lists_the_runs_and_what_is_already_done(tmp_path, capsys):
    from ruledsl.cli.main import main

    rules = write_rules(tmp_path)
    plan = tmp_path / "plan.toml"
    plan.write_text(plan_text('[grid]\n"param.push" = [0.5, 1.0]\n'))
    args = ["sweep", str(rules), "--plan", str(plan), "--out", str(tmp_path / "o"), "--quiet", "--allow-plant", TOY]
    assert main([*args, "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "2 runs over param.push; 0 already in" in out and "param.push=0.5" in out
    assert not (tmp_path / "o").exists()
    assert main(args) == 0
    plan.write_text(plan_text('[grid]\n"param.push" = [0.5, 0.75, 1.0]\n'))
    capsys.readouterr()
    assert main([*args, "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "3 runs over param.push; 2 already in" in out and "1 to run" in out and "param.push=0.75" in out


def test_runs_in_threads_of_one_process_match_one_thread_bit_for_bit(tmp_path):
    # a Dask worker with --nthreads 2 runs two tasks at once in one process: each thread must have
    # its own plant (and compiled rules), or two runs would step one plant together (runs long
    # enough to overlap: with one plant shared by the threads, the numbers here come out different)
    from concurrent.futures import ThreadPoolExecutor

    from ruledsl.studies.executors import ExecutorHandle

    plan = parse_plan(plan_text(PLAN.replace("[2.0, 8.0]", "[60.0, 100.0]")))
    rules = write_rules(tmp_path)
    for n in (1, 2):
        with ThreadPoolExecutor(n) as pool:
            rep = run_sweep(plan, str(rules), tmp_path / f"t{n}", ExecutorHandle(pool, n, f"{n} threads"))
        assert (rep.ran, rep.failed) == (8, 0), rep.failures
    a = pd.read_parquet(tmp_path / "t1" / "results.parquet")
    b = pd.read_parquet(tmp_path / "t2" / "results.parquet")
    for col in ("run_id", "cycle_time_s", "energy_kJ", "fuel_g", "operability.dose.throttle"):
        assert a[col].tolist() == b[col].tolist(), col


def test_a_plan_that_is_not_a_regular_file_is_not_read(tmp_path):
    from ruledsl.studies.sweep import load_plan

    with pytest.raises(ConfigError, match="not a regular file"):
        load_plan("/dev/null")  # (and /dev/zero, or a pipe, would be read forever)
    big = tmp_path / "big.toml"
    big.write_text("# padding\n" * 110_000)
    with pytest.raises(ConfigError, match="over 1048576 bytes"):
        load_plan(big)


@pytest.mark.parametrize("plant", ["this:s", "json:loads"])
def test_a_plan_names_only_registered_plants_unless_the_command_line_allows_one(tmp_path, capsys, plant):
    from ruledsl.cli.main import main

    mod = plant.partition(":")[0]
    sys.modules.pop(mod, None)
    rules = write_rules(tmp_path)
    plan = tmp_path / "plan.toml"
    plan.write_text(f'plant = "{plant}"\n')
    args = ["sweep", str(rules), "--plan", str(plan), "--out", str(tmp_path / "o"), "--quiet"]
    assert main(args) == 1
    cap = capsys.readouterr()
    assert cap.err.startswith(f"{plan}: error: field 'plant': {plant!r} is not a registered plant")
    assert f"--allow-plant {plant}" in cap.err and "Traceback" not in cap.err
    assert mod not in sys.modules and "Beautiful is better" not in cap.out  # nothing was imported
    assert not (tmp_path / "o").exists()
    # allowed, it is imported, and found to be no plant: a clear error still
    assert main([*args, "--allow-plant", plant]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"{plan}: error: field 'plant': ") and "Traceback" not in err
    assert "not a plant" in err or f"cannot build plant {plant!r}" in err
    sys.modules.pop(mod, None)
    plan.write_text('plant = "lumpd"\n')
    assert main(args) == 1
    assert "field 'plant': unknown plant 'lumpd' (did you mean 'lumped'?)" in capsys.readouterr().err
