"""Nonsense is refused when a machine or site file or a ``--set`` is read: finite numbers of their
own type, physical ranges, tables in order, fields that agree; each error names the file (or
``--set``), the field path and the reason, and never echoes a file that is not a config."""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from plants.config import MAX_BYTES, list_builtins, load_config
from plants.machine import Machine, curve_peak_power_W
from ruledsl.errors import ConfigError, SettingError, UsageError


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def refused(overrides: dict, kind: str = "machine") -> str:
    """The message of a --set the loader refuses; it must be a SettingError (exit 2 on the CLI)."""
    with pytest.raises(SettingError) as info:
        load_config(kind, None, overrides)
    return str(info.value)


def file_error(path: Path, kind: str = "machine") -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_config(kind, path)
    assert not isinstance(info.value, UsageError)  # a file is wrong, not the command line: exit 1
    return info.value


MEDIUM_NM = "[560, 700, 880, 1000, 1050, 1020, 930, 620, 310, 0]"


@pytest.mark.parametrize("kind", ["machine", "site"])
def test_every_builtin_passes(kind):
    for name in list_builtins(kind):
        load_config(kind, name)


def _scaled_curve(power_W: float) -> str:
    """medium's full-load curve with its torque scaled to peak at ``power_W``."""
    m = Machine()
    k = power_W / curve_peak_power_W(m.engine.full_load_rpm, m.engine.full_load_Nm)
    return "[" + ", ".join(f"{k * t:.1f}" for t in m.engine.full_load_Nm) + "]"


@pytest.mark.parametrize("text", [
    # ~12 t (L60 / 835 class): lighter, smaller engine, bucket and cylinders
    f"""extends = "medium"
[chassis]
operating_mass_kg = 12000.0
wheelbase_m = 2.9
cg_behind_front_axle_m = 1.8
cg_height_m = 1.2
tipping_load_full_turn_kg = 8000.0
[engine]
rated_power_W = 115e3
full_load_Nm = {_scaled_curve(115e3)}
inertia_kgm2 = 1.5
[transmission]
forward_ratios = [80.0, 43.0, 21.0, 14.0]
reverse_ratios = [80.0, 43.0, 21.0, 14.0]
[tyres]
rolling_radius_m = 0.7
[hydraulics]
displacement_m3 = 90e-6
lift = {{ count = 2, bore_m = 0.13, rod_m = 0.075, stroke_m = 0.7 }}
tilt = {{ count = 1, bore_m = 0.18, rod_m = 0.09, stroke_m = 0.4 }}
[linkage]
arm_pivot_y_m = 1.75
arm_length_m = 2.6
# medium's cylinder pins scaled with the strokes (0.7 / 0.78, 0.4 / 0.43)
lift_cylinder_frame_pin_m = [-0.2692, -1.346]
lift_cylinder_arm_pin_m = [0.5385, -0.1346]
tilt_cylinder_arm_pin_m = [-1.163, 0.5581]
tilt_crank_pin_m = [-0.1395, -0.2326]
breakout_force_N = 100e3
[bucket]
heaped_volume_m3 = 2.1
width_m = 2.5
mass_kg = 1100.0
""",
    # ~30 t (L180 / 877 class)
    f"""extends = "medium"
[chassis]
operating_mass_kg = 30000.0
wheelbase_m = 3.7
cg_behind_front_axle_m = 2.3
tipping_load_full_turn_kg = 20000.0
[engine]
rated_power_W = 250e3
full_load_Nm = {_scaled_curve(250e3)}
inertia_kgm2 = 4.0
[brakes]
max_torque_Nm = 300e3
[hydraulics]
displacement_m3 = 180e-6
max_pressure_Pa = 30e6
lift = {{ count = 2, bore_m = 0.18, rod_m = 0.10, stroke_m = 0.9 }}
tilt = {{ count = 1, bore_m = 0.25, rod_m = 0.12, stroke_m = 0.5 }}
[linkage]
arm_pivot_y_m = 2.3
arm_length_m = 3.4
# medium's cylinder pins scaled with the strokes (0.9 / 0.78, 0.5 / 0.43)
lift_cylinder_frame_pin_m = [-0.3462, -1.731]
lift_cylinder_arm_pin_m = [0.6923, -0.1731]
tilt_cylinder_arm_pin_m = [-1.453, 0.6977]
tilt_crank_pin_m = [-0.1744, -0.2907]
breakout_force_N = 250e3
[bucket]
heaped_volume_m3 = 5.5
width_m = 3.4
mass_kg = 2800.0
""",
], ids=["12t", "30t"])
def test_sensible_smaller_and_larger_machines_pass(tmp_path, text):
    load_config("machine", write(tmp_path / "m.toml", text))


