"""The wheel-loader contract: one catalogue of inputs and signals that both plants offer.

A ruleset written against these names runs unchanged on the lumped and the planar plant.  Values
are SI (angles in rad, speeds in m/s and rad/s); rule files may write deg, rpm, km/h.

``sensed=True`` marks what a human operator can see, hear or feel from the cab.  Everything else
is telemetry for the report, which a rule may read only with ``allow unsensed``.
"""

from __future__ import annotations

import math

from ruledsl.plant.interface import Input, Kpi, PlantSpec, Signal

from . import hooks
from .gym import WheelLoaderTask
from .report.kpis import cycle_kpis

__all__ = [
    "GEARS",
    "HEADLINE",
    "INPUTS",
    "SIGNALS",
    "derived_kpis",
    "sensed_names",
    "signal_names",
    "telemetry_names",
    "wheel_loader_spec",
]

GEARS = ("F1", "F2", "F3", "F4", "N", "R1", "R2", "R3", "R4")
PI = math.pi
BIG = 1e9

INPUTS: tuple[Input, ...] = (
    Input("throttle", "1", 0.0, 1.0, 0.0, "accelerator pedal, 0 released .. 1 floored"),
    Input("brake", "1", 0.0, 1.0, 0.0, "service brake pedal, 0 released .. 1 full"),
    Input("steer", "1", -1.0, 1.0, 0.0, "steering: articulation rate command, + turns left"),
    Input("lift", "1", -1.0, 1.0, 0.0, "lift lever, + raises the arm, - lowers"),
    Input("tilt", "1", -1.0, 1.0, 0.0, "tilt lever, + rolls the bucket back, - dumps"),
    Input("gear", "", 0.0, 0.0, "N", "gear selector", choices=GEARS),
)


def _s(name, unit, low, high, doc, kind="float"):
    return Signal(name, unit, float(low), float(high), True, doc, kind)


def _t(name, unit, low, high, doc, kind="float"):
    return Signal(name, unit, float(low), float(high), False, doc, kind)


SIGNALS: tuple[Signal, ...] = (
    # --- sensed: what the operator sees, hears and feels
    _s("speed", "m/s", -15, 15, "machine speed over ground, + forward"),
    _s("wheel_slip", "1", 0, 1, "relative wheel slip (felt and seen): (v_wheel - v) / max(|v_wheel|, |v|)"),
    _s("engine_speed", "rad/s", 0, 300, "engine speed (heard)"),
    _s("lift_angle", "rad", -PI / 2, PI / 2, "lift arm angle from horizontal, + raised"),
    _s("bucket_angle", "rad", -PI, PI, "global angle of the bucket bottom (cutting edge angle), + rolled back"),
    _s("edge_x", "m", -BIG, BIG, "cutting edge x relative to the pile toe, + into the pile"),
    _s("edge_y", "m", -BIG, BIG, "cutting edge height above the ground"),
    _s("edge_depth", "m", 0, BIG, "cutting edge depth below the pile surface, 0 outside the pile"),
    _s("edge_in_pile", "1", 0, 1, "the cutting edge is inside the pile", "bool"),
    _s("edge_bearing", "rad", -PI, PI, "delta: direction of the cutting edge's velocity from horizontal"),
    _s("pile_slope", "rad", 0, PI / 2, "epsilon: slope angle of the pile face in front of the bucket"),
    _s("attack_angle", "rad", -PI, PI, "gamma: cutting edge against its velocity"),
    _s("clearance_angle", "rad", -PI, PI, "alpha: bucket bottom against the pile surface"),
    _s("bucket_to_slope", "rad", -PI, PI, "bucket angle relative to the pile slope"),
    _s("bucket_fill", "1", 0, 1.5, "visual estimate of the bucket load, fraction of rated (heaped) volume"),
    _s("bucket_tilted_back", "1", 0, 1, "the bucket is fully rolled back (at its stop)", "bool"),
    _s("bucket_dumped", "1", 0, 1, "the bucket is fully dumped (at its dump stop)", "bool"),
    _s("lift_at_top", "1", 0, 1, "the lift arm is at its upper stop", "bool"),
    _s("lift_at_bottom", "1", 0, 1, "the lift arm is at its lower stop (bucket on the ground)", "bool"),
    _s("bucket_height", "m", -BIG, BIG, "height of the bucket hinge pin above the ground"),
    _s("heading", "rad", -BIG, BIG, "heading of the front frame (top view), + counter-clockwise"),
    _s("articulation", "rad", -1.0, 1.0, "articulation angle between front and rear frame, + left"),
    _s("distance_to_pile", "m", -BIG, BIG, "distance from the cutting edge to the pile toe along the heading"),
    _s("distance_to_truck", "m", -BIG, BIG, "distance from the cutting edge to the truck's near side"),
    _s("bucket_over_truck", "1", 0, 1, "the bucket is above the truck body and higher than its side", "bool"),
    _s("pile_bearing", "rad", -PI, PI, "direction to the dig point on the pile seen from the cab, relative to the heading, + left"),
    _s("truck_bearing", "rad", -PI, PI, "direction to the truck's body centre seen from the cab, relative to the heading, + left"),
    _s("gear_engaged", "1", 0, 1, "the selected gear is engaged (no shift in progress)", "bool"),
    # --- telemetry: for the report only
    _t("engine_torque", "N*m", -BIG, BIG, "engine brake torque"),
    _t("power_engine", "W", -BIG, BIG, "engine brake power"),
    _t("power_drivetrain", "W", -BIG, BIG, "power into the drive train (converter pump)"),
    _t("power_hydraulics", "W", -BIG, BIG, "power into the working hydraulics (pump shaft)"),
    _t("fuel_rate", "kg/s", 0, BIG, "fuel mass flow"),
    _t("converter_slip", "1", -BIG, BIG, "torque converter slip 1 - speed ratio"),
    _t("converter_speed_ratio", "1", -BIG, BIG, "torque converter turbine/pump speed ratio"),
    _t("pump_displacement", "m^3", 0, BIG, "hydraulic pump displacement per revolution"),
    _t("pump_pressure", "Pa", 0, BIG, "hydraulic pump pressure"),
    _t("lift_pressure", "Pa", 0, BIG, "lift cylinder head-side pressure"),
    _t("tilt_pressure", "Pa", 0, BIG, "tilt cylinder pressure"),
    _t("tractive_force", "N", -BIG, BIG, "tyre tractive force, sum of all wheels"),
    _t("digging_force", "N", -BIG, BIG, "horizontal resistance of the pile on the bucket"),
    _t("payload_mass", "kg", 0, BIG, "mass of material in the bucket"),
    _t("delivered_mass", "kg", 0, BIG, "mass of material dumped into the truck so far"),
    _t("x", "m", -BIG, BIG, "machine position, top view"),
    _t("y", "m", -BIG, BIG, "machine position, top view"),
)


