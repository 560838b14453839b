"""The lumped plant: interface conformance, energy balance, hydraulic cycle time, converter variants.

Reference values come from the sheet (docs/sources.md) and hand calculations, never
from the program's own output.  The whole V-cycle is driven by the scripted operator of
``tests/plants/scripted.py`` (the rule-based operator has its own tests).
"""

from __future__ import annotations

import itertools
import math

import pytest

from plants.components.converter import ConverterModel, stall_point
from plants.components.engine import RPM, EngineModel
from plants.lumped import LumpedPlant
from plants.machine import Machine, Site
from ruledsl.errors import PlantError
from ruledsl.plant.conformance import check_plant

from .scripted import run_cycle

DEG = math.pi / 180
H = 0.02


def _u(**kw):
    u = {"throttle": 0.0, "brake": 0.0, "steer": 0.0, "lift": 0.0, "tilt": 0.0, "gear": "N"}
    u.update(kw)
    return u


def test_check_plant_passes_idle_and_working():
    check_plant(LumpedPlant, steps=60, h=H)

    def script(k, spec):
        return _u(throttle=1.0, gear="F1", lift=0.5 if k > 20 else 0.0, tilt=-0.3, steer=0.4)

    check_plant(LumpedPlant, steps=120, h=H, input_script=script)
    check_plant(LumpedPlant, steps=20, h=LumpedPlant.spec.max_step)


def test_registered_under_the_entry_point_and_bad_integrator():
    from ruledsl.plant.interface import load_plant

    assert load_plant("lumped") is LumpedPlant
    with pytest.raises(PlantError):
        LumpedPlant(integrator="euler")


def test_idle_machine_stands_still_at_low_idle():
    p = LumpedPlant()
    p.reset(Machine(), Site())
    for _ in range(100):
        r = p.step(_u(), H)
    assert r.signals["speed"] == pytest.approx(0.0, abs=1e-9)
    assert r.signals["engine_speed"] / RPM == pytest.approx(750, rel=0.01)
    # idle fuel: Willans P0 at 750 rpm = 0.12 * 175 kW * (750/1800)^2 / (0.45 * 42.8 MJ/kg), plus pump drag
    p0 = 0.12 * 175e3 * (750 / 1800) ** 2 / (0.45 * 42.8e6)
    assert p0 <= r.telemetry["fuel_rate"] <= 1.2 * p0


@pytest.fixture(scope="module")
def cycle():
    res, op, _ins = run_cycle(LumpedPlant(), Machine(), Site())
    assert res[-1].status == "ok", res[-1].reason
    assert op.phase == "done", op.marks
    return res, op


def test_energy_balance_of_a_whole_cycle(cycle):
    """Engine work = drive train + hydraulics + the engine's kinetic energy change, within 1 %.

    Integrated from the sampled telemetry (trapezoid at the 50 Hz operator rate), the way a report
    would, and independently from the plant's own integrals.
    """
    res, _ = cycle
    j = Machine().engine.inertia_kgm2

    def integral(name):
        return sum(0.5 * (a.telemetry[name] + b.telemetry[name]) * (b.t - a.t) for a, b in itertools.pairwise(res))

    e_eng, e_drive, e_hyd = integral("power_engine"), integral("power_drivetrain"), integral("power_hydraulics")
    w0, w1 = res[0].signals["engine_speed"], res[-1].signals["engine_speed"]
    d_kin = 0.5 * j * (w1 * w1 - w0 * w0)
    assert e_eng > 1e5
    assert e_drive + e_hyd + d_kin == pytest.approx(e_eng, rel=0.01)
    info = res[-1].info
    assert info["energy_drivetrain_J"] + info["energy_hydraulics_J"] + d_kin == pytest.approx(
        info["energy_engine_J"], rel=0.01)


