"""The wheel loader through FMI and Gymnasium: the shipped rules' operator FMU, the lumped plant as an
FMU under ``--plant fmu`` (also renamed, with the documented map file), and ``ruledsl/WheelLoader-v0``
driven by the compiled rules.

Nothing here depends on today's lumped numbers: each check compares two ways of running the same
model (within 1 %, as the issue asks, though the FMU paths agree to the last bit) or checks
structure and bookkeeping (the rewards add up to the episode's tonnes per litre, the info's fuel is
the KPIs' integral).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")
gym = pytest.importorskip("gymnasium")

from fmpy.validation import validate_fmu
from gymnasium.utils.env_checker import check_env

import ruledsl.gym
from plants.contract import GEARS
from plants.gym import PHASES
from ruledsl.cli.main import main
from ruledsl.interop.fmu_plant import ContractFmuPlant
from ruledsl.plant.conformance import check_plant
from ruledsl.run.loop import RunSpec, run
from tests.interop_util import rewrite_description

ROOT = Path(__file__).resolve().parents[2]
RULES = ROOT / "rulesets" / "short_loading_cycle.rules"
MAP = ROOT / "docs" / "interop" / "loader-map.toml"
KEYS = ("cycle_time_s", "payload_kg", "fuel_g")


@pytest.fixture(scope="module")
def loader(tmp_path_factory):
    d = tmp_path_factory.mktemp("loader")
    assert main(["export-fmu", "--plant", "lumped", "--machine", "medium", "--site", "default",
                 "-o", str(d / "loader.fmu")]) == 0
    assert main(["export-fmu", str(RULES), "-o", str(d / "operator.fmu")]) == 0
    out = d / "native"
    assert main(["run", str(RULES), "--out", str(out), "--quiet", "--no-figures"]) == 0
    return {"dir": d, "fmu": d / "loader.fmu", "operator": d / "operator.fmu",
            "summary": json.loads((out / "summary.json").read_text()),
            "frame": pd.read_parquet(out / "timeseries.parquet")}


def kpis(summary: dict) -> dict:
    c = summary["cycles"][0]
    return {k: c[k] for k in KEYS}


def assert_within_1_percent(got: dict, want: dict) -> None:
    for k in KEYS:
        assert want[k] and got[k] == pytest.approx(want[k], rel=0.01), k


def test_exported_fmus_validate(loader):
    assert validate_fmu(str(loader["fmu"])) == []
    assert validate_fmu(str(loader["operator"])) == []


def test_the_lumped_fmu_passes_the_conformance_suite(loader):
    check_plant(lambda: ContractFmuPlant(loader["fmu"]), steps=30)


def test_operator_fmu_gives_the_recorded_commands(loader, tmp_path):
    """The recorded run's signals into the operator FMU through fmpy: the run's commands to 1e-9."""
    from fmpy.fmi2 import FMU2Slave

    df = loader["frame"]
    md = fmpy.read_model_description(str(loader["operator"]))
    v = {x.name: x for x in md.modelVariables}
    reals = [x for x in md.modelVariables if x.causality == "input" and x.type == "Real"]
    bools = [x for x in md.modelVariables if x.causality == "input" and x.type == "Boolean"]
    assert v["speed"].unit == "m/s" and v["lift_angle"].unit == "rad" and "gear" not in {x.name for x in reals}
    assert "0=F1" in v["gear"].description and "8=R4" in v["gear"].description
    inst = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(loader["operator"]), unzipdir=str(tmp_path / "u")),
                     modelIdentifier=md.coSimulation.modelIdentifier)
    inst.instantiate()
    inst.setupExperiment(startTime=0.0)
    inst.enterInitializationMode()
    inst.exitInitializationMode()
    names = ["throttle", "brake", "steer", "lift", "tilt"]
    out_vrs = [v[n].valueReference for n in names]
    real_vrs, bool_vrs = [x.valueReference for x in reals], [x.valueReference for x in bools]
    rows = df[[x.name for x in reals]].to_numpy()
    flags = df[[x.name for x in bools]].to_numpy() > 0.5
    h = float(md.defaultExperiment.stepSize)
    got, gears = [], []
    for k in range(len(df)):
        inst.setReal(real_vrs, rows[k].tolist())
        inst.setBoolean(bool_vrs, flags[k].tolist())
        inst.doStep(k * h, h)
        got.append(inst.getReal(out_vrs))
        gears.append(GEARS[inst.getInteger([v["gear"].valueReference])[0]])
    inst.terminate()
    inst.freeInstance()
    assert np.max(np.abs(np.array(got) - df[names].to_numpy())) <= 1e-9
    assert gears == df["gear"].tolist()


def test_shipped_rules_on_the_exported_lumped_fmu_match_the_native_plant(loader, tmp_path):
    out = tmp_path / "fmu"
    assert main(["run", str(RULES), "--plant", "fmu", "--fmu", str(loader["fmu"]), "--out", str(out),
                 "--quiet", "--no-figures"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] and s["plant"] == "fmu"
    assert_within_1_percent(kpis(s), kpis(loader["summary"]))


def _renamed(fmu: Path, dst: Path) -> Path:
    """The lumped FMU as another tool might name it: the map file's names in its description."""
    table = tomllib.loads(MAP.read_text())
    names = {k: e["name"] for part in ("inputs", "signals") for k, e in table.get(part, {}).items()}

    def edit(xml: str) -> str:
        for contract, theirs in names.items():
            xml, n = re.subn(f'name="{contract}"', f'name="{theirs}"', xml)
            assert n == 1, contract
        return xml

    return rewrite_description(fmu, dst, edit)