# ------------------------------------------------------------------------------ finite numbers


@pytest.mark.parametrize(("kind", "path", "text", "shown"), [
    ("machine", "engine.inertia_kgm2", "inf", "engine.inertia_kgm2"),
    ("machine", "engine.inertia_kgm2", "1e309", "engine.inertia_kgm2"),  # overflows to inf
    ("machine", "engine.inertia_kgm2", "nan", "engine.inertia_kgm2"),
    ("machine", "engine.full_load_Nm", MEDIUM_NM.replace("880", "nan"), "engine.full_load_Nm[2]"),
    ("machine", "converter.capacity_K", "[inf, 76, 76, 77, 78, 80, 83, 87, 95, 105, 125, 180]", "converter.capacity_K[0]"),
    ("machine", "chassis.operating_mass_kg", "inf", "chassis.operating_mass_kg"),
    ("machine", "linkage.arm_pivot_x_m", "-inf", "linkage.arm_pivot_x_m"),
    ("site", "truck.distance_m", "inf", "truck.distance_m"),
    ("site", "pile.toe_x_m", "nan", "pile.toe_x_m"),
    ("site", "truck.approach_angle_deg", "inf", "truck.approach_angle_deg"),
])
def test_non_finite_numbers_are_refused(kind, path, text, shown):
    assert refused({path: text}, kind) == (
        f"error: --set {path}={text}: field '{shown}': Input should be a finite number")


def test_non_finite_number_in_a_file_names_file_field_and_line(tmp_path):
    p = write(tmp_path / "m.toml", 'extends = "medium"\n[engine]\ninertia_kgm2 = inf\n')
    err = file_error(p)
    assert str(err).startswith(f"{p}:3:1: error: field 'engine.inertia_kgm2': Input should be a finite number")


# ------------------------------------------------------------------------------ strict types


@pytest.mark.parametrize(("path", "text", "why"), [
    ("engine.inertia_kgm2", "true", "Input should be a valid number"),
    ("engine.inertia_kgm2", '"3"', "Input should be a valid number"),
    ("hydraulics.lift.count", "2.0", "Input should be a valid integer"),
    ("hydraulics.lift.count", "true", "Input should be a valid integer"),
])
def test_values_must_have_their_own_type(path, text, why):
    assert refused({path: text}).endswith(f"field '{path}': {why}")


def test_a_boolean_in_a_file_is_not_a_number(tmp_path):
    p = write(tmp_path / "m.toml", "[engine]\ninertia_kgm2 = true\n")
    assert str(file_error(p)).startswith(f"{p}:2:1: error: field 'engine.inertia_kgm2': Input should be a valid number")
    p = write(tmp_path / "s.toml", "[pile]\nparticles = 2000.0\n")
    assert "field 'pile.particles': Input should be a valid integer" in str(file_error(p, "site"))


# ------------------------------------------------------------------------------ physical ranges