def test_scripted_cycle_lands_in_the_sheet_bands(cycle):
    """Section 8 bands for the physics under a simple scripted operator.

    The script pushes, eases off on slip, lifts at depth and curls as the bucket fills, with none of
    the operator model's attitude or velocity-vector control; it brings out a bucket of at least 0.8
    of rated (the hard payload band is the operator model's, asserted in
    tests/rulesets/test_short_loading_cycle_lumped.py).
    """
    res, op = cycle
    m = Machine()
    t_fill = op.marks["retract"] - op.marks["fill"]
    assert 3.0 <= t_fill <= 8.0
    delivered = res[-1].telemetry["delivered_mass"]
    assert delivered <= 0.5 * m.chassis.tipping_load_full_turn_kg
    fill_factor = delivered / (m.bucket.heaped_volume_m3 * Site().pile.bulk_density_kg_m3)
    assert 0.8 <= fill_factor <= 1.05
    in_fill = [r for r in res if op.marks["fill"] <= r.t <= op.marks["retract"]]
    assert max(r.telemetry["power_engine"] for r in in_fill) >= 0.9 * m.engine.rated_power_W
    stall_rpm = [r.signals["engine_speed"] / RPM for r in in_fill if r.telemetry["power_engine"] > 150e3]
    # By hand: converter stalled and pump at relief take (n/76)^2 + 25 MPa x 128 cm^3 / (2 pi 0.9) N m,
    # which meets the full-load curve at about 1610 rpm (1009 against 1020 N m at 1600 rpm).  Below that
    # stall point the engine gives 150 kW only while it climbs back up its full-load curve from a dip at
    # lower power (the script's pedal lifts on slip and comes back), and no lower than where that curve
    # gives 150 kW: 1373 rpm (1043 N m, between 1000 N m at 1200 rpm and 1050 at 1400 rpm), 0.853 x 1610.
    eng = EngineModel.from_model(m.engine)
    lo, hi = 1200 * RPM, 1600 * RPM
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if eng.full_load(mid) * mid < 150e3 else (lo, mid)
    assert hi / RPM == pytest.approx(1373.0, abs=0.5)
    assert stall_rpm and hi / RPM <= min(stall_rpm) and max(stall_rpm) <= 1950
    # The dip itself is bounded by the anti-stall: at 0.9 x low idle (675 rpm) the pump may take at most
    # (675 - 650) / (1100 - 650) of its 566 N m, 31 N m, and the stalled converter (675/76)^2 = 79 N m,
    # against the 560 N m the engine gives there: no load of the fill can hold it that low.
    assert min(r.signals["engine_speed"] for r in in_fill) >= 0.9 * m.engine.low_idle_rpm * RPM
    fuel_g = res[-1].info["fuel_kg"] * 1e3
    assert 70 <= fuel_g <= 130
    share = res[-1].info["energy_hydraulics_J"] / res[-1].info["energy_engine_J"]
    assert 0.25 <= share <= 0.45
    assert 20.0 <= res[-1].t <= 45.0  # the scripted cycle (not the operator model's) within the hard band
    assert max(abs(r.signals["wheel_slip"]) for r in in_fill) > 0.05  # slip is reachable in the pile


def test_empty_hydraulic_cycle_time_in_band():
    from plants.procedures import empty_hydraulic_cycle

    # standing at full throttle, bucket first rolled back fully (the SAE dump time starts there)
    total, parts = empty_hydraulic_cycle(LumpedPlant(), Machine(), Site(), h=H)
    # 10.5 s on the LiuGong 856III sheet; band 9.5-12 s; raise ~6.5 s by hand (27.6 l at 255 l/min)
    assert 9.5 <= total <= 12.0, parts
    assert 5.5 <= parts[0] <= 7.5 and 1.0 <= parts[1] <= 2.0 and 2.5 <= parts[2] <= 4.0


def test_weak_converter_stalls_higher_with_lower_rimpull_in_the_plant():
    """Full throttle in F1 against the brakes: the engine settles at the converter's stall point."""
    def stall(machine):
        p = LumpedPlant()
        p.reset(machine, Site())
        for _ in range(200):  # 4 s: engaged after 0.6 s, then the engine settles
            r = p.step(_u(throttle=1.0, brake=1.0, gear="F1"), H)
        return r

    m = Machine()
    weak = Machine()
    weak.converter.K_scale = 1.16
    r0, r1 = stall(m), stall(weak)
    # the brakes hold: 180 kN m at full pedal against 2.6 * 624 * 86 * 0.85 = 119 kN m of stall torque
    # at the wheels (tests/plants/test_lumped_physics.py checks that nothing creeps)
    assert abs(r0.signals["speed"]) < 1e-6
    w_hand, _ = stall_point(EngineModel.from_model(m.engine), ConverterModel.from_model(m.converter))
    # the LS pump's standby torque makes the plant settle a little below the pure converter stall speed
    assert r0.signals["engine_speed"] == pytest.approx(w_hand, rel=0.02)
    assert r1.signals["engine_speed"] > r0.signals["engine_speed"]
    # rimpull the tyres would get: turbine torque at stall = pump power / speed * TR(0)
    rim0 = r0.telemetry["power_drivetrain"] / r0.signals["engine_speed"]
    rim1 = r1.telemetry["power_drivetrain"] / r1.signals["engine_speed"]
    assert rim1 < 0.85 * rim0


