"""Components against hand calculations, limits and conservation (reference sheet figures)."""

from __future__ import annotations

import itertools
import math

import pytest

from plants.components.brakes import brake_torque
from plants.components.bucket import BucketSection
from plants.components.converter import ConverterModel, stall_point
from plants.components.engine import RPM, EngineModel
from plants.components.hydraulics import STANDBY_FLOW, HydraulicsModel, pump_torque
from plants.components.linkage import DEG, LinkageModel
from plants.components.pile import SLUMP_TIME, PileModel, fee_factors
from plants.components.steering import articulation_rate, heading_rate, turning_radius
from plants.components.transmission import Shifter, TransmissionModel
from plants.components.tyre import axle_loads, slip, traction
from plants.machine import Machine, Site
from plants.tables import Table, smoothstep

M = Machine()
ENG = EngineModel.from_model(M.engine)
CONV = ConverterModel.from_model(M.converter)


def test_table_interpolates_and_holds_ends():
    t = Table.of([0, 1, 3], [0, 10, 30])
    assert t(0.5) == 5.0 and t(2.0) == 20.0 and t(-1) == 0.0 and t(9) == 30.0
    assert smoothstep(0.5, 0, 1) == 0.5 and smoothstep(2, 0, 1) == 1.0 and smoothstep(0.25, 1, 0) == pytest.approx(0.84375)


def test_smoothstep_is_the_rule_languages_step_bit_for_bit():
    """The plant's own copy of the cubic STEP does the language's float operations exactly."""
    from ruledsl.lang.blends import step

    xs = [i / 37.0 - 1.0 for i in range(120)]
    for x0, x1 in [(0.0, 1.0), (1.0, 0.0), (-0.3, 0.7), (0.5, 0.5), (2.0, 2.5)]:
        for x in xs:
            assert smoothstep(x, x0, x1) == step(x, x0, 0.0, x1, 1.0), (x, x0, x1)


def test_full_load_curve_and_rated_power():
    # 930 N m at 1800 rpm: 930 * 1800 * pi / 30 = 175.3 kW, the rated power of the sheet
    assert ENG.max_torque(1800 * RPM) * 1800 * RPM == pytest.approx(175.3e3, rel=1e-3)
    assert ENG.max_torque(1400 * RPM) == 1050.0
    assert ENG.max_torque(2100 * RPM) == 0.0


def test_governor_droop_is_the_governed_branch_at_full_throttle():
    # droop 930 N m over 300 rpm: the line through high idle coincides with the curve at 1900 and 2000
    for rpm in (1900, 2000):
        assert ENG.demand(1.0, rpm * RPM) == pytest.approx(ENG.max_torque(rpm * RPM), rel=1e-9)
    # part throttle: set-point 750 + 0.5 * 1350 = 1425 rpm; 50 rpm below it the droop asks 3.1*50 N m
    assert ENG.demand(0.5, 1375 * RPM) == pytest.approx(930 / 300 * 50, rel=1e-9)
    # above the set-point the governor cuts fuel down to the motoring drag (60 N m at rated speed)
    assert ENG.demand(0.0, 1800 * RPM) == pytest.approx(-60.0)


def test_willans_bsfc_at_full_load_and_part_load():
    w = 1800 * RPM
    full = ENG.bsfc(ENG.max_torque(w), w) * 3.6e9
    # by hand: (175.3 + 0.12*175) kW / (0.45 * 42.8 MJ/kg) per 175.3 kW -> 209 g/kWh
    assert 205 <= full <= 215
    quarter = ENG.bsfc(0.25 * ENG.max_torque(w), w) * 3.6e9
    assert 260 <= quarter <= 300  # "about 280 g/kWh at 25 % load" (sheet 1.2)
    assert ENG.fuel_rate(-60.0, 0.0) == 0.0


def test_converter_stall_point_matches_the_sheet():
    w, tp = stall_point(ENG, CONV)
    assert w / RPM == pytest.approx(1899, rel=0.02)
    assert tp == pytest.approx(624, rel=0.02)
    # stall rimpull = TR(0) * tau_p * ratio_F1 * eta / r = 2.6 * 624 * 86 * 0.85 / 0.78 = 152 kN
    tr = TransmissionModel.from_model(M.transmission)
    rimpull = tr.wheel_torque(CONV.torques(w, 0.0)[1], tr.ratio("F1")) / M.tyres.rolling_radius_m
    assert rimpull == pytest.approx(152e3, rel=0.02)


