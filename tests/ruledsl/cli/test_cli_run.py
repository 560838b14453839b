"""`ruledsl run` end to end: a real rule file through the language, the toy plant and the lumped plant."""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import pandas as pd
import pytest

import ruledsl
from plants.machine import Machine, Site
from ruledsl.cli.common import ProgressBar, parse_assignments
from ruledsl.cli.main import main
from ruledsl.cli.run import default_ruleset, result_table, table_kpis
from ruledsl.errors import CheckError, ConfigError, UsageError
from ruledsl.run.loop import RunInterrupted
from ruledsl.run.setup import split_sets
from tests.toyplant import ToyPlant, toy_spec

TOY = "tests.toyplant:ToyPlant"

TOY_RULES = """\
ruleset "toy"

param push = 0.8
param back_time = 0.5 s

throttle = 0
brake = 0
lever = 0

phase go initial:
    gear = F
    throttle = push
    lever = 1
    -> back after 1 s

phase back:
    gear = R
    throttle = 0.3
    lever = -1
    -> go after back_time
"""

LOADER_RULES = """\
ruleset "idle loader"

param idle = 0.2

throttle = 0
brake = 0
steer = 0
lift = 0
tilt = 0

phase wait initial:
    gear = N
    throttle = idle
    -> rev after 1 s

phase rev:
    gear = N
    throttle = 0.5 ramp 2/s
    -> wait after 1 s
"""


@pytest.fixture
def toy_rules(tmp_path: Path) -> Path:
    p = tmp_path / "toy.rules"
    p.write_text(TOY_RULES)
    return p


def read(out: Path) -> tuple[dict, pd.DataFrame]:
    return json.loads((out / "summary.json").read_text()), pd.read_parquet(out / "timeseries.parquet")


def test_run_toy_rules_through_the_language(toy_rules, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["run", str(toy_rules), "--plant", TOY, "--allow-plant", TOY, "--cycles", "2", "--out", str(out),
               "--param", "back_time=1", "--param", "push=0.5"])
    assert rc == 0
    s, df = read(out)
    assert s["completed"] and s["cycles_completed"] == 2
    assert s["params"] == {"push": 0.5, "back_time": 1.0}
    assert [c["cycle_time_s"] for c in s["cycles"]] == [2.0, 2.0]  # 1 s go + 1 s back (the --param)
    assert set(df.loc[df["phase"] == "go", "throttle"]) == {0.5}
    text = capsys.readouterr().out
    assert "completed: 2 cycle(s) done" in text and f"output: {out}" in text



class SloppyPlant(ToyPlant):
    """The toy plant, except that it ignores an input it does not know instead of refusing it."""

    def step(self, inputs, h):
        return super().step({k: v for k, v in inputs.items() if k != "no_such_input"}, h)


SLOPPY = "tests.ruledsl.cli.test_cli_run:SloppyPlant"


def test_check_plant_runs_the_conformance_suite_before_the_run(toy_rules, tmp_path, capsys):
    out = tmp_path / "ok"
    assert main(["run", str(toy_rules), "--plant", TOY, "--allow-plant", TOY, "--out", str(out), "--check-plant",
                 "--no-figures"]) == 0
    assert "--check-plant: plant 'tests.toyplant:ToyPlant' passes the conformance suite (7 checks)" in capsys.readouterr().err
    assert (out / "summary.json").is_file()
    bad = tmp_path / "bad"
    assert main(["run", str(toy_rules), "--plant", SLOPPY, "--allow-plant", SLOPPY, "--out", str(bad), "--check-plant"]) == 1
    err = capsys.readouterr().err
    assert "fails the conformance suite: plant accepted an unknown input" in err and "Traceback" not in err
    assert not bad.exists()  # refused before the run: nothing written
    # without the flag the sloppy plant runs (the runner never hands it an unknown input)
    assert main(["run", str(toy_rules), "--plant", SLOPPY, "--allow-plant", SLOPPY, "--out", str(bad), "--quiet",
                 "--no-figures"]) == 0

def test_run_failure_exits_1(toy_rules, tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["run", str(toy_rules), "--plant", TOY, "--allow-plant", TOY, "--out", str(out), "--phase-limit", "0.5", "--quiet"])
    assert rc == 1
    s, df = read(out)
    assert s["failure"] == "operator stuck in phase 'go' for 0.5 s"
    assert len(df) == 25
    assert capsys.readouterr().out == ""  # --quiet


def test_usage_errors_exit_2(toy_rules, tmp_path, capsys):
    assert main(["run", str(toy_rules), "--plant", TOY, "--allow-plant", TOY, "--out", str(tmp_path / "o"), "--param", "push"]) == 2
    assert "expected NAME=VALUE" in capsys.readouterr().err
    assert main(["run", str(toy_rules), "--plant", TOY, "--allow-plant", TOY, "--out", str(tmp_path / "o"), "--param", "push=fast"]) == 2
    assert not (tmp_path / "o" / "summary.json").exists()