@pytest.mark.parametrize(("kind", "path", "text", "why"), [
    ("machine", "hydraulics.lift.count", "1000000000000", "less than or equal to 8"),
    ("machine", "hydraulics.lift.count", "0", "greater than or equal to 1"),
    ("machine", "transmission.efficiency", "1e-300", "greater than or equal to 0.5"),
    ("machine", "transmission.efficiency", "1.2", "less than or equal to 1"),
    ("machine", "hydraulics.volumetric_efficiency", "0.01", "greater than or equal to 0.5"),
    ("machine", "engine.eta_indicated", "1.0", "less than 1"),
    ("machine", "converter.capacity_K", "[-76, 76, 76, 77, 78, 80, 83, 87, 95, 105, 125, 180]", "greater than 0"),
    ("machine", "converter.speed_ratio", "[0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9, 1.0]", "less than 1"),
    ("machine", "engine.inertia_kgm2", "1e300", "less than or equal to"),
    ("machine", "chassis.operating_mass_kg", "-20000", "greater than 0"),
    ("machine", "hydraulics.max_pressure_Pa", "0", "greater than 0"),
    ("machine", "tyres.mu_peak", "60", "less than or equal to 2"),
    ("site", "pile.particles", "1000000000", "less than or equal to 100000"),
    ("site", "pile.height_m", "-3", "greater than 0"),
])
def test_values_out_of_their_physical_range_are_refused(kind, path, text, why):
    msg = refused({path: text}, kind)
    assert msg.startswith(f"error: --set {path}={text}: field '{path}") and why in msg, msg


@pytest.mark.parametrize(("path", "text", "why"), [
    ("engine.full_load_rpm", "[700, 800, 1000, 1200, 1400, 1600, 1800, 1900, 2000, 1990]", "must be strictly increasing"),
    ("converter.speed_ratio", "[0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.85, 0.95]", "must be strictly increasing"),
    ("converter.torque_ratio", "[2.6, 2.38, 2.16, 1.94, 1.73, 1.53, 1.34, 1.17, 1.03, 1.1, 1.0, 1.0]", "non-increasing"),
    ("transmission.forward_ratios", "[15, 23, 46, 86]", "must be strictly decreasing"),
    ("transmission.reverse_ratios", "[86, 46, 23]", "at least 4 items"),  # the plants have R1-R4
])
def test_tables_in_the_order_their_physics_needs(path, text, why):
    msg = refused({path: text})
    assert f"field '{path}': " in msg and why in msg, msg


# ------------------------------------------------------------------------------ fields that must agree


@pytest.mark.parametrize(("sets", "shown", "words"), [
    ({"engine.low_idle_rpm": "1900"}, "engine.low_idle_rpm", "1900 rpm is not below the rated speed 1800 rpm"),
    ({"engine.high_idle_rpm": "1700"}, "engine.high_idle_rpm", "1700 rpm is not above the rated speed 1800 rpm"),
    ({"linkage.lift_angle_min_deg": "50"}, "linkage.lift_angle_min_deg", "50 deg is not below lift_angle_max_deg 45 deg"),
    ({"linkage.bucket_angle_max_deg": "-60"}, "linkage.bucket_angle_min_deg", "-50 deg is not below bucket_angle_max_deg -60"),
    ({"hydraulics.tilt.rod_m": "0.3"}, "hydraulics.tilt.rod_m", "not thinner than the bore 0.22 m"),
    ({"hydraulics.max_pressure_Pa": "1e6"}, "hydraulics.standby_pressure_Pa", "2 MPa is not below the relief pressure"),
    ({"chassis.wheelbase_m": "1.5"}, "chassis.cg_behind_front_axle_m", "behind the rear axle"),
    ({"bucket.mass_kg": "25000"}, "bucket.mass_kg", "not less than the whole machine's chassis.operating_mass_kg"),
    # 2.0 + 3.0 sin(-60 deg) = -0.60 m
    ({"linkage.lift_angle_min_deg": "-60"}, "linkage.lift_angle_min_deg", "bucket hinge 0.598 m below the ground"),
    ({"engine.full_load_rpm": "[700, 2100]"}, "engine.full_load_Nm", "has 10 points, full_load_rpm has 2"),
    ({"converter.capacity_K": "[76, 180]"}, "converter.capacity_K", "has 2 points, speed_ratio has 12"),
])
def test_fields_that_disagree_are_refused_at_the_field(sets, shown, words):
    msg = refused(sets)
    (path, text), = sets.items()
    assert msg.startswith(f"error: --set {path}={text}: field '{shown}': ") and words in msg, msg