def test_weak_converter_stalls_higher_with_less_rimpull():
    weak = M.model_copy(deep=True)
    weak.converter.K_scale = 1.16
    cw = ConverterModel.from_model(weak.converter)
    w0, t0 = stall_point(ENG, CONV)
    w1, t1 = stall_point(ENG, cw)
    assert w1 > w0 and t1 < t0
    assert w1 / RPM == pytest.approx(1943, rel=0.02) and t1 == pytest.approx(487, rel=0.02)
    assert t1 / t0 == pytest.approx(0.78, abs=0.02)  # rimpull -22 % (sheet 4.1)


@pytest.mark.parametrize("sr", [0.0, 0.1, 0.35, 0.5, 0.8, 0.9, 0.95, 0.98])
def test_converter_power_in_equals_out_plus_loss(sr):
    wp = 1700 * RPM
    tp, tt = CONV.torques(wp, sr * wp)
    p_in, p_out = tp * wp, tt * sr * wp
    loss = CONV.power_loss(wp, sr * wp)
    assert p_in == pytest.approx(p_out + loss, rel=1e-12)
    assert loss >= 0.0
    assert p_out / p_in == pytest.approx(CONV.TR(sr) * sr if sr <= 0.95 else sr, rel=1e-9)  # efficiency = TR * SR
    # pump torque (n/K)^2 with n in rpm
    if sr <= 0.95:
        assert tp == pytest.approx((1700 / CONV.K(sr)) ** 2, rel=1e-12)


def test_converter_coupling_beyond_the_table_reaches_zero_at_sr_1():
    wp = 1500 * RPM
    assert CONV.torques(wp, wp)[0] == pytest.approx(0.0, abs=1e-9)
    assert CONV.torques(wp, 1.02 * wp)[0] < 0.0  # the wheels drive the engine


def test_transmission_ratios_and_shift_time():
    tr = TransmissionModel.from_model(M.transmission)
    # top speed in F1 at 1950 rpm turbine: 1950 rpm / 86 * 0.78 m = 6.7 km/h (sheet 1.3)
    v = 1950 * RPM / tr.ratio("F1") * 0.78 * 3.6
    assert v == pytest.approx(6.7, abs=0.05)
    assert tr.ratio("R2") == -46 and tr.ratio("N") == 0
    sh = Shifter(0.6)
    sh.select("F1")
    assert sh.engaged == "N" and not sh.in_gear
    for _ in range(29):
        sh.advance(0.02)
    assert not sh.in_gear
    sh.advance(0.02)
    assert sh.engaged == "F1" and sh.in_gear
    sh.select("N")
    assert sh.engaged == "N" and sh.in_gear


def test_traction_saturates_at_mu_fz():
    fz = 200e3
    assert traction(5.0, fz, 0.6, 0.07) == pytest.approx(0.6 * fz, rel=1e-12)
    assert traction(-5.0, fz, 0.6, 0.07) == pytest.approx(-0.6 * fz, rel=1e-12)
    # one slip constant: 1 - 1/e of the peak
    assert traction(0.07, fz, 0.6, 0.07) == pytest.approx(0.6 * fz * (1 - math.exp(-1)), rel=1e-12)
    forces = [traction(s / 100, fz, 0.6, 0.07) for s in range(101)]
    assert all(b >= a for a, b in itertools.pairwise(forces)) and max(forces) <= 0.6 * fz
    assert slip(1.2, 1.0) == pytest.approx(0.2 / 1.2) and slip(1.0, 0.0) == 1.0 and slip(0.0, 0.0) == 0.0


def test_pitch_balance_moves_load_to_the_front_axle():
    m, a, L = 20000.0, 1.8, 3.25
    f0, r0 = axle_loads(m, a, 1.3, L)
    assert r0 == pytest.approx(m * 9.81 * a / L) and f0 + r0 == pytest.approx(m * 9.81)
    # 5 t in the bucket 4 m ahead of the front axle: rear loses 5000*9.81*4/3.25 = 60.4 kN
    f1, r1 = axle_loads(m, a, 1.3, L, bucket_load=5000 * 9.81, bucket_x=4.0)
    assert r0 - r1 == pytest.approx(5000 * 9.81 * 4.0 / L)
    assert f1 - f0 == pytest.approx(5000 * 9.81 + 5000 * 9.81 * 4.0 / L)
    # the pile pushing the bucket down loads the front axle further; braking (ax < 0) too
    f2, _ = axle_loads(m, a, 1.3, L, bucket_load=5000 * 9.81, bucket_x=4.0, pile_fy=30e3, edge_x=4.5)
    f3, _ = axle_loads(m, a, 1.3, L, ax=-2.0)
    assert f2 > f1 and f3 > f0