def test_weak_converter_runs_the_same_script_with_higher_engine_speed_and_a_longer_cycle():
    """The same pedal through a weaker converter: the engine runs faster and the machine pushes less,
    so the cycle takes longer.  Fuel is not asserted here: at a fixed pedal the weaker converter also
    absorbs less engine power; the paper's higher fuel comes from the operator pressing harder to
    make up for it, which the operator model's test asserts
    (tests/rulesets/test_short_loading_cycle_lumped.py)."""
    m0, m1 = Machine(), Machine()
    m1.converter.K_scale = 1.16
    out = []
    for m in (m0, m1):
        res, op, _ = run_cycle(LumpedPlant(), m, Site())
        assert op.phase == "done"
        mean_w = sum(r.signals["engine_speed"] for r in res) / len(res)
        out.append((mean_w, res[-1].info["fuel_kg"], res[-1].t))
    assert out[1][0] > out[0][0]
    assert out[1][2] > out[0][2]


def test_signals_geometry_at_start():
    p = LumpedPlant()
    r = p.reset(Machine(), Site())
    s = r.signals
    # edge -0.8 + 3 cos(-36 deg) + 1.2 ahead of the machine at x = 0 (the arm pivot 0.8 m behind the
    # front axle), toe at 10 m
    ahead = -0.8 + 3.0 * math.cos(-36 * DEG) + 1.2
    assert s["edge_x"] == pytest.approx(ahead - 10.0, abs=0.02)
    assert s["distance_to_pile"] == pytest.approx(10.0 - ahead, abs=0.02)
    assert s["edge_in_pile"] == 0.0 and s["edge_depth"] == 0.0
    assert s["pile_slope"] == pytest.approx(36 * DEG)
    assert s["bucket_angle"] == pytest.approx(0.0, abs=1e-12)
    assert s["clearance_angle"] == pytest.approx(36 * DEG) and s["bucket_to_slope"] == pytest.approx(-36 * DEG)
    assert s["pile_bearing"] == pytest.approx(0.0, abs=1e-12)
    assert 0 < s["truck_bearing"] < math.pi / 2  # the truck is ahead-left, at 45 deg in the V
    assert s["gear_engaged"] == 1.0 and s["lift_at_bottom"] == 0.0


def test_failures_are_reported_not_raised():
    p = LumpedPlant()
    p.reset(Machine(), Site())
    p._x[0] = math.nan  # a corrupted state must come back as a failure with a reason
    r = p.step(_u(), H)
    assert r.status == "failed" and "finite" in r.reason
    with pytest.raises(PlantError):
        p.step(_u(), H)
    p.reset(Machine(), Site())
    assert p.step(_u(), H).status == "ok"


def test_tipping_with_an_overload_out_of_the_pile():
    p = LumpedPlant()
    p.reset(Machine(), Site())
    # fill the bucket far beyond the tipping load (20 m3 of gravel) at the top
    p._x[7] = 20.0 / 1.6 * 1.6
    p._x[5] = 0.0
    r = p.step(_u(), H)
    assert r.status == "failed" and "tipped" in r.reason


def test_imex_agrees_with_a_radau_integration_of_the_same_model():
    """A time-scripted approach and dig (no signal-triggered events): fuel, fill and position agree."""
    def script(k):
        t = k * H
        if t < 2.0:
            return _u(throttle=0.7, gear="F1")
        return _u(throttle=1.0, gear="F1", lift=0.5 if t > 3.0 else 0.0, tilt=1.0 if t > 4.0 else 0.0)

    site = Site()
    site.pile.toe_x_m = 4.1  # the pile 1.3 m ahead of the edge (2.8 m ahead of the axle): digging after ~2 s
    out = {}
    for integ in ("imex", "radau"):
        p = LumpedPlant(integrator=integ, rtol=1e-5)
        r = p.reset(Machine(), site)
        for k in range(225):
            r = p.step(script(k), H)
            assert r.status == "ok", r.reason
        out[integ] = (r.info["fuel_kg"], r.telemetry["payload_mass"], r.telemetry["x"], r.info["energy_engine_J"])
    assert out["imex"][1] > 2000  # it really dug
    for a, b in zip(out["imex"], out["radau"]):
        assert a == pytest.approx(b, rel=0.01)