def test_a_param_value_the_file_could_not_hold_exits_2_with_the_checkers_reason(toy_rules, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", str(toy_rules), "--plant", TOY, "--allow-plant", TOY, "--out", str(out), "--param", "back_time=-1"]) == 2
    err = capsys.readouterr().err
    # where the rules use the param (the "-> go after back_time" of line 20), the param, the value
    # as given and the reason
    assert f"{toy_rules}:20:17: error: --param back_time = -1: 'after' must not be negative (it is -1 s)" in err
    assert not (out / "summary.json").exists()
    written = tmp_path / "written.rules"
    written.write_text(TOY_RULES.replace("param back_time = 0.5 s", "param back_time = -1 s"))
    with pytest.raises(CheckError) as checked:  # the same value written in the file: the same reason
        ruledsl.load(written, plant=toy_spec())
    assert f"{written}:20:17: error: 'after' must not be negative (it is -1 s)" in str(checked.value)


@pytest.mark.parametrize(("param", "reason"), [
    ("fill_timeout=-5", "--param fill_timeout = -5: 'after' must not be negative (it is -5 s)"),
    ("settle_time=-1", "--param settle_time = -1: the duration of held must not be negative (it is -1 s)"),
])
def test_the_shipped_ruleset_refuses_negative_durations_from_the_command_line(param, reason, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", "--cycles", "1", "--no-figures", "--out", str(out), "--param", param]) == 2
    err = capsys.readouterr().err
    assert "short_loading_cycle.rules:" in err and reason in err
    assert not (out / "summary.json").exists()


def test_unknown_param_exits_2_with_suggestion(toy_rules, tmp_path, capsys):
    assert main(["run", str(toy_rules), "--plant", TOY, "--allow-plant", TOY, "--out", str(tmp_path / "o"),
                 "--param", "psh=1"]) == 2
    assert "did you mean 'push'" in capsys.readouterr().err


def test_interrupt_exits_130(toy_rules, tmp_path, monkeypatch, capsys):
    import ruledsl.run.loop as run_mod

    def fake_run(spec, progress=None, prepare_out=None):
        raise RunInterrupted({"completed": False, "failure": "interrupted", "cycles": [], "simulated_time_s": 1.0,
                              "wall_time_s": 0.1})

    monkeypatch.setattr(run_mod, "run", fake_run)
    assert main(["run", str(toy_rules), "--plant", TOY, "--allow-plant", TOY, "--out", str(tmp_path / "o")]) == 130
    captured = capsys.readouterr()
    assert "FAILED: interrupted" in captured.out and "interrupted" in captured.err


def test_default_out_dir_is_under_runs(toy_rules, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(toy_rules), "--plant", TOY, "--allow-plant", TOY, "--quiet", "--no-figures"]) == 0
    (run_dir,) = list((tmp_path / "runs").iterdir())
    assert run_dir.name.startswith("toy-tests_toyplant_ToyPlant-")
    s = json.loads((run_dir / "summary.json").read_text())
    assert "figures" not in s


def test_default_ruleset_is_the_shipped_one():
    p = default_ruleset()
    assert p.name == "short_loading_cycle.rules" and p.is_file()


def test_parse_assignments():
    assert parse_assignments(["a=1", " b.c = x y "], "--set") == {"a": "1", "b.c": "x y"}
    for bad in ("a", "=1"):
        with pytest.raises(UsageError):
            parse_assignments([bad], "--set")


def test_progress_bar_only_on_a_tty():
    quiet = io.StringIO()
    bar = ProgressBar(quiet)
    bar({"t": 1.0, "cycle": 1, "cycles": 2, "phase": "go", "wall_s": 0.1})
    assert quiet.getvalue() == ""  # StringIO is no terminal
    tty = io.StringIO()
    bar = ProgressBar(tty, force=True)
    bar({"t": 15.0, "cycle": 1, "cycles": 2, "phase": "fill", "wall_s": 0.5})
    line = tty.getvalue()
    assert line.startswith("\r[") and "cycle 1/2" in line and "fill" in line and "30.0x" in line
    assert line.count("#") == 6  # (0 + 15/30) / 2 of 24 cells
    bar({"done": True})
    assert tty.getvalue().endswith("\r")


def test_the_one_bar_also_counts_a_sweeps_runs_on_a_tty_only():
    quiet = io.StringIO()
    ProgressBar(quiet).runs(1, 0, 2)
    assert quiet.getvalue() == ""  # a CI log or a pipe gets nothing
    tty = io.StringIO()
    bar = ProgressBar(tty, force=True, width=10)
    bar.runs(1, 0, 4)
    bar.runs(4, 1, 4)
    first, last = tty.getvalue().split("\r")[1:]
    assert first.startswith("sweep [##--------] 1/4 done, 0 failed")
    assert last.startswith("sweep [##########] 4/4 done, 1 failed") and last.endswith("\n")
    assert len(last) >= len(first)  # the line is padded over the one before


def test_result_table_truncates_long_runs():
    cycles = [{"cycle": i, "completed": True, "cycle_time_s": 30.0, "fill_time_s": 5.0, "payload_kg": 5400.0,
               "fuel_g": 100.0} for i in range(1, 31)]
    text = result_table({"cycles": cycles, "completed": True, "stop_reason": "30 cycle(s) done",
                         "cycles_completed": 30, "cycle_time_s": 30.0, "simulated_time_s": 900.0, "wall_time_s": 9.0},
                        table_kpis("lumped"))
    assert "... 20 more" in text and "5.40" in text and text.count("\n") < 16


def test_result_table_columns_are_the_plants_headline_kpis():
    """The columns come from the spec: label and unit as the heading, value times scale, its digits."""
    summary = {"cycles": [{"cycle": 1, "completed": True, "cycle_time_s": 31.25, "payload_kg": 5432.0,
                           "fuel_g": 101.26}], "completed": True, "stop_reason": "1 cycle(s) done",
               "cycles_completed": 1}
    header, row = result_table(summary, table_kpis("lumped")).splitlines()[:2]
    assert header.split() == ["cycle", "time", "s", "fill", "s", "payload", "t", "fuel", "g"]
    assert row.split() == ["1", "31.25", "-", "5.43", "101.3"]  # 5432 kg in t, 2 digits; fuel 1 digit
    # a plant without headline KPIs gets the cycle column alone
    assert result_table(summary).splitlines()[0].split() == ["cycle"]


def test_split_sets_routes_to_machine_or_site():
    m, s = split_sets({"engine.inertia_kgm2": "3", "pile.slope_deg": "30", "site.truck.distance_m": "9",
                       "name": "y"}, Machine, Site)
    assert m == {"engine.inertia_kgm2": "3", "name": "y"}  # a field both models have goes to the machine
    assert s == {"pile.slope_deg": "30", "truck.distance_m": "9"}
    _, s = split_sets({"site.name": "z"}, Machine, Site)
    assert s == {"name": "z"}
    m, _ = split_sets({"machine.name": "x"}, Machine, Site)
    assert m == {"name": "x"}
    with pytest.raises(ConfigError, match=r"--set engin\.x: no machine or site field 'engin' \(did you mean 'engine'\?\)"):
        split_sets({"engin.x": "1"}, Machine, Site)


# ---------------------------------------------------------------------------------- lumped plant


@pytest.fixture
def loader_rules(tmp_path: Path) -> Path:
    p = tmp_path / "idle.rules"
    p.write_text(LOADER_RULES)
    return p


def test_lumped_run_with_machine_site_and_set(loader_rules, tmp_path):
    out = tmp_path / "weak"
    rc = main(["run", str(loader_rules), "--machine", "medium-weak-converter", "--set", "engine.inertia_kgm2=3",
               "--set", "pile.slope_deg=30", "--out", str(out), "--no-figures", "--quiet"])
    assert rc == 0
    s, df = read(out)
    assert s["plant"] == "lumped" and s["machine"] == "medium-weak-converter" and s["site"] == "default"
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["machine"]["converter"]["K_scale"] == 1.16
    assert cfg["machine"]["engine"]["inertia_kgm2"] == 3.0
    assert cfg["site"]["pile"]["slope_deg"] == 30.0
    for key in ("cycle_time_s", "fill_time_s", "payload_kg", "fill_factor", "fuel_g", "energy_drivetrain_kJ",
                "energy_hydraulics_kJ", "mean_engine_speed_rpm", "phase_durations_s"):
        assert key in s and key in s["cycles"][0], key
    assert s["cycles"][0]["cycle_time_s"] == 2.0
    # every input, signal and telemetry channel of the wheel-loader contract is a column
    from plants.contract import INPUTS, SIGNALS

    assert list(df.columns[3 : 3 + len(INPUTS) + len(SIGNALS)]) == [i.name for i in INPUTS] + [x.name for x in SIGNALS]
    assert s["fuel_g"] > 0


def test_lumped_bad_machine_file_names_file_and_field(loader_rules, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('extends = "medium"\n[engine]\ninertia_kgm2 = 0\n')
    rc = main(["run", str(loader_rules), "--machine", str(bad), "--out", str(tmp_path / "o"), "--quiet"])
    assert rc == 1
    err = capsys.readouterr().err
    assert f"{bad}:3:1: error: field 'engine.inertia_kgm2': Input should be greater than 0" in err


def test_ruledsl_run_with_no_options(tmp_path, monkeypatch, capsys):
    """The main job: shipped rules, lumped plant, default machine and site, files under runs/."""
    monkeypatch.chdir(tmp_path)
    rc = main(["run"])
    assert rc in (0, 1)  # completed or a failed run that says why; never a crash or a usage error
    (run_dir,) = list((tmp_path / "runs").iterdir())
    assert run_dir.name.startswith("short_loading_cycle-lumped-")
    s, df = read(run_dir)
    assert (s["plant"], s["machine"], s["site"]) == ("lumped", "medium", "default")
    assert s["ruleset"].endswith("short_loading_cycle.rules")
    assert rc == (0 if s["completed"] else 1)
    steps = round(s["simulated_time_s"] * 50)
    # one row per operator step; a failed plant's last observation is one more
    assert len(df) == steps if s["completed"] else len(df) in (steps, steps + 1)
    assert s.get("figures") or s.get("figure_error")
    out = capsys.readouterr().out
    assert ("completed:" in out) if s["completed"] else ("FAILED:" in out)


def test_animate_goes_to_plants_that_can(toy_rules, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", str(toy_rules), "--plant", TOY, "--allow-plant", TOY, "--out", str(out), "--animate", "--quiet"]) == 0
    assert (out / "toy-artifact.txt").read_text() == "animate=True\n"


class StillToy(ToyPlant):
    """A plant whose factory takes no options at all."""

    def __init__(self) -> None:
        super().__init__()


def test_animate_is_ignored_with_a_note_by_plants_that_cannot(toy_rules, tmp_path, capsys):
    out = tmp_path / "o"
    still = "tests.ruledsl.cli.test_cli_run:StillToy"
    rc = main(["run", str(toy_rules), "--plant", still, "--allow-plant", still, "--out", str(out),
               "--animate", "--quiet"])
    assert rc == 0
    assert "makes no animation; --animate ignored" in capsys.readouterr().err
    assert (out / "toy-artifact.txt").read_text() == "animate=False\n"


@pytest.mark.parametrize("command", ["run", "compare"])
def test_a_plant_from_a_module_needs_allow_plant(toy_rules, tmp_path, capsys, command):
    sys.modules.pop("this", None)
    machines = ["--machine", "a", "--machine", "b"] if command == "compare" else []
    assert main([command, str(toy_rules), "--plant", "this:s", *machines, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"ruledsl {command}: error: --plant: 'this:s' is not a registered plant" in err
    assert "--allow-plant this:s" in err
    assert "this" not in sys.modules and not (tmp_path / "o").exists()
    assert main([command, str(toy_rules), "--plant", "json:loads", "--allow-plant", "json:loads", *machines,
                 "--out", str(tmp_path / "o"), "--quiet"]) == 1
    assert "cannot build plant 'json:loads'" in capsys.readouterr().err


def test_without_a_default_plant_a_command_without_plant_is_wrong_usage(monkeypatch, capsys, tmp_path):
    """The default plant comes from the registry; an installation without one gets a clean exit 2."""
    from ruledsl.errors import UnknownPlantError
    from ruledsl.plant import interface

    def none():
        raise UnknownPlantError("no default plant: none is registered")

    monkeypatch.setattr(interface, "default_plant", none)
    assert main(["run", "--no-figures", "--out", str(tmp_path / "r")]) == 2
    assert "no default plant" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
    assert main(["signals", "--json", "--plant", "lumped"]) == 0  # a named plant still works


def test_default_out_is_one_utc_name_for_every_command(monkeypatch, tmp_path):
    """run and compare share one default --out: runs/<parts>-<UTC time>, -2 when it exists."""
    import time as _time

    from ruledsl.cli.run import default_out

    monkeypatch.chdir(tmp_path)
    gmtime = _time.gmtime
    monkeypatch.setattr(_time, "localtime", lambda *a: gmtime(86400 + 3661 + 7200))  # a clock two hours ahead
    monkeypatch.setattr(_time, "gmtime", lambda *a: gmtime(86400 + 3661))  # 1970-01-02 01:01:01 UTC
    first = default_out("short_loading_cycle", "plants.mine:Plant")
    assert first == Path("runs") / "short_loading_cycle-plants_mine_Plant-19700102-010101"
    first.mkdir(parents=True)
    assert default_out("short_loading_cycle", "plants.mine:Plant").name == first.name + "-2"
    assert default_out("compare", "x").name == "compare-x-19700102-010101"