def test_brake_opposes_rotation_and_saturates():
    assert brake_torque(120e3, 1.0, 5.0) == pytest.approx(120e3)
    assert brake_torque(120e3, 0.5, -5.0) == pytest.approx(-60e3)
    assert brake_torque(120e3, 1.0, 0.0) == 0.0 and brake_torque(120e3, 0.0, 3.0) == 0.0


def test_pump_torque_is_p_d_over_2pi_eta():
    assert pump_torque(25e6, 128e-6, 0.9) == pytest.approx(25e6 * 128e-6 / (2 * math.pi * 0.9))
    hyd = HydraulicsModel.from_model(M.hydraulics, ENG.w_high_idle)
    link = LinkageModel.from_model(M.linkage, M.bucket, M.hydraulics)
    w = 2000 * RPM
    st = hyd.operate(w, 1.0, 0.0, 200e3, 0.0, 0.0, 0.0, link)
    assert st.displacement <= M.hydraulics.displacement_m3 * (1 + 1e-12)
    assert st.torque == pytest.approx(st.pressure * st.displacement / (2 * math.pi * 0.9), rel=1e-12)
    # full flow at 2000 rpm: 128 cm3 * 2000/60 * 0.95 = 4.05 l/s, shared with nothing
    assert st.flow == pytest.approx(128e-6 * 2000 / 60 * 0.95, rel=1e-9)
    # LS: pump pressure = load pressure + margin; load pressure = torque / (lever * area)
    p_load = 200e3 / (link.lift_lever * 2 * math.pi / 4 * 0.15**2)
    assert st.pressure == pytest.approx(p_load + 2e6, rel=1e-9)


def test_flow_sharing_and_relief():
    hyd = HydraulicsModel.from_model(M.hydraulics, ENG.w_high_idle)
    link = LinkageModel.from_model(M.linkage, M.bucket, M.hydraulics)
    w = 1200 * RPM
    both = hyd.operate(w, 1.0, 1.0, 100e3, 20e3, 0.0, 0.0, link)
    alone = hyd.operate(w, 1.0, 0.0, 100e3, 20e3, 0.0, 0.0, link)
    assert both.flow == pytest.approx(hyd.max_flow(w), rel=1e-9)  # demand exceeds the pump: all of it is used
    assert both.lift_rate == pytest.approx(0.5 * alone.lift_rate, rel=1e-9)  # equal levers share equally


def test_relief_lets_a_cylinder_yield_instead_of_holding_above_it():
    """A load needing more than relief pushes the arm down through the relief valve, whatever the lever.

    Hand calculation: lift head area 2 x pi/4 x 0.15^2 = 0.03534 m^2, lever 0.78 m / 83 deg; a holding
    torque T needs T / (lever * area).  The valve passes the pump's rated flow (128 cm^3 x 2100 rpm x 0.95)
    at 5 % over its setting, so the cylinder pressure never exceeds 1.05 x 25 MPa.
    """
    hyd = HydraulicsModel.from_model(M.hydraulics, ENG.w_high_idle)
    link = LinkageModel.from_model(M.linkage, M.bucket, M.hydraulics)
    area = 2 * math.pi / 4 * 0.15**2
    lever = 0.78 / (83 * DEG)
    q_rated = 128e-6 * 2100 / 60 * 0.95
    w = 1800 * RPM
    for lever_cmd in (1.0, 0.0):
        held = hyd.operate(w, lever_cmd, 0.0, 0.9 * 25e6 * lever * area, 0.0, 0.0, 0.0, link)
        assert held.lift_rate >= 0.0 and held.lift_pressure == pytest.approx(0.9 * 25e6, rel=1e-9)
        # 2.5 % over the setting: half the rated flow through the relief
        half = hyd.operate(w, lever_cmd, 0.0, 1.025 * 25e6 * lever * area, 0.0, 0.0, 0.0, link)
        assert half.lift_rate == pytest.approx(-0.5 * q_rated / (area * lever), rel=1e-9)
        assert half.lift_pressure == pytest.approx(1.025 * 25e6, rel=1e-9)
        # far above: the arm gives way at the rated flow, the pressure stays at 1.05 x the setting
        far = hyd.operate(w, lever_cmd, 0.0, 5.0 * 25e6 * lever * area, 0.0, 0.0, 0.0, link)
        assert far.lift_rate == pytest.approx(-q_rated / (area * lever), rel=1e-9)
        assert far.lift_pressure == pytest.approx(1.05 * 25e6, rel=1e-12)
        assert far.lift_hold == pytest.approx(1.05 / 5.0, rel=1e-12)
    # at the lower stop the arm rests on the ground: it cannot give way further
    at_stop = hyd.operate(w, 0.0, 0.0, 5.0 * 25e6 * lever * area, 0.0, link.lift_min, 0.0, link)
    assert at_stop.lift_rate == 0.0


