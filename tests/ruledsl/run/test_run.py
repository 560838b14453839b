"""The runner against a toy plant and a scripted operator (tests/toyplant.py).

Hand numbers: the fake operator spends 1.0 s in 'go' and 0.5 s in 'back', so at 50 Hz a cycle is
75 steps = 1.5 s; it asks for throttle 1.5, which the runner must clamp to 1.0.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ruledsl.errors import ConfigError, PlantError, RunError, UsageError
from ruledsl.run.loop import RunInterrupted, RunSpec, run
from ruledsl.run.record import atomic_write, write_json
from tests.toyplant import FakeRuleset, ToyMachine, ToyPlant

TOY = "tests.toyplant:ToyPlant"


def go(tmp_path: Path | None, compiled=None, **kw):
    spec = RunSpec(ruleset="toy.rules", plant=TOY, out=tmp_path, **kw)
    return run(spec, compiled=compiled or FakeRuleset())


def frame(tmp_path: Path) -> pd.DataFrame:
    return pd.read_parquet(tmp_path / "timeseries.parquet")


def summary_file(tmp_path: Path) -> dict:
    return json.loads((tmp_path / "summary.json").read_text())


def test_grid_is_exact_integer_grid(tmp_path):
    s = go(tmp_path, cycles=3, rate=30.0)
    df = frame(tmp_path)
    n = len(df)
    assert np.array_equal(df["t"].to_numpy(), np.arange(n) / 30.0)  # bit for bit, not accumulated
    # 1.0 s + 0.5 s at 30 Hz: 45 steps per cycle
    assert n == 3 * 45
    assert s["simulated_time_s"] == 135 / 30.0


def test_plant_sees_one_step_per_row_and_substeps_when_rate_is_low(tmp_path):
    plant = ToyPlant(max_step=0.02)
    spec = RunSpec(ruleset="toy.rules", out=None, rate=20.0, cycles=1)  # h = 0.05 > max_step
    run(spec, plant=plant, compiled=FakeRuleset())
    assert set(plant.steps) == {0.05 / 3}  # ceil(0.05 / 0.02) = 3 equal sub-steps
    assert len(plant.steps) == 3 * 30  # 1.5 s at 20 Hz = 30 operator steps


def test_columns_in_spec_order_and_lets(tmp_path):
    go(tmp_path)
    cols = list(frame(tmp_path).columns)
    assert cols[:3] == ["t", "phase", "cycle"]
    assert cols[3:7] == ["throttle", "brake", "lever", "gear"]
    assert cols[7:12] == ["position", "speed", "lever_pos", "power", "fuel_rate"]
    assert cols[12:] == ["op.time_in_phase", "op.seen_position"]


def test_outputs_are_clamped_and_recorded_with_the_observation_they_answer(tmp_path):
    go(tmp_path)
    df = frame(tmp_path)
    go_rows = df[df["phase"] == "go"]
    assert (go_rows["throttle"] == 1.0).all()  # asked 1.5
    assert set(df["gear"]) == {"F", "R"}
    # op.seen_position is what the operator read: the observation recorded in the same row
    assert np.array_equal(df["op.seen_position"].to_numpy(), df["position"].to_numpy())
    # Euler by hand for the first rows: v1 = h*2*1.0 = 0.04, x2 = x1 + v1*h
    assert df["speed"].iloc[1] == pytest.approx(0.04, abs=1e-15)
    assert df["position"].iloc[2] == pytest.approx(0.04 * 0.02, abs=1e-15)


def test_cycles_counting_and_phase_durations(tmp_path):
    s = go(tmp_path, cycles=3)
    assert s["completed"] is True and s["failure"] is None
    assert s["cycles_completed"] == 3
    assert [c["cycle"] for c in s["cycles"]] == [1, 2, 3]
    for i, c in enumerate(s["cycles"]):
        assert c["completed"] is True
        assert c["cycle_time_s"] == 1.5
        assert c["start_s"] == 1.5 * i
        assert c["phase_durations_s"] == {"go": 1.0, "back": 0.5}
        assert c["rows"] == 75 and c["cycle_numbers"] == [i + 1]  # the KPI saw exactly its rows
    df = frame(tmp_path)
    assert list(df["cycle"].value_counts().sort_index()) == [75, 75, 75]
    assert s["cycle_time_s"] == 1.5
    assert s["phase_durations_s"] == {"go": 1.0, "back": 0.5}
    # top level: mean of the plant's KPIs over the cycles
    assert s["fuel_g"] == pytest.approx(sum(c["fuel_g"] for c in s["cycles"]) / 3)
    assert s["payload_kg"] is None  # None in every cycle stays None, the key is kept
    assert [c["first_t_s"] for c in s["cycles"]] == [0.0, 1.5, 3.0]
    assert "first_t_s" not in s  # the KPI function said: no mean of this one
    assert s["steps_per_s"] == 50 and type(s["steps_per_s"]) is int  # a setting of the run: not a mean
    assert type(json.loads((tmp_path / "summary.json").read_text())["steps_per_s"]) is int


def test_final_phase_ends_the_run(tmp_path):
    rules = FakeRuleset(phases=(("go", 1.0), ("back", 0.5)), final="stop")
    s = go(tmp_path, compiled=rules, cycles=5)
    assert s["completed"] is True
    assert "final phase 'stop'" in s["stop_reason"]
    assert s["cycles_completed"] == 1
    assert s["cycles"][0]["cycle_time_s"] == 1.5


def test_stuck_phase_fails_with_reason_and_keeps_rows(tmp_path):
    rules = FakeRuleset(phases=(("go", 1.0), ("back", None)))
    s = go(tmp_path, compiled=rules, phase_time_limit=2.0, cycles=1)
    assert s["completed"] is False
    assert s["failure"] == "operator stuck in phase 'back' for 2 s"
    df = frame(tmp_path)
    assert len(df) == 50 + 100  # 1 s of go, then 2 s of back
    assert summary_file(tmp_path)["completed"] is False
    assert s["cycles"][0]["completed"] is False
    assert s["cycles_completed"] == 0 and s["cycle_time_s"] is None


SELF_TRANSITION = """\
ruleset "restart"
throttle = 0
brake = 0
lever = 0
gear = N
phase go initial:
    gear = F
    throttle = 1
    let since_entry = time_in_phase
    -> back when position > 4 m
    -> go after 1 s