def test_the_curve_must_give_torque_at_the_rated_speed():
    # 2100 rpm is the curve's last point, 0 N m: the governor droop from rated to high idle has no torque
    msg = refused({"engine.rated_speed_rpm": "2100", "engine.high_idle_rpm": "2150"})
    assert "field 'engine.full_load_Nm': gives no torque at the rated speed 2100 rpm" in msg


def test_disagreement_in_a_file_points_at_the_line_that_made_it(tmp_path):
    p = write(tmp_path / "m.toml", 'extends = "medium"\n\n[engine]\nrated_speed_rpm = 1800.0\nlow_idle_rpm = 1900.0\n')
    err = file_error(p)
    assert (err.file, err.line) == (str(p), 5)
    assert "field 'engine.low_idle_rpm': 1900 rpm is not below the rated speed 1800 rpm" in str(err)
    assert "low_idle_rpm = 1900.0" in str(err)  # the offending line of a valid TOML file is quoted


@pytest.mark.parametrize("pins, line, words", [
    # 0.9 m along the arm: the triangle gives 1.047 m of stroke over -38..45 deg, not the cylinder's 0.78 m
    ('extends = "medium"\n[linkage]\nlift_cylinder_arm_pin_m = [0.9, -0.15]', 3, ("field 'linkage.lift_cylinder_arm_pin_m': the pins give the lift "
     "cylinder a stroke of 1.047 m")),
    # frame pin level with the pivot, 1.5 m behind it: pivot and pins in line at lift angle 0
    ('extends = "medium"\n[linkage]\nlift_cylinder_frame_pin_m = [-1.5, 0.0]\nlift_cylinder_arm_pin_m = [0.6, 0.0]', 4,
     "the cylinder's line passes through the pivot at 0.0 deg"),
    # one pin of the tilt cylinder without the other
    ('extends = "medium"\n[linkage]\ntilt_cylinder_arm_pin_m = []', 3, "field 'linkage.tilt_cylinder_arm_pin_m': is needed with tilt_crank_pin_m"),
    # a pin of one number
    ('extends = "medium"\n[linkage]\ntilt_crank_pin_m = [0.15]', 3, "must be [x, y] (two numbers in metres), or []"),
])
def test_cylinder_pins_that_cannot_close_are_refused_at_their_field(tmp_path, pins, line, words):
    p = write(tmp_path / "m.toml", pins + "\n")
    err = file_error(p)
    assert words in str(err)
    assert err.line == line


def test_the_file_that_set_the_field_is_blamed_not_a_later_one_with_the_same_table(tmp_path):
    write(tmp_path / "base.toml", 'extends = "medium"\n[engine]\nlow_idle_rpm = 1900.0\n')
    p = write(tmp_path / "top.toml", 'extends = "base.toml"\n[engine]\ninertia_kgm2 = 3.0\n')
    err = file_error(p)
    assert err.file.endswith("base.toml") and err.line == 3


# ------------------------------------------------------------------------------ rated power and curve


def test_curve_peak_power_by_hand():
    # medium: the peak is the 1800 rpm point, 930 N m x 1800 rpm = 175.3 kW
    m = Machine()
    assert curve_peak_power_W(m.engine.full_load_rpm, m.engine.full_load_Nm) == pytest.approx(930 * 1800 * math.pi / 30)
    # a falling line T = 1000 - 0.5 n peaks inside its segment: n = 1000 rpm, 500 N m
    assert curve_peak_power_W([0.0, 2000.0], [1000.0, 0.0]) == pytest.approx(500 * 1000 * math.pi / 30)


def test_rated_power_far_from_the_curve_is_refused():
    msg = refused({"engine.rated_power_W": "40e3"})
    assert msg.startswith("error: --set engine.rated_power_W=40e3: field 'engine.rated_power_W': 40 kW, but the "
                          "full-load curve (full_load_rpm x full_load_Nm) peaks at 175.3 kW")
    assert "within 5%" in msg