def test_anti_stall_limits_the_pump_torque_to_what_the_engine_speed_allows():
    """Full-stroke torque at relief: 25 MPa x 128 cm^3 / (2 pi 0.9) = 566 N m; the limit falls linearly to 0
    from 1100 to 650 rpm, so at 875 rpm the pump may take half of it."""
    hyd = HydraulicsModel.from_model(M.hydraulics, ENG.w_high_idle)
    link = LinkageModel.from_model(M.linkage, M.bucket, M.hydraulics)
    full = 25e6 * 128e-6 / (2 * math.pi * 0.9)
    assert hyd.torque_limit(1500 * RPM) == pytest.approx(full, rel=1e-12)
    assert hyd.torque_limit(875 * RPM) == pytest.approx(0.5 * full, rel=1e-12)
    assert hyd.torque_limit(650 * RPM) == 0.0
    p_need = 20e6  # below relief: the flow would be the pump's whole flow at this speed
    tq = p_need * link.lift_lever * hyd.a_lift
    for rpm in (700, 800, 875, 1000):
        st = hyd.operate(rpm * RPM, 1.0, 0.0, tq, 0.0, 0.0, 0.0, link)
        assert st.torque <= hyd.torque_limit(rpm * RPM) * (1 + 1e-9) + pump_torque(
            st.pressure, STANDBY_FLOW * hyd.max_flow(rpm * RPM) * 2 * math.pi / (rpm * RPM * 0.95), 0.9)
    fast = hyd.operate(1500 * RPM, 1.0, 0.0, tq, 0.0, 0.0, 0.0, link)
    slow = hyd.operate(800 * RPM, 1.0, 0.0, tq, 0.0, 0.0, 0.0, link)
    assert 0.0 < slow.lift_rate < fast.lift_rate * 800 / 1500  # slowed by more than the pump's speed alone


def test_the_arm_weighs_on_the_lift():
    link = LinkageModel.from_model(M.linkage, M.bucket, M.hydraulics)
    # 1500 kg at half the 3 m arm, arm level: 1500 x 9.81 x 1.5 N m on top of the load's moment
    base = link.lift_torque(0.0, 0.0, 0.0, 0.0, 0.0)
    assert base == pytest.approx(1500 * 9.81 * 1.5, rel=1e-12)
    pose = link.pose(0.0, 0.0)
    assert link.pose_torques(pose, 0.0, 0.0, 0.0)[0] == pytest.approx(base, rel=1e-12)


def test_linkage_reaches_the_specified_positions():
    link = LinkageModel.from_model(M.linkage, M.bucket, M.hydraulics)
    lmin, lmax = -38 * DEG, 45 * DEG
    # arm down, bucket level: the cutting edge is on the ground
    ex, ey = link.edge(lmin, link.tilt_for(lmin, 0.0))
    assert ey == pytest.approx(0.0, abs=1e-12)
    assert ex == pytest.approx(-0.8 + 3.0 * math.cos(lmin) + 1.2, rel=1e-12)  # pivot 0.8 m behind the axle
    # hinge-pin height at full lift 2 + 3 sin 45 = 4.12 m; the 856III sheet says 4.14 m [V]
    assert link.hinge(lmax)[1] == pytest.approx(2.0 + 3.0 * math.sin(lmax), rel=1e-12)
    assert link.hinge(lmax)[1] == pytest.approx(4.14, rel=0.01)
    # the cylinder strokes cover the angle ranges
    assert link.lift_lever * (lmax - lmin) == pytest.approx(0.78)
    assert link.tilt_lever * 95 * DEG == pytest.approx(0.43)
    # edge velocity agrees with a finite difference of the edge position
    lt, tt, dl, dt = 0.1, 0.2, 0.3, -0.4
    e = 1e-7
    a = link.edge(lt, tt)
    b = link.edge(lt + dl * e, tt + dt * e)
    rate = link.edge_rate(lt, tt, dl, dt)
    assert (b[0] - a[0]) / e == pytest.approx(rate[0], rel=1e-5)
    assert (b[1] - a[1]) / e == pytest.approx(rate[1], rel=1e-5)