def test_the_documented_map_brings_a_renamed_fmu(loader, tmp_path):
    foreign = _renamed(loader["fmu"], tmp_path / "foreign.fmu")
    assert main(["run", str(RULES), "--plant", "fmu", "--fmu", str(foreign), "--out", str(tmp_path / "o"),
                 "--quiet"]) == 1  # without the map: no input 'throttle'
    s = run(RunSpec(ruleset=RULES, plant="fmu", plant_options={"fmu": str(foreign), "map": str(MAP)}, out=None))
    assert s["completed"]
    assert_within_1_percent(kpis(s), kpis(loader["summary"]))


def test_wheel_loader_env_is_registered_and_passes_check_env():
    env = gym.make("ruledsl/WheelLoader-v0", plant="lumped", machine="medium", site="default")
    inner = env.unwrapped
    assert inner.dt == 0.02 and inner.observation_names[0] == "speed"
    assert set(inner.action_space) == {"throttle", "brake", "steer", "lift", "tilt", "gear"}
    assert inner.action_space["gear"].n == len(GEARS)
    check_env(inner)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert set(info) >= {"phase", "cycles_completed", "payload_kg", "fuel_kg", "delivered_kg", "t", "status"}
    env.close()


def test_rule_policy_completes_a_cycle_with_the_kpis_of_ruledsl_run(loader):
    env = gym.make("ruledsl/WheelLoader-v0", plant="lumped", machine="medium", site="default")
    policy = ruledsl.gym.RulePolicy(RULES, env=env)
    obs, info = env.reset(seed=0)
    policy.reset()
    steps, total, seen = 0, 0.0, [info["phase"]]
    while True:
        action = policy(obs)
        if policy.cycles_completed == 1:  # the operator is back in its initial phase: the cycle is done
            break
        obs, reward, terminated, truncated, info = env.step(action)
        assert not (terminated or truncated), info
        assert env.observation_space.contains(obs)
        total += reward
        steps += 1
        if info["phase"] != seen[-1]:
            seen.append(info["phase"])
    got = {"cycle_time_s": steps * env.unwrapped.dt, "payload_kg": info["delivered_kg"],
           "fuel_g": info["fuel_kg"] * 1e3}
    assert_within_1_percent(got, kpis(loader["summary"]))
    assert info["cycles_completed"] == 1 and seen[:5] == list(PHASES) and set(seen) <= set(PHASES)
    assert total == pytest.approx(info["tonnes_per_litre"], rel=1e-9)  # increments add up to the ratio
    litre_kg = env.unwrapped.machine.engine.diesel_density_kg_per_m3 / 1e3
    assert info["fuel_l"] == pytest.approx(info["fuel_kg"] / litre_kg, rel=1e-12)
    env.close()


def test_the_gymnasium_entry_point_is_declared_and_found_in_a_fresh_process(tmp_path):
    eps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]
    assert eps["gymnasium.envs"] == {"ruledsl": "plants.gym:register_envs"}
    # the metadata an install writes, on its own (so the test holds whatever is installed here)
    dist = tmp_path / "ruledsl_envs-0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: ruledsl-envs\nVersion: 0\n")
    (dist / "entry_points.txt").write_text("[gymnasium.envs]\n" + "".join(f"{k} = {v}\n" for k, v in
                                                                         eps["gymnasium.envs"].items()))
    code = ("import gymnasium\n"
            "env = gymnasium.make('ruledsl.gym:ruledsl/WheelLoader-v0', machine='medium')\n"
            "print(type(env.unwrapped).__name__, env.unwrapped.dt, env.unwrapped.plant_spec.name)\n")
    env = {"PYTHONPATH": f"{tmp_path}:{ROOT}", "PATH": "/usr/bin:/bin"}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path,
                       timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["PlantEnv", "0.02", "lumped"]