def test_rated_power_within_five_percent_of_the_curve_passes():
    peak = 930 * 1800 * math.pi / 30  # |peak - rated| <= 5 % of rated: rated in [peak / 1.05, peak / 0.95]
    for p in (peak / 1.049, peak / 0.951):
        assert load_config("machine", None, {"engine.rated_power_W": repr(p)}).engine.rated_power_W == p
    for p in (peak / 1.051, peak / 0.949):
        refused({"engine.rated_power_W": repr(p)})


def test_a_curve_from_set_against_the_rated_power_of_the_file_blames_the_set():
    halved = "[280, 350, 440, 500, 525, 510, 465, 310, 155, 0]"
    msg = refused({"engine.full_load_Nm": halved})
    assert msg.startswith(f"error: --set engine.full_load_Nm={halved}: field 'engine.rated_power_W': 175 kW")


def test_a_rated_power_in_a_file_against_the_inherited_curve_blames_that_file(tmp_path):
    p = write(tmp_path / "m.toml", 'extends = "medium"\n[engine]\nrated_power_W = 40e3\n')
    err = file_error(p)
    assert (err.file, err.line) == (str(p), 3)
    assert "field 'engine.rated_power_W': 40 kW" in str(err)


# ------------------------------------------------------------------------------ where a mistake is


def test_set_mistakes_are_usage_errors_and_file_mistakes_are_not(tmp_path):
    for sets in ({"engine.nosuch": "1"}, {"engine": "3"}, {"engine.inertia_kgm2": "-1"}):
        with pytest.raises(SettingError):
            load_config("machine", None, sets)
    with pytest.raises(SettingError, match="no built-in machine 'mediun'"):  # a misspelt name
        load_config("machine", "mediun")
    assert not isinstance(file_error(tmp_path / "missing.toml"), UsageError)  # a file that is not there
    p = write(tmp_path / "m.toml", '[engine]\ninertia_kgm2 = -1\n')
    file_error(p)
    # a file error and a --set error together: the file must be fixed, so the whole is a file error
    with pytest.raises(ConfigError) as info:
        load_config("machine", p, {"tyres.mu_peak": "-1"})
    assert not isinstance(info.value, UsageError)
    assert "engine.inertia_kgm2" in str(info.value) and "--set tyres.mu_peak=-1" in str(info.value)


# ------------------------------------------------------------------------------ files that are not configs


SECRET = "hunter2-s3cret-token"


@pytest.mark.parametrize("text", [
    f"API_TOKEN={SECRET}\n",                    # an env file: not TOML
    f"PATH=/usr/bin\0API_TOKEN={SECRET}\0",     # /proc/self/environ's shape
    f"[{SECRET}]\n[{SECRET}]\n",                # tomllib would say: Cannot declare ('...',) twice
    f"x = 1\n{SECRET} = {{a = 1}}\n[{SECRET}.b]\n",  # ... Cannot mutate immutable namespace ...
    f"ok = 1\n\x01{SECRET}\n",                  # ... Found invalid character ...
])
def test_a_file_that_is_not_toml_is_never_echoed(tmp_path, text):
    write(tmp_path / "secrets.env", text)
    p = write(tmp_path / "m.toml", 'extends = "secrets.env"\n')
    err = file_error(p)
    msg = str(err)
    assert SECRET not in msg and "API_TOKEN" not in msg, msg
    assert msg.startswith(f"{tmp_path / 'secrets.env'}:") and "TOML syntax error" in msg
    assert err.span.source_line is None


def test_a_toml_file_that_is_not_a_config_quotes_only_the_offending_line(tmp_path):
    write(tmp_path / "other.toml", f'[tool]\npassword = "{SECRET}"\n')
    p = write(tmp_path / "m.toml", 'extends = "other.toml"\n')
    msg = str(file_error(p))
    assert "field 'tool': unknown field" in msg and "[tool]" in msg
    assert SECRET not in msg