def test_fee_reduces_to_rankine_for_a_vertical_smooth_wall():
    # vertical blade (rake 90 deg), no wall friction: Coulomb = Rankine, N_gamma = K_p / 2
    for phi_deg in (0.0, 20.0, 30.0):
        phi = phi_deg * DEG
        kp = (1 + math.sin(phi)) / (1 - math.sin(phi))
        ng, _, _ = fee_factors(90 * DEG, phi, 0.0)
        assert ng == pytest.approx(kp / 2, rel=2e-3)


def test_bucket_section_is_rated_to_its_heaped_volume_and_holds_by_the_repose_angle():
    """Triangle section D x H: struck w D H / 2; SAE heap (2:1 hip roof over the strike plane of length
    L) (L^2 tan(26.57 deg) / 4)(w - L/3); the two add up to the rated 3.4 m^3."""
    sec = BucketSection.from_model(M.bucket, 36.0)
    w, d, h = 2.9, 1.2, sec.height
    L = math.hypot(d, h)
    assert w * d * h / 2 + L * L * 0.5 / 4 * (w - L / 3) == pytest.approx(3.4, rel=1e-9)
    # level: the floor holds a wedge up to the repose line from the edge, D^2 tan(36 deg) / 2 per metre
    assert sec.held(0.0) == pytest.approx(w * d * d * math.tan(36 * DEG) / 2, rel=1e-9)
    # rolled back until the strike plane is level (D sin beta = H cos beta): struck + a 36 deg hip-roof heap
    flat = math.atan2(h, d)
    lo, hi = math.floor(flat / (2 * DEG)) * 2 * DEG, math.ceil(flat / (2 * DEG)) * 2 * DEG
    expect = w * d * h / 2 + L * L * math.tan(36 * DEG) / 4 * (w - L / 3)
    assert min(sec.held(lo), sec.held(hi)) <= expect * (1 + 1e-9)
    assert sec.held(flat) == pytest.approx(expect, rel=0.01)
    # tipped forward past the repose angle: the floor sheds everything
    assert sec.held(-40 * DEG) == 0.0
    # a steeper material heaps more
    assert BucketSection.from_model(M.bucket, 42.0).held(flat) > sec.held(flat)


def test_fee_force_at_a_given_depth_and_rake():
    """McKyes' FEE by hand at rake 36 deg (level bucket on a 36 deg face), phi 38, delta 25 deg."""
    site = Site()
    pile = PileModel.from_models(site.pile, M.bucket)
    rho, phi, delta = 36 * DEG, 38 * DEG, 25 * DEG
    ng_min = math.inf
    for i in range(4, 356):
        b = i * 0.25 * DEG
        if b + phi >= math.pi:
            break
        den = math.cos(rho + delta) + math.sin(rho + delta) / math.tan(b + phi)
        if den > 0:
            ng_min = min(ng_min, (1 / math.tan(rho) + 1 / math.tan(b)) / (2 * den))
    d = 0.8
    f = 2.9 * 1600 * 9.81 * d * d * ng_min
    assert pile.cutting_force(d, 0.0) == pytest.approx(f, rel=5e-3)  # the plant tabulates N over rho every 5 deg
    f = pile.cutting_force(d, 0.0)
    # horizontal strength F sin(rho + delta) plus the load's wall friction tan(delta) m g
    h, ratio, up = pile.strengths(d, 0.0, 1.0)
    assert h == pytest.approx(f * math.sin(rho + delta) + math.tan(delta) * 1600 * 9.81, rel=1e-9)
    # the bucket is pressed down by cot(rho+delta) x the cutting part
    assert ratio * h == pytest.approx(f * math.cos(rho + delta), rel=1e-9)
    # uplift: the column over the opening's middle (half its 1.40 m height below the edge's depth), by hand
    z = d - 0.5 * pile.bucket.height
    k0 = (1 - math.sin(phi)) * math.tan(phi)
    col = 1600 * 9.81 * z
    assert up == pytest.approx(col * 2.9 * 1.2 + 0.5 * k0 * col * z * (2.9 + 2 * 1.2), rel=1e-9)
    assert pile.strengths(0.6, 0.0, 0.0)[2] == 0.0  # the opening's middle above the surface: nothing to lift
    # surcharge: a load above the struck volume adds q d N_q
    q = pile.surcharge(3.4, 0.0)
    assert q == pytest.approx(1600 * 9.81 * (3.4 - pile.bucket.struck) / (2.9 * pile.bucket.opening))
    assert pile.cutting_force(d, 0.0, q) == pytest.approx(f + 2.9 * d * q * 2 * ng_min, rel=5e-3)