def test_a_steady_turn_follows_the_articulated_kinematics():
    """Full articulation, then steady driving: path length over heading change = the hand radius."""
    p = LumpedPlant()
    p.reset(Machine(), Site())
    for _ in range(100):  # 2 s of full left steer while pulling away: reaches the 38 deg stop
        r = p.step(_u(throttle=0.5, gear="F1", steer=1.0), H)
    phi = r.signals["articulation"]
    assert phi == pytest.approx(38 * DEG, abs=1.5 * DEG)
    psi0, s = r.signals["heading"], 0.0
    for _ in range(250):
        v0 = r.signals["speed"]
        r = p.step(_u(throttle=0.5, gear="F1"), H)
        s += 0.5 * (v0 + r.signals["speed"]) * H
    half = 3.25 / 2
    radius = (half * math.cos(phi) + half) / math.sin(phi)
    assert s / (r.signals["heading"] - psi0) == pytest.approx(radius, rel=0.01)


def test_a_machine_that_cannot_be_modelled_is_a_plant_error():
    # high idle below the rated speed: no governor droop.  The model refuses it
    # (tests/plants/test_config_checks.py); model_copy skips validation, as a caller may
    m = Machine()
    m = m.model_copy(update={"engine": m.engine.model_copy(update={"high_idle_rpm": 1700.0})})
    with pytest.raises(PlantError, match="high idle"):
        LumpedPlant().reset(m, Site())


def test_the_truck_sits_on_the_second_leg_of_the_v():
    """distance_to_truck at the start, by hand from the documented geometry (docs/plants.md)."""
    r = LumpedPlant().reset(Machine(), Site())
    a = 45 * DEG
    c = (8.0 + 1.25) * math.cos(a), (8.0 + 1.25) * math.sin(a)  # body centre: near side 8 m out, 2.5 m wide
    ex = Site().pile.toe_x_m + r.signals["edge_x"]  # cutting edge, world x (y = 0)
    qn = abs((ex - c[0]) * math.cos(a) + (0 - c[1]) * math.sin(a)) - 1.25
    qt = abs(-(ex - c[0]) * math.sin(a) + (0 - c[1]) * math.cos(a)) - 2.5
    assert r.signals["distance_to_truck"] == pytest.approx(math.hypot(max(qn, 0), max(qt, 0)), rel=1e-9)
    assert r.signals["bucket_over_truck"] == 0.0


def test_dumping_over_the_truck_delivers_the_load_and_conserves_mass():
    p = LumpedPlant()
    p.reset(Machine(), Site())
    link, par = p._p.link, p._p
    a = 45 * DEG
    lx, _ = link.load_centre(link.lift_max, link.tilt_max)
    x = p._x
    x[5], x[6] = link.lift_max, link.tilt_max
    x[8] = par.truck_c[0] - lx * math.cos(a)
    x[9] = par.truck_c[1] - lx * math.sin(a)
    x[10] = a
    x[7] = 3.0  # m^3, within what a rolled-back bucket keeps (1.05 x 3.4)
    m0 = 3.0 * 1600.0
    r = p.step(_u(brake=1.0), H)
    assert r.signals["bucket_over_truck"] == 1.0
    for _ in range(150):  # full throttle in N: the pump at high idle dumps in ~1.5 s
        r = p.step(_u(throttle=1.0, brake=1.0, tilt=-1.0), H)
    assert r.signals["bucket_dumped"] == 1.0
    delivered, spilled, left = r.telemetry["delivered_mass"], r.info["spilled_kg"], r.telemetry["payload_mass"]
    assert delivered + spilled + left == pytest.approx(m0, rel=1e-9)
    assert delivered > 0.97 * m0 and spilled < 1e-6 * m0