@pytest.mark.skipif(not Path("/proc/self/environ").is_file(), reason="needs Linux /proc")
def test_extending_proc_self_environ_echoes_no_environment(tmp_path):
    p = write(tmp_path / "m.toml", 'extends = "/proc/self/environ"\n')
    msg = str(file_error(p))
    assert msg.startswith("/proc/self/environ:")
    leaked = [k for k, v in os.environ.items() if len(v) >= 6 and (v in msg or f"{k}=" in msg)]
    assert not leaked, msg


def test_a_file_over_the_size_limit_is_not_read(tmp_path):
    p = write(tmp_path / "big.toml", "# padding\n" * (MAX_BYTES // 10 + 1))
    assert "over 1048576 bytes" in str(file_error(p))


def test_the_error_a_sweep_records_does_not_echo_the_file(tmp_path):
    """What a sweep worker (local or Dask) puts in the table's ``error`` column: ``execute``'s error."""
    from ruledsl.run.spec import RunSpec
    from ruledsl.studies.executors import RunTask, execute

    write(tmp_path / "secrets.env", f"API_TOKEN={SECRET}\n")
    machine = write(tmp_path / "m.toml", 'extends = "secrets.env"\n')
    rules = Path(__file__).resolve().parents[2] / "rulesets" / "short_loading_cycle.rules"
    task = RunTask(run_id="r1", spec=RunSpec(ruleset=str(rules), plant="lumped", machine=str(machine),
                                             out=str(tmp_path / "r1")))
    result = execute(task)
    assert result["status"] == "failed" and result["summary"] is None
    assert "TOML syntax error" in result["error"] and str(tmp_path / "secrets.env") in result["error"]
    assert SECRET not in result["error"] and "API_TOKEN" not in result["error"]


def test_a_syntax_error_in_an_extended_file_says_who_extended_it(tmp_path):
    write(tmp_path / "base.toml", "[engine\n")
    p = write(tmp_path / "top.toml", 'extends = "base.toml"\n')
    assert f"(extended by {p})" in str(file_error(p))


def test_toml_nested_too_deeply_is_a_config_error(tmp_path):
    p = write(tmp_path / "deep.toml", "a = " + "[" * 100_000 + "\n")
    assert "nested too deeply" in str(file_error(p))


@pytest.mark.parametrize("kind, sets, shown", [
    ("site", {"pile.bulk_density_kg_m3": "0"}, "pile.bulk_density_kg_m3"),  # no material to dig
    ("machine", {"bucket.width_m": "5.0"}, "bucket.width_m"),  # far wider than the 2.75 m machine
    # 3.4 m^3 heaped in a 2.9 m x 0.3 m bucket needs a back wall over 3 x its depth
    ("machine", {"bucket.depth_m": "0.3"}, "bucket.heaped_volume_m3"),
    ("site", {"pile.carried_repose_drop_deg": "40"}, "pile.carried_repose_drop_deg"),  # no heap left
    ("machine", {"hydraulics.antistall_zero_rpm": "1200"}, "hydraulics.antistall_zero_rpm"),
])
def test_a_bucket_or_pile_that_cannot_be_modelled_is_refused_at_the_field(kind, sets, shown):
    assert shown in refused(sets, kind)


def test_empty_pins_give_the_constant_lever_whatever_the_stroke(tmp_path):
    from plants.components.linkage import LinkageModel

    p = write(tmp_path / "m.toml", 'extends = "medium"\n[hydraulics]\nlift = { count = 2, bore_m = 0.15, '
              'rod_m = 0.085, stroke_m = 0.7 }\n[linkage]\nlift_cylinder_frame_pin_m = []\nlift_cylinder_arm_pin_m = []\n')
    m = load_config("machine", p)
    link = LinkageModel.from_model(m.linkage, m.bucket, m.hydraulics)
    assert link.lift_geometry is None and link.tilt_geometry is not None
    assert link.levers(0.0, 0.0)[0] == pytest.approx(0.7 / (83 * math.pi / 180), rel=1e-12)