def signal_names() -> list[str]:
    return [s.name for s in SIGNALS]


def sensed_names() -> list[str]:
    return [s.name for s in SIGNALS if s.sensed]


def telemetry_names() -> list[str]:
    return [s.name for s in SIGNALS if not s.sensed]


#: The wheel loader's headline KPIs, in the order studies show them; the first four are the columns
#: of ``ruledsl run``'s result table, and the spread over operators reports those marked so.
HEADLINE = (
    Kpi("cycle_time_s", "time", "s", table=True, spread=True),
    Kpi("fill_time_s", "fill", "s", table=True, spread=True),
    Kpi("payload_kg", "payload", "t", scale=1e-3, table=True, spread=True),
    Kpi("fill_factor"),
    Kpi("fuel_g", "fuel", "g", digits=1, table=True, spread=True),
    Kpi("fuel_per_tonne_g", spread=True),
    Kpi("energy_drivetrain_kJ"),
    Kpi("energy_hydraulics_kJ"),
    Kpi("mean_engine_speed_rpm", spread=True),
)


def derived_kpis(cols) -> dict[str, float]:
    """Fuel per tonne from a summary's fuel and payload (a comparison's mean summaries lack it)."""
    pay, fuel = cols.get("payload_kg"), cols.get("fuel_g")
    if isinstance(pay, (int, float)) and isinstance(fuel, (int, float)) and pay > 0:
        return {"fuel_per_tonne_g": fuel / (pay / 1000.0)}
    return {}


def wheel_loader_spec(name: str, max_step: float, doc: str = "", **extra) -> PlantSpec:
    """The PlantSpec of a wheel-loader plant: the shared catalogue plus the plant's own settings.

    Builds without importing scipy, pymunk, pydantic or matplotlib (the hooks of
    :mod:`plants.hooks` import them when called), so ``ruledsl check`` stays fast.  ``extra``
    passes ``kpis``, ``figures``, ``config_loader``, ``task`` (and anything PlantSpec gains) through.
    """
    extra.setdefault("kpis", cycle_kpis)
    extra.setdefault("figures", hooks.draw_figures)
    extra.setdefault("config_loader", hooks.load_config)
    extra.setdefault("compare_figures", hooks.draw_comparison)
    extra.setdefault("task", WheelLoaderTask)
    extra.setdefault("config_names", hooks.config_names)
    extra.setdefault("headline", HEADLINE)
    extra.setdefault("derived_kpis", derived_kpis)
    extra.setdefault("default_machine", hooks.default_machine)
    extra.setdefault("default_site", hooks.default_site)
    return PlantSpec(
        name=name,
        signals=SIGNALS,
        inputs=INPUTS,
        max_step=max_step,
        machine_model=hooks.machine_model,  # imported when asked for, so reading the spec skips pydantic
        site_model=hooks.site_model,
        doc=doc,
        **extra,
    )