def _shoelace(pts):
    return 0.5 * abs(sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1])))


def _meet(p, a, q, b):
    """Where the line through p at angle a meets the line through q at angle b."""
    (px, py), (qx, qy) = p, q
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    t = ((qx - px) * sb - (qy - py) * cb) / (ca * sb - sa * cb)
    return px + t * ca, py + t * sa


def test_the_crest_cuts_the_failure_wedge_by_hand():
    """The FEE's wedge in front of an edge 0.6 m below a 36 deg face, drawn point by point: on a 2 m
    pile the flat top cuts off its upper corner, on a 4 m pile it is whole."""
    eps, phi, delta, rho = 36 * DEG, 38 * DEG, 25 * DEG, 20 * DEG
    # the failure plane: the least N_gamma, found here to 1e-6 rad (the plant: on a 1/4 deg grid)
    from scipy.optimize import minimize_scalar

    def n_gamma(b):
        den = math.cos(rho + delta) + math.sin(rho + delta) / math.tan(b + phi)
        return (1 / math.tan(rho) + 1 / math.tan(b)) / (2 * den)

    b_min = minimize_scalar(n_gamma, bounds=(1 * DEG, 60 * DEG), method="bounded", options={"xatol": 1e-6}).x
    low = PileModel.from_models(Site(pile={"height_m": 2.0}).pile, M.bucket)
    b = low.fail_angle(rho)
    assert abs(b - b_min) <= 0.125 * DEG
    # edge E, the (depleted) surface 0.6 m above it on a face at 36 deg; the bucket bottom leaves E
    # backwards at rho to the face, the failure plane forwards at b to it
    d, E = 0.6, (2.7, 1.3)
    S = (2.7, 1.9)
    B = _meet(E, math.pi + eps - rho, S, eps)
    W = _meet(E, eps + b, S, eps)
    whole = _shoelace([E, B, W])
    h = d * math.cos(eps)
    assert whole == pytest.approx(0.5 * h * h * (1 / math.tan(rho) + 1 / math.tan(b)), rel=1e-9)
    assert W[1] > 2.0  # the failure plane meets the face above a 2 m crest
    C = _meet(S, eps, (0.0, 2.0), 0.0)  # the crest
    W2 = _meet(E, eps + b, (0.0, 2.0), 0.0)  # the failure plane meets the flat top
    kept = _shoelace([E, B, C, W2])
    assert low.wedge_share(d, rho, E[1]) == pytest.approx(kept / whole, rel=1e-9)
    assert 0.5 < kept / whole < 1.0
    high = PileModel.from_models(Site(pile={"height_m": 4.0}).pile, M.bucket)
    assert high.wedge_share(d, rho, E[1]) == 1.0
    # the wedge's weight term of the resistance carries the share (no cohesion, empty bucket)
    beta = eps - rho
    h_low, h_high = low.strengths(d, beta, 0.0, edge_y=E[1])[0], high.strengths(d, beta, 0.0, edge_y=E[1])[0]
    assert h_low == pytest.approx(h_high * low.wedge_share(d, low.rake(beta), E[1]), rel=1e-12)
    assert h_high == high.strengths(d, beta, 0.0)[0]


