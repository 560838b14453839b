"""FMUs without the wheel loader: the toy plant exported and run back as an FMU plant, the map file,
units, the FMU's own failures, bad FMUs, and the operator FMU of a toy rule file.

Every exported FMU passes fmpy's ``validate_fmu``.  Hand numbers: the metric toy reports 3.6 km/h
for 1 m/s and 100 cm for 1 m, and takes the throttle in per cent.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from fmpy.validation import validate_fmu

from ruledsl.cli.main import main
from ruledsl.errors import ConfigError, PlantError, PlantInputError
from ruledsl.interop.export import export_operator, export_plant
from ruledsl.plant.conformance import check_plant
from ruledsl.run.loop import RunSpec, run
from tests.interop_util import TOY_RULES, ToyFmuPlant, rewrite_description
from tests.toyplant import FakeRuleset, ToyPlant

TOY = "tests.toyplant:ToyPlant"
TOY_ARGS = ("--plant", TOY, "--allow-plant", TOY)  # a plant from a module: allowed
TOY_FMU = "tests.interop_util:ToyFmuPlant"
TOY_FMU_ARGS = ("--plant", TOY_FMU, "--allow-plant", TOY_FMU)  # a plant from a module: allowed


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("fmus")
    rules = d / "toy.rules"
    rules.write_text(TOY_RULES)
    return {
        "dir": d,
        "rules": rules,
        "toy": export_plant(TOY, d / "toy.fmu"),
        "metric": export_plant("tests.interop_util:MetricToyPlant", d / "metric.fmu"),
        "failing": export_plant(TOY, d / "failing.fmu", plant_options={"fail_at": 0.5}),
        "raising": export_plant(TOY, d / "raising.fmu", plant_options={"raise_at": 0.3}),
        "operator": export_operator(rules, d / "op.fmu", plant=TOY, params={"push": "0.6"}),
    }


def test_every_exported_fmu_passes_fmpy_validation(fmus):
    for key in ("toy", "metric", "failing", "raising", "operator"):
        assert validate_fmu(str(fmus[key])) == [], key


def test_exporting_twice_gives_the_same_bytes(fmus, tmp_path):
    again = export_plant(TOY, tmp_path / "toy.fmu")
    assert again.read_bytes() == fmus["toy"].read_bytes()


def test_plant_fmu_describes_the_spec(fmus):
    md = fmpy.read_model_description(str(fmus["metric"]))
    v = {x.name: x for x in md.modelVariables}
    assert md.coSimulation is not None and float(md.defaultExperiment.stepSize) == 0.02  # the toy's max_step
    assert v["pedal"].causality == "input" and v["pedal"].unit == "%" and float(v["pedal"].max) == 100.0
    assert v["gear"].type == "Integer" and "0=F, 1=N, 2=R" in v["gear"].description
    assert v["v_cart"].causality == "output" and v["v_cart"].unit == "km/h"
    assert v["power"].description.startswith("(telemetry)") and v["position"].description.startswith("(sensed)")
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    assert units["km/h"].m == 1 and units["km/h"].s == -1 and units["km/h"].factor == pytest.approx(1 / 3.6)
    assert units["%"].factor == pytest.approx(0.01) and units["cm"].factor == pytest.approx(0.01)


def test_fmu_plant_passes_the_conformance_suite(fmus):
    check_plant(lambda: ToyFmuPlant(fmus["toy"]))


def test_a_run_through_the_fmu_is_the_native_run(fmus, tmp_path):
    native = run(RunSpec(ruleset="toy.rules", cycles=2, out=tmp_path / "n"), plant=ToyPlant(), compiled=FakeRuleset())
    via = run(RunSpec(ruleset="toy.rules", cycles=2, out=tmp_path / "f"), plant=ToyFmuPlant(fmus["toy"]),
              compiled=FakeRuleset())
    assert via["completed"] and via["plant"] == "toy-fmu"
    assert [c["distance_m"] for c in via["cycles"]] == [c["distance_m"] for c in native["cycles"]]
    a, b = pd.read_parquet(tmp_path / "n" / "timeseries.parquet"), pd.read_parquet(tmp_path / "f" / "timeseries.parquet")
    assert list(a.columns) == list(b.columns)
    pd.testing.assert_frame_equal(a, b, check_exact=True)  # the same plant behind FMI: bit for bit


def test_the_map_names_variables_and_the_declared_units_are_converted(fmus, tmp_path):
    mp = tmp_path / "metric.toml"
    mp.write_text('[inputs.throttle]\nname = "pedal"\n\n[signals.speed]\nname = "v_cart"\n')
    plant = ToyFmuPlant(fmus["metric"], mp)
    r0 = plant.reset(None, None)
    assert set(r0.signals) == {"position", "speed", "lever_pos"}
    u = {"throttle": 1.0, "brake": 0.0, "lever": 0.0, "gear": "F"}
    toy = ToyPlant()
    toy.reset(toy.spec.model("machine")(), toy.spec.model("site")())
    for _ in range(20):
        r, ref = plant.step(u, 0.02), toy.step(u, 0.02)
    # km/h -> m/s and cm -> m through the FMU's UnitDefinitions, % -> 1 on the way in
    assert r.signals["speed"] == pytest.approx(ref.signals["speed"], rel=1e-12)
    assert r.signals["position"] == pytest.approx(ref.signals["position"], rel=1e-12)
    assert ref.signals["speed"] > 0.5
    plant.close()


def test_map_scale_flips_a_sign_and_a_unit_in_the_map_overrides(fmus, tmp_path):
    mp = tmp_path / "metric.toml"
    mp.write_text('[inputs.throttle]\nname = "pedal"\n\n[signals.speed]\nname = "v_cart"\nunit = "m/s"\n'
                  'scale = -1\n\n[signals.odometer]\nname = "position"\nsensed = false\nrange = [-1e12, 1e12]\n')
    plant = ToyFmuPlant(fmus["metric"], mp)
    assert plant.spec.signal("odometer").unit == "m" and not plant.spec.signal("odometer").sensed
    plant.reset(None, None)
    r = plant.step({"throttle": 1.0, "brake": 0.0, "lever": 0.0, "gear": "F"}, 0.02)
    # v_cart is km/h in truth; the map says m/s with scale -1: the value comes through as -3.6 x v
    assert r.signals["speed"] == pytest.approx(-3.6 * 0.04, rel=1e-12)  # v = 2 m/s^2 x 0.02 s
    assert r.telemetry["odometer"] == pytest.approx(r.signals["position"], rel=1e-12)  # cm -> m both ways
    plant.close()


@pytest.mark.parametrize("text, field, words", [
    ('[inputs.throttle]\nnmae = "pedal"\n', "inputs.throttle.nmae", "did you mean 'name'"),
    ('[inputs.throttle]\nname = "pedal"\n[signals.speed]\nname = "v_kart"\n', "signals.speed.name",
     "did you mean 'v_cart'"),
    ('[inputs.thrust]\nname = "pedal"\n', "inputs.thrust", "did you mean 'throttle'"),
    ('[inputs.throttle]\nname = "pedal"\n[signals.speed]\nname = "v_cart"\nunit = "deg"\n', "signals.speed.unit",
     "not in the dimension"),
    ('[inputs.throttle]\nname = "pedal"\n[signals.speed]\nname = "v_cart"\n[signals.extra]\nname = "power"\n',
     "signals.extra", "sensed = true or false"),
    ('[inputs.throttle]\nname = "pedal"\n[signals.speed]\nname = "v_cart"\n[parameters]\nsed = 3\n',
     "parameters.sed", "did you mean 'seed'"),
    ('[inputs.throttle]\nname = "pedal"\nsensed = true\n', "inputs.throttle.sensed", "an input takes name, unit"),
    ('[inputs.throttle]\nname = "pedal"\n[inputs.gear]\nunit = "1"\n', "inputs.gear.unit", "is discrete"),
    ('[inputs.throttle]\nname = "pedal"\n[inputs.gear]\nvalues = { F = 1, N = 0 }\n', "inputs.gear.values",
     "no value for R"),
    ('[inputs.throttle]\nname = "pedal"\n[inputs.gear]\nvalues = { F = 1, N = 0, R = 2, X = 3 }\n',
     "inputs.gear.values", "'X' is not a choice of 'gear'"),
    ('[parameters]\nseed = [1, 2]\n', "parameters.seed", "a number, true or false, or text"),
])
def test_map_mistakes_name_the_file_and_the_field(fmus, tmp_path, text, field, words):
    mp = tmp_path / "bad.toml"
    mp.write_text(text)
    with pytest.raises(ConfigError) as e:
        ToyFmuPlant(fmus["metric"], mp)
    msg = str(e.value)
    assert msg.startswith(f"{mp}: error: field '{field}'") and words in msg


def test_a_map_that_is_not_toml_names_line_and_column_and_is_never_echoed(fmus, tmp_path):
    # the one TOML helper of ruledsl.errors, as for machine files and plans: no text of the file
    mp = tmp_path / "notes.toml"
    mp.write_text("max_step = 0.01\npassword = hunter2\n")
    with pytest.raises(ConfigError) as e:
        ToyFmuPlant(fmus["metric"], mp)
    assert str(e.value) == f"{mp}:2:12: error: invalid TOML: Invalid value"
    assert "hunter2" not in str(e.value)


def test_a_missing_variable_names_the_fmu_and_a_close_match(fmus):
    with pytest.raises(PlantError) as e:
        ToyFmuPlant(fmus["metric"])  # the toy contract's throttle is the FMU's pedal
    msg = str(e.value)
    assert str(fmus["metric"]) in msg and "no input 'throttle'" in msg and "[inputs.throttle] name" in msg


def test_a_missing_signal_gets_a_close_match(fmus, tmp_path):
    renamed = rewrite_description(fmus["toy"], tmp_path / "r.fmu", lambda x: x.replace('name="speed"', 'name="Speed_"'))
    with pytest.raises(PlantError, match=r"no output 'speed' \(did you mean 'Speed_'\?\)"):
        ToyFmuPlant(renamed)


def test_fmu_failures_end_the_run_with_the_reason(fmus, tmp_path):
    s = run(RunSpec(ruleset="toy.rules", out=tmp_path / "a"), plant=ToyFmuPlant(fmus["failing"]),
            compiled=FakeRuleset())
    assert s["completed"] is False
    assert "Discard" in s["failure"] and "toy machine tipped over" in s["failure"]
    plant = ToyFmuPlant(fmus["raising"])
    s = run(RunSpec(ruleset="toy.rules", out=tmp_path / "b"), plant=plant, compiled=FakeRuleset())
    assert s["completed"] is False and "toy plant blew up" in s["failure"]
    # a Fatal FMU is instantiated anew by the next reset
    again = run(RunSpec(ruleset="toy.rules", out=None), plant=plant, compiled=FakeRuleset())
    assert again["failure"] == s["failure"] and again["rows"] == s["rows"]


def test_bad_fmu_files_are_refused_with_exit_1(fmus, tmp_path, capsys):
    rules = fmus["rules"]
    text = tmp_path / "notes.fmu"
    text.write_text("not a zip\n")
    nomd = tmp_path / "empty.fmu"
    with zipfile.ZipFile(nomd, "w") as z:
        z.writestr("resources/x.txt", "x")
    me = rewrite_description(fmus["toy"], tmp_path / "me.fmu",
                             lambda x: re.sub(r"<CoSimulation [^>]*/>", '<ModelExchange modelIdentifier="toy"/>', x))
    fmi3 = rewrite_description(fmus["toy"], tmp_path / "v3.fmu", lambda x: x.replace('fmiVersion="2.0"', 'fmiVersion="3.0"'))
    cases = [(text, "not an FMU"), (nomd, "has no modelDescription.xml"), (me, "model-exchange FMU without co-simulation"),
             (fmi3, "FMI 3.0 FMU"), (tmp_path / "none.fmu", "no such FMU file")]
    for path, words in cases:
        rc = main(["run", str(rules), *TOY_FMU_ARGS, "--fmu", str(path), "--out", str(tmp_path / "o"), "--quiet"])
        err = capsys.readouterr().err
        assert rc == 1 and str(path) in err and words in err and "Traceback" not in err, (path, err)
    mp = tmp_path / "m.toml"
    mp.write_text("max_stp = 0.01\n")
    assert main(["run", str(rules), *TOY_FMU_ARGS, "--fmu", str(fmus["toy"]), "--fmu-map", str(mp),
                 "--out", str(tmp_path / "o"), "--quiet"]) == 1
    assert "field 'max_stp': unknown key (did you mean 'max_step'?)" in capsys.readouterr().err


def test_run_with_the_fmu_options_and_their_usage_errors(fmus, tmp_path, capsys):
    rules, out = fmus["rules"], tmp_path / "o"
    assert main(["run", str(rules), *TOY_FMU_ARGS, "--fmu", str(fmus["toy"]), "--out", str(out),
                 "--quiet", "--cycles", "2"]) == 0
    assert (out / "summary.json").exists()
    assert main(["run", str(rules), *TOY_ARGS, "--fmu", str(fmus["toy"]), "--out", str(out)]) == 2
    assert "--fmu needs a plant that runs an FMU" in capsys.readouterr().err
    assert main(["run", str(rules), *TOY_FMU_ARGS, "--out", str(out)]) == 2
    assert "needs an FMU file (--fmu FILE)" in capsys.readouterr().err
    assert main(["run", str(rules), *TOY_ARGS, "--fmu-map", "m.toml", "--out", str(out)]) == 2
    assert "--fmu-map needs --fmu FILE" in capsys.readouterr().err


def test_a_fixed_step_fmu_refuses_other_steps(fmus, tmp_path):
    fixed = rewrite_description(fmus["toy"], tmp_path / "fixed.fmu", lambda x: x.replace(
        'canHandleVariableCommunicationStepSize="true"', 'canHandleVariableCommunicationStepSize="false"'))
    plant = ToyFmuPlant(fixed)
    plant.reset(None, None)
    u = {"throttle": 0.0, "brake": 0.0, "lever": 0.0, "gear": "N"}
    with pytest.raises(PlantInputError, match="takes only steps of 0.02 s"):
        plant.step(u, 0.01)
    assert plant.step(u, 0.02).t == 0.02
    plant.close()


# ----------------------------------------------------------------------------------------------
# The operator FMU


def _fmu_instance(path: Path, where: Path):
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(path))
    inst = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path), unzipdir=str(where / "unzipped")),
                     modelIdentifier=md.coSimulation.modelIdentifier)
    inst.instantiate()
    inst.setupExperiment(startTime=0.0)
    inst.enterInitializationMode()
    return md, {v.name: v for v in md.modelVariables}, inst


def test_operator_fmu_variables_and_step_alignment(fmus, tmp_path):
    # a recorded run of the same rules on the toy plant, then its signals through the FMU
    out = tmp_path / "rec"
    assert main(["run", str(fmus["rules"]), *TOY_ARGS, "--out", str(out), "--quiet", "--param", "push=0.6",
                 "--cycles", "2"]) == 0
    df = pd.read_parquet(out / "timeseries.parquet")
    md, v, inst = _fmu_instance(fmus["operator"], tmp_path)
    assert [x.name for x in md.modelVariables if x.causality == "input"] == ["position"]  # what the rules read
    assert float(v["push"].start) == 0.6 and v["push"].variability == "tunable"
    assert v["back_time"].unit == "s" and float(md.defaultExperiment.stepSize) == 0.02
    assert "0=go, 1=back" in v["phase"].description
    inst.exitInitializationMode()
    names = ["throttle", "brake", "lever"]
    vrs = [v[n].valueReference for n in names]
    assert inst.getReal(vrs) == [0.0, 0.0, 0.0]  # neutral before the first doStep
    got = []
    for k, row in enumerate(df.itertuples(index=False)):
        inst.setReal([v["position"].valueReference], [row.position])
        inst.doStep(k / 50.0, 0.02)  # the inputs at t_k give the commands held over [t_k, t_k + h)
        got.append(inst.getReal(vrs) + [["F", "N", "R"][inst.getInteger([v["gear"].valueReference])[0]]])
    inst.terminate()
    inst.freeInstance()
    want = df[names + ["gear"]].values.tolist()
    assert np.allclose(np.array(got)[:, :3].astype(float), np.array(want)[:, :3].astype(float), rtol=0, atol=1e-9)
    assert [g[3] for g in got] == [w[3] for w in want]


def test_a_tunable_param_takes_effect_at_the_next_step(fmus, tmp_path):
    _md, v, inst = _fmu_instance(fmus["operator"], tmp_path)
    inst.exitInitializationMode()
    thr = v["throttle"].valueReference
    inst.doStep(0.0, 0.02)
    assert inst.getReal([thr]) == [0.6]
    inst.setReal([v["push"].valueReference], [0.25])
    inst.doStep(0.02, 0.02)
    assert inst.getReal([thr]) == [0.25]
    assert inst.getReal([v["lever"].valueReference])[0] == pytest.approx(0.04)  # the ramp went on (2/s)
    inst.terminate()
    inst.freeInstance()


def test_operator_fmu_failures_are_reported_by_the_fmu(fmus, tmp_path):
    _md, v, inst = _fmu_instance(fmus["operator"], tmp_path)
    inst.exitInitializationMode()
    inst.doStep(1.0, 0.02)
    with pytest.raises(Exception, match="status 2") as e:  # time going backwards: Discard with the reason logged
        inst.doStep(0.5, 0.02)
    assert getattr(e.value, "status", None) == 2
    assert math.isfinite(inst.getReal([v["throttle"].valueReference])[0])


def test_an_fmu_runs_the_ruledsl_it_carries(fmus, tmp_path):
    """In a process that has not imported ruledsl, the FMU's own copy under resources/ is the one used."""
    code = (
        "import os, sys, fmpy\n"
        "from fmpy.fmi2 import FMU2Slave\n"
        f"path = {str(fmus['operator'])!r}\n"
        "md = fmpy.read_model_description(path)\n"
        "d = fmpy.extract(path, unzipdir=os.path.abspath('unzipped'))\n"
        "f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)\n"
        "f.instantiate(); f.setupExperiment(startTime=0.0); f.enterInitializationMode(); f.exitInitializationMode()\n"
        "f.doStep(0.0, 0.02)\n"
        "v = {x.name: x.valueReference for x in md.modelVariables}\n"
        "print(f.getReal([v['throttle']])[0], sys.modules['ruledsl'].__file__.startswith(os.path.abspath(d)))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120,
                       env={"PATH": "/usr/bin:/bin"}, check=False)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["0.6", "True"]