phase back:
    -> go after 0.5 s
"""


def test_a_phase_that_re_enters_itself_is_not_stuck(tmp_path):
    """A taken transition of a phase to itself is an entry: it resets the phase and its stuck clock."""
    import ruledsl
    from tests.toyplant import toy_spec

    compiled = ruledsl.load(SELF_TRANSITION, plant=toy_spec())
    # with full throttle the cart (a = 2 m/s^2 - 0.5/s * v) passes 4 m after about 2.4 s, in a
    # phase it re-enters every second; limited to 2 s, only a fresh clock at each entry lets it through
    s = go(tmp_path, compiled=compiled, phase_time_limit=2.0, cycles=1)
    assert s["completed"] is True, s["failure"]
    df = frame(tmp_path)
    in_go = df[df["phase"] == "go"]
    # time_in_phase restarts at each self-entry: 0 at t = 0, 1 and 2 s
    restarts = in_go["t"][in_go["op.since_entry"] == 0.0].tolist()
    assert restarts == [0.0, 1.0, 2.0]
    assert in_go["op.since_entry"].max() < 1.0
    # re-entering the initial phase from itself restarts the phase, not the cycle
    assert s["cycles_completed"] == 1 and len(s["cycles"]) == 1
    assert s["cycles"][0]["phase_durations_s"]["go"] > 2.0


def test_total_time_limit(tmp_path):
    rules = FakeRuleset(phases=(("go", 10.0), ("back", 10.0)))
    s = go(tmp_path, compiled=rules, cycles=1, cycle_time_limit=3.0)
    assert s["completed"] is False
    assert s["failure"].startswith("time limit")
    assert len(frame(tmp_path)) == 150


def test_plant_failure_writes_what_it_has(tmp_path):
    s = go(tmp_path, cycles=2, plant_options={"fail_at": 2.0})
    assert s["completed"] is False
    assert "plant failed at t = 2.000 s: toy machine tipped over" == s["failure"]
    df = frame(tmp_path)
    assert df["t"].iloc[-1] == 2.0  # the failed observation is the last row
    assert len(df) == 101
    assert [c["completed"] for c in s["cycles"]] == [True, False]
    assert s["cycles_completed"] == 1


def test_nan_from_plant_fails(tmp_path):
    s = go(tmp_path, plant_options={"nan_at": 0.5})
    assert s["completed"] is False
    assert "non-finite" in s["failure"] and "speed" in s["failure"]
    df = frame(tmp_path)
    assert math.isnan(df["speed"].iloc[-1])
    assert summary_file(tmp_path)["failure"] == s["failure"]


def test_nan_from_operator_fails(tmp_path):
    s = go(tmp_path, compiled=FakeRuleset(nan_at=0.3))
    assert s["completed"] is False
    assert "operator output 'throttle' is NaN" in s["failure"]
    assert len(frame(tmp_path)) == 15


def test_exception_in_plant_is_a_failed_run_with_traceback(tmp_path):
    s = go(tmp_path, plant_options={"raise_at": 0.2})
    assert s["completed"] is False
    assert s["failure"].startswith("RuntimeError at t = 0.200 s: toy plant blew up")
    assert "Traceback" in s["failure_traceback"]
    assert len(frame(tmp_path)) == 11


def test_terminated_plant_ends_run_normally(tmp_path):
    s = go(tmp_path, cycles=3, plant_options={"terminate_at": 2.0})
    assert s["completed"] is True and s["failure"] is None
    assert s["stop_reason"].startswith("plant terminated at t = 2.000 s")
    assert s["cycles_completed"] == 1


def test_interrupt_writes_files_and_raises(tmp_path):
    with pytest.raises(RunInterrupted) as info:
        go(tmp_path, cycles=2, plant_options={"interrupt_at": 1.0})
    assert isinstance(info.value, KeyboardInterrupt)
    s = summary_file(tmp_path)
    assert s["completed"] is False and s["failure"] == "interrupted"
    assert info.value.summary["failure"] == "interrupted"
    assert len(frame(tmp_path)) == 51  # rows 0..50; the step from t = 1.0 was interrupted
    assert "figures" not in s  # no figures after Ctrl-C
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]


def test_summary_keys_and_extras(tmp_path):
    s = go(tmp_path, cycles=2, seed=7, params={"push": "0.8", "band": "10"}, plant_options={"animate": True})
    for key in ("completed", "failure", "ruleset", "plant", "machine", "cycles", "simulated_time_s",
                "wall_time_s", "site", "seed", "rate_hz", "params", "sets", "ruledsl_version",
                "operability", "cycle_time_s", "phase_durations_s"):
        assert key in s, key
    assert s["plant"] == "toy" and s["machine"] == "toy" and s["site"] == "toy-site"
    assert s["seed"] == 7 and s["rate_hz"] == 50.0
    assert s["params"] == {"push": 0.8, "band": pytest.approx(math.radians(10))}  # 10 in deg, as written
    assert set(s["operability"]["dose"]) == {"throttle", "brake", "lever"}  # gear is discrete
    assert s["figures"] == ["toy.png"] and s["artifacts"] == ["toy-artifact.txt"]
    assert (tmp_path / "toy-artifact.txt").read_text() == "animate=True\n"
    on_disk = summary_file(tmp_path)
    assert on_disk["figures"] == ["toy.png"]
    cfg = json.loads((tmp_path / "config.json").read_text())
    assert cfg["run"]["seed"] == 7 and cfg["machine"]["name"] == "toy"


def test_operability_in_summary_matches_hand_numbers(tmp_path):
    s = go(tmp_path, cycles=1)
    # lever: +1 for 50 rows then -1 for 25 rows: one jump of 2 in one step of 0.02 s
    # dose = ((2 / 0.02)^4 * 0.02)^(1/4) = 100 * 0.02^(1/4); a single move down is no reversal
    assert s["operability"]["dose"]["lever"] == pytest.approx(100 * 0.02**0.25)
    assert s["operability"]["reversals"]["lever"] == 0
    s2 = go(None, cycles=2)
    assert s2["operability"]["reversals"]["lever"] == 2  # +1 -> -1 (first move), -> +1, -> -1


def test_figure_failure_keeps_data(tmp_path):
    plant = ToyPlant()
    # the runner builds the machine from the spec's model (the toy has no config loader)
    class FailingFigureMachine(ToyMachine):
        figure_fails: bool = True

    plant.spec = dataclasses.replace(plant.spec, machine_model=FailingFigureMachine)
    s = run(RunSpec(ruleset="toy.rules", out=tmp_path), plant=plant, compiled=FakeRuleset())
    assert s["completed"] is True
    assert s["figure_error"] == "ValueError: toy figure failed on purpose"
    assert summary_file(tmp_path)["figure_error"] == s["figure_error"]
    assert len(frame(tmp_path)) == 75


def test_no_out_writes_nothing_and_plant_is_reused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    plant = ToyPlant()
    rules = FakeRuleset()
    a = run(RunSpec(ruleset="toy.rules", out=None), plant=plant, compiled=rules)
    b = run(RunSpec(ruleset="toy.rules", out=None), plant=plant, compiled=rules)
    assert plant.resets == 2 and not plant._closed  # reused, not closed
    assert os.listdir(tmp_path) == []
    assert a["cycles"] == b["cycles"]  # deterministic


def test_deterministic_files(tmp_path):
    go(tmp_path / "a", cycles=2)
    go(tmp_path / "b", cycles=2)
    assert frame(tmp_path / "a").equals(frame(tmp_path / "b"))
    assert (tmp_path / "a" / "timeseries.parquet").read_bytes() == (tmp_path / "b" / "timeseries.parquet").read_bytes()


def test_progress_reports(tmp_path):
    seen = []
    run(RunSpec(ruleset="toy.rules", plant=TOY, out=None, cycles=2), progress=seen.append, compiled=FakeRuleset())
    assert seen[-1]["done"] is True
    ts = [i["t"] for i in seen[:-1]]
    assert ts == sorted(ts) and ts[0] == 0.0
    assert {i["cycle"] for i in seen[:-1]} == {1, 2}


def test_errors_before_the_run_raise_and_write_nothing(tmp_path):
    with pytest.raises(ConfigError, match="no param 'psuh'.*did you mean 'push'"):
        go(tmp_path, params={"psuh": "1"})
    with pytest.raises(UsageError, match="dimension"):
        go(tmp_path, params={"band": "3 s"})
    with pytest.raises(UsageError, match="cycles"):
        go(tmp_path, cycles=0)
    with pytest.raises(UsageError, match="rate"):
        go(tmp_path, rate=-5)
    with pytest.raises(ConfigError, match="no config_loader"):
        go(tmp_path, machine="medium")
    with pytest.raises(PlantError, match="unknown plant"):
        run(RunSpec(ruleset="toy.rules", plant="no-such-plant"), compiled=FakeRuleset())
    with pytest.raises(ConfigError, match="ruleset file not found"):
        run(RunSpec(ruleset=tmp_path / "missing.rules", plant=TOY))
    assert not (tmp_path / "summary.json").exists()


def test_atomic_write_keeps_old_file_on_error(tmp_path):
    target = tmp_path / "summary.json"
    write_json(target, {"a": 1})

    def half(tmp: Path) -> None:
        tmp.write_text('{"a": ')
        raise OSError("disk full")

    with pytest.raises(OSError):
        atomic_write(target, half)
    assert json.loads(target.read_text()) == {"a": 1}
    assert os.listdir(tmp_path) == ["summary.json"]  # no temp file left behind


def test_write_json_makes_nan_null(tmp_path):
    p = write_json(tmp_path / "x.json", {"a": float("nan"), "b": np.float64(2.5), "c": (1, np.int64(2))})
    assert json.loads(p.read_text()) == {"a": None, "b": 2.5, "c": [1, 2]}


def test_ctrl_c_while_writing_waits_for_the_data(tmp_path, monkeypatch):
    import signal

    import ruledsl.run.loop as run_mod

    real = run_mod.write_parquet

    def interrupted_write(path, df, *units):
        os.kill(os.getpid(), signal.SIGINT)  # arrives mid-write: must be held until the files exist
        return real(path, df, *units)

    monkeypatch.setattr(run_mod, "write_parquet", interrupted_write)
    with pytest.raises(RunInterrupted) as info:
        go(tmp_path, cycles=1)
    assert info.value.summary["completed"] is True  # the run itself had finished
    assert len(frame(tmp_path)) == 75 and summary_file(tmp_path)["completed"] is True
    assert "figures" not in summary_file(tmp_path)  # no figures after Ctrl-C


def test_ctrl_c_while_drawing_keeps_data_and_says_so(tmp_path, monkeypatch):
    import tests.toyplant as toy

    def slow_figures(df, summary, out_dir, *, machine, site):
        raise KeyboardInterrupt

    monkeypatch.setattr(toy, "toy_figures", slow_figures)
    with pytest.raises(RunInterrupted):
        go(tmp_path)
    s = summary_file(tmp_path)
    assert s["figure_error"] == "interrupted" and s["completed"] is True
    assert len(frame(tmp_path)) == 75


def test_unusable_out_dir_fails_before_simulating(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    plant = ToyPlant()
    with pytest.raises(RunError, match="cannot create the output directory"):
        run(RunSpec(ruleset="toy.rules", out=blocker / "sub"), plant=plant, compiled=FakeRuleset())
    assert plant.resets == 0  # nothing was simulated


def test_toy_plant_honours_the_plant_interface():
    from ruledsl.plant.conformance import check_plant

    done = check_plant(ToyPlant)
    assert any("bitwise determinism" in d for d in done)


def test_a_machine_or_site_not_named_is_the_specs_default():
    """The runner hands the config loader the spec's default_machine / default_site (a name or a
    function returning it) when none is named; a named one wins; no default leaves it to the loader."""
    from ruledsl.run.setup import load_configs
    from tests.studies_toy import SPEC

    spec = dataclasses.replace(SPEC, default_machine="toy-heavy", default_site=lambda: "long-track")
    machine, site = load_configs(spec, None, None, {})
    assert (machine.name, machine.mass_kg, site.name, site.goal_m) == ("toy-heavy", 2000.0, "long-track", 20.0)
    machine, site = load_configs(spec, "toy", "track", {"mass_kg": "3"})
    assert (machine.name, machine.mass_kg, site.name, site.goal_m) == ("toy", 3.0, "track", 5.0)
    machine, _ = load_configs(SPEC, None, None, {})
    assert machine == SPEC.model("machine")()  # the toy loader's own default for None