def test_the_face_slides_into_the_depression_as_far_as_the_crest_gives_by_hand():
    """An edge under a 36 deg face 1.9 m up, the surface over it sunk 0.3 m: the material above the
    repose line through the depression's bottom, drawn point by point, is what can slide in; a 2 m
    crest bounds it, a 4 m one does not."""
    eps, D, ys = 36 * DEG, 0.3, 1.9
    t = math.tan(eps)
    xe = ys / t
    # below the intact surface (the face to the crest, then the flat top at H = 2) and above the line
    # through (xe, ys - D) at eps
    P, S, C, Q = (xe, ys - D), (xe, ys), (2.0 / t, 2.0), ((2.0 + D) / t, 2.0)
    area = _shoelace([P, Q, C, S])
    assert area == pytest.approx(D * 0.1 / t + D * D / (2 * t), rel=1e-12)  # the band and the triangle
    low = PileModel.from_models(Site(pile={"height_m": 2.0}).pile, M.bucket)
    assert low.slide_supply(D, ys) == pytest.approx(area, rel=1e-12)
    assert low.slide_supply(0.0, ys) == 0.0
    # under the flat top only the triangle the top adds
    assert low.slide_supply(D, 2.0) == pytest.approx(0.5 * D * D / t, rel=1e-12)
    # buried and standing still, the depression fills at D / T times the share the supply covers of
    # refilling D over the opening's span
    beta, tau = 0.0, SLUMP_TIME
    span = low.bucket.open_span(beta)
    share = area / (D * span)
    assert 0.0 < share < 1.0
    assert low.depletion_rate(1.0, beta, 0.0, 0.0, D, surface_y=ys) == pytest.approx(-D / tau * share, rel=1e-12)
    # a 4 m pile has the band up to 2.1 m more of face: the supply is whole
    high = PileModel.from_models(Site(pile={"height_m": 4.0}).pile, M.bucket)
    assert high.slide_supply(D, ys) > D * span
    assert high.depletion_rate(1.0, beta, 0.0, 0.0, D, surface_y=ys) == pytest.approx(-D / tau, rel=1e-12)
    # no depression, no slide; out of the pile the slump is as before
    assert low.depletion_rate(1.0, beta, 0.0, 0.0, 0.0, surface_y=ys) == 0.0
    assert low.depletion_rate(0.0, beta, 0.0, 0.0, D, surface_y=ys) == pytest.approx(-D / tau, rel=1e-12)


def test_pile_resistance_is_passive_and_mobilised_by_the_edge_motion():
    pile = PileModel.from_models(Site().pile, M.bucket)
    x_m = Site().pile.mobilisation_length_m
    s = 100e3
    assert pile.mobilise(0.0, s, 0.5, x_m) == pytest.approx(0.5 * s / x_m)  # builds up moving in
    assert pile.mobilise(s, s, 0.5, x_m) == 0.0  # at strength it stays there
    assert pile.mobilise(40e3, s, 0.0, x_m) == 0.0  # standing: the pile holds what it was pushed with
    assert pile.mobilise(40e3, s, -0.1, x_m) == pytest.approx(-0.1 * 40e3 / x_m)  # backing off: it unloads
    # before the toe the floor is hard ground, not pile
    assert pile.depth_below(-0.5, -0.3) == 0.0 and pile.depth_below(1.0, 0.0) == pytest.approx(math.tan(36 * DEG))


def test_intake_is_what_the_opening_sweeps():
    pile = PileModel.from_models(Site().pile, M.bucket)
    b = pile.bucket
    # level, buried, moving straight in: width x opening height x speed
    assert pile.intake(2.0, 0.0, 0.4, 0.0, 0.0) == pytest.approx(2.9 * b.height * 0.4, rel=1e-12)
    # only half the opening below the surface: half of it
    assert pile.intake(0.5 * b.height, 0.0, 0.4, 0.0, 0.0) == pytest.approx(2.9 * 0.5 * b.height * 0.4, rel=1e-12)
    # rising: width x horizontal span x rate of climb
    assert pile.intake(2.0, 0.0, 0.0, 0.3, 0.0) == pytest.approx(2.9 * b.depth * 0.3, rel=1e-12)
    # backing out takes nothing; a full bucket takes nothing
    assert pile.intake(2.0, 0.0, -0.4, 0.0, 0.0) == 0.0
    assert pile.intake(2.0, 0.0, 0.4, 0.0, 3.4) == 0.0
    # out of the pile the excess over what it holds runs over the lip with a 0.25 s time constant
    assert pile.spill_rate(3.4, 0.0, False) == pytest.approx((3.4 - b.held(0.0)) / 0.25, rel=1e-12)
    assert pile.spill_rate(0.1, 30 * DEG, False) == 0.0


def test_articulated_steering_radius():
    l = 3.25 / 2
    phi = 38 * DEG
    r = turning_radius(phi, l, l)
    assert r == pytest.approx((l * math.cos(phi) + l) / math.sin(phi))
    assert heading_rate(2.0, phi, 0.0, l, l) == pytest.approx(2.0 / r)
    assert articulation_rate(1.0, 0.0, 0.5, phi, 0.03) == 0.5
    assert articulation_rate(1.0, phi, 0.5, phi, 0.03) == 0.0
    assert articulation_rate(-1.0, phi, 0.5, phi, 0.03) == -0.5