def test_export_fmu_command_line(fmus, tmp_path, capsys):
    out = tmp_path / "sub" / "op.fmu"
    assert main(["export-fmu", str(fmus["rules"]), *TOY_ARGS, "-o", str(out), "--rate", "25"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    md = fmpy.read_model_description(str(out))
    assert float(md.defaultExperiment.stepSize) == 0.04 and md.coSimulation.modelIdentifier == "op"
    assert (out.stat().st_mode & 0o777) != 0o600  # an ordinary file
    bad = tmp_path / "bad.rules"
    bad.write_text(TOY_RULES.replace("throttle = push", "throttle = pusj"))
    assert main(["export-fmu", str(bad), *TOY_ARGS, "-o", str(tmp_path / "b.fmu")]) == 1
    err = capsys.readouterr().err
    assert f"{bad}:12:16: error:" in err and "did you mean 'push'" in err and not (tmp_path / "b.fmu").exists()
    for argv, words in [
        ([], "give a RULESET"),
        ([str(fmus["rules"]), *TOY_ARGS, "--machine", "m"], "--machine: for a plant FMU only"),
        ([*TOY_ARGS, "--param", "push=1"], "--param and --rate apply to an operator FMU"),
        ([str(fmus["rules"]), *TOY_ARGS, "-o", str(tmp_path / "op.zip")], "must end in .fmu"),
        ([str(fmus["rules"]), *TOY_ARGS, "--rate", "0"], "rate must be a finite number > 0"),
    ]:
        assert main(["export-fmu", *argv]) == 2, argv
        assert words in capsys.readouterr().err
    # an unknown --param is a mistake on the command line: exit 2, as in every subcommand
    assert main(["export-fmu", str(fmus["rules"]), *TOY_ARGS, "--param", "psh=1",
                 "-o", str(out)]) == 2
    assert "did you mean 'push'" in capsys.readouterr().err
    # a start value the rules cannot take: refused as `ruledsl run --param` refuses it, no FMU written
    refused = tmp_path / "neg.fmu"
    assert main(["export-fmu", str(fmus["rules"]), *TOY_ARGS, "--param", "back_time=-1", "-o", str(refused)]) == 2
    assert "--param back_time = -1: 'after' must not be negative" in capsys.readouterr().err
    assert not refused.exists()
    # a plant from a module runs its code: export-fmu loads one only with --allow-plant, and writes nothing
    for argv in ([str(fmus["rules"]), "--plant", TOY], ["--plant", TOY]):
        target = tmp_path / "refused.fmu"
        assert main(["export-fmu", *argv, "-o", str(target)]) == 2, argv
        assert f"--allow-plant {TOY}" in capsys.readouterr().err and not target.exists()


def test_the_map_values_say_which_integer_the_fmu_takes_for_each_choice(fmus, tmp_path):
    mp = tmp_path / "swapped.toml"
    mp.write_text("[inputs.gear]\nvalues = { F = 2, N = 1, R = 0 }\n")  # the FMU's 2 is its R: F drives backwards
    plant = ToyFmuPlant(fmus["toy"], mp)
    plant.reset(None, None)
    r = plant.step({"throttle": 1.0, "brake": 0.0, "lever": 0.0, "gear": "F"}, 0.02)
    assert r.signals["speed"] == pytest.approx(-0.04, abs=1e-15)
    plant.close()


def test_an_error_status_from_do_step_fails_the_episode_with_the_fmus_message(fmus):
    """pythonfmu slaves return Discard or Fatal; an FMU from another tool may return Error (3)."""
    from fmpy.fmi1 import FMICallException

    plant = ToyFmuPlant(fmus["toy"])
    plant.reset(None, None)

    def error_step(*args):
        plant._logger(None, b"plant", 3, b"logStatusError", b"solver did not converge")
        raise FMICallException(function="fmi2DoStep", status=3)

    plant._fmu.fmi2DoStep = error_step
    r = plant.step({"throttle": 0.0, "brake": 0.0, "lever": 0.0, "gear": "N"}, 0.02)
    assert r.status == "failed" and r.t == 0.02
    assert r.reason == "the FMU returned Error from doStep at t = 0 s; FMU says: solver did not converge"
    with pytest.raises(PlantError, match="the episode has failed"):
        plant.step({"throttle": 0.0, "brake": 0.0, "lever": 0.0, "gear": "N"}, 0.02)
    assert plant.reset(None, None).status == "ok"  # fmi2Reset after Error
    plant.close()


def test_the_plant_fmu_takes_its_contract_from_a_registered_plant(fmus):
    """The plant ``fmu`` is the framework's: its class-level spec is the default plant's renamed,
    and ``contract=`` names another registered (or module:attr) plant whose FMU it runs."""
    from ruledsl.errors import UsageError
    from ruledsl.interop.fmu_plant import ContractFmuPlant, fmu_contract
    from ruledsl.plant.interface import default_plant, load_plant

    base = load_plant(default_plant()).spec
    spec = load_plant("fmu").spec
    assert load_plant("fmu") is ContractFmuPlant and spec == fmu_contract()
    assert (spec.name, spec.max_step) == ("fmu", 1.0)
    assert spec.signals == base.signals and spec.inputs == base.inputs and spec.kpis is base.kpis
    metric = "tests.interop_util:MetricToyPlant"
    plant = ContractFmuPlant(fmus["metric"], contract=metric)
    assert [s.name for s in plant.spec.signals] == [s.name for s in load_plant(metric).spec.signals]
    assert plant.spec.name == "fmu" and plant.spec.max_step == 0.02  # the FMU's own default step
    check_plant(lambda: ContractFmuPlant(fmus["metric"], contract=metric), steps=20)
    with pytest.raises(UsageError, match="takes the contract of another plant"):
        fmu_contract("fmu")
    with pytest.raises(PlantError, match="'tests.toyplant:ToyPlant' has no spec before it is built"):
        fmu_contract("tests.toyplant:ToyPlant")