def test_cylinder_lever_is_the_moment_arm_of_the_triangle():
    from plants.components.linkage import CylinderGeometry

    # pivot O at the origin, fixed pin A 1 m straight below it, moving pin B 0.5 m out on the arm
    geo = CylinderGeometry(0.0, -1.0, 0.5, 0.0)
    for theta, angle_aob in ((0.0, 90.0), (60.0, 150.0)):
        # the triangle O A B: law of cosines for L, the moment arm r c sin(AOB) / L about O
        length = math.sqrt(0.5**2 + 1.0**2 - 2 * 0.5 * 1.0 * math.cos(angle_aob * DEG))
        arm = 0.5 * 1.0 * math.sin(angle_aob * DEG) / length
        got_l, got_arm = geo.length_and_lever(theta * DEG)
        assert got_l == pytest.approx(length, rel=1e-12)
        assert got_arm == pytest.approx(arm, rel=1e-12)
    assert geo.length_and_lever(0.0)[1] == pytest.approx(0.5 / math.sqrt(1.25), rel=1e-12)  # 0.447 m
    assert geo.length_and_lever(60 * DEG)[1] == pytest.approx(0.25 / math.sqrt(1.25 + 0.5 * math.sqrt(3)))
    # the lever is the stroke per radian (virtual work): dL/dtheta by a central difference
    e = 1e-6
    fd = (geo.length_and_lever(0.3 + e)[0] - geo.length_and_lever(0.3 - e)[0]) / (2 * e)
    assert geo.length_and_lever(0.3)[1] == pytest.approx(fd, rel=1e-7)
    # over the pivot's centre (A, O, B in line at 90 deg) the cylinder cannot turn the arm
    with pytest.raises(ValueError, match="passes through the pivot"):
        geo.check(0.0, 120 * DEG)


def test_pinned_levers_set_the_lift_pressure_and_the_constant_ones_stay_without_pins():
    from plants.config import load_config

    medium = load_config("machine", "medium")
    link = LinkageModel.from_model(medium.linkage, medium.bucket, medium.hydraulics)
    hyd = HydraulicsModel.from_model(medium.hydraulics, ENG.w_high_idle)
    lmin, lmax = -38 * DEG, 45 * DEG
    # frame pin 0.3 m behind and 1.5 m below the arm pivot, rod pin 0.6 m along the arm and 0.15 m below it
    ax, ay = -0.30, -1.50
    for lift in (lmin, lmax):
        bx = 0.6 * math.cos(lift) + 0.15 * math.sin(lift)
        by = 0.6 * math.sin(lift) - 0.15 * math.cos(lift)
        arm = abs(ax * by - ay * bx) / math.hypot(bx - ax, by - ay)  # |A x B| / |AB|
        ll, _ = link.levers(lift, 0.0)
        assert ll == pytest.approx(arm, rel=1e-12)
        # 200 kN m about the pivot needs 200e3 / (arm x two 150 mm pistons) in the lift cylinders,
        # 9.6 MPa arm down (arm 0.588 m) and 16.2 MPa at full lift (0.350 m), both below the relief
        tq = 200e3
        hs = hyd.operate(ENG.w_rated, 0.0, 0.0, tq, 0.0, lift, 0.0, link, link.levers(lift, 0.0))
        assert hs.lift_pressure == pytest.approx(tq / (arm * 2 * math.pi / 4 * 0.150**2), rel=1e-12)
    # the pins give the cylinder's stroke; without pins the lever is the constant stroke / range
    stroke = link.lift_geometry.length_and_lever(lmax)[0] - link.lift_geometry.length_and_lever(lmin)[0]
    assert stroke == pytest.approx(0.78, rel=0.05)
    bare = M.linkage.model_copy(update={k: [] for k in ("lift_cylinder_frame_pin_m", "lift_cylinder_arm_pin_m",
                                                       "tilt_cylinder_arm_pin_m", "tilt_crank_pin_m")})
    plain = LinkageModel.from_model(bare, M.bucket, M.hydraulics)
    assert plain.lift_geometry is None and plain.tilt_geometry is None
    assert plain.levers(lmin, 0.3) == (plain.lift_lever, plain.tilt_lever)
    assert plain.levers(lmax, -0.3) == pytest.approx((0.78 / (83 * DEG), 0.43 / (95 * DEG)), rel=1e-12)
