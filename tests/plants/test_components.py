"""Components against hand calculations, limits and conservation (reference sheet figures)."""

from __future__ import annotations

import itertools
import math

import pytest

from plants.components.brakes import brake_torque
from plants.components.converter import ConverterModel, stall_point
from plants.components.engine import RPM, EngineModel
from plants.components.hydraulics import HydraulicsModel, pump_torque
from plants.components.linkage import DEG, LinkageModel
from plants.components.pile import PileModel, fee_factors
from plants.components.steering import articulation_rate, heading_rate, turning_radius
from plants.components.tables import Table, smoothstep
from plants.components.transmission import Shifter, TransmissionModel
from plants.components.tyre import axle_loads, slip, traction
from plants.machine import Machine, Site

M = Machine()
ENG = EngineModel.from_model(M.engine)
CONV = ConverterModel.from_model(M.converter)


def test_table_interpolates_and_holds_ends():
    t = Table.of([0, 1, 3], [0, 10, 30])
    assert t(0.5) == 5.0 and t(2.0) == 20.0 and t(-1) == 0.0 and t(9) == 30.0
    assert smoothstep(0.5, 0, 1) == 0.5 and smoothstep(2, 0, 1) == 1.0 and smoothstep(0.25, 1, 0) == pytest.approx(0.84375)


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
    stalled = hyd.operate(w, 1.0, 0.0, 5e6, 0.0, 0.0, 0.0, link)  # needs far more than 25 MPa
    assert stalled.lift_rate == 0.0 and stalled.pressure <= M.hydraulics.max_pressure_Pa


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


def test_pile_resistance_fill_and_spill():
    site = Site()
    pile = PileModel.from_models(site.pile, M.bucket)
    # surface at 1 m past the toe: tan 36 = 0.727 m
    assert pile.surface(1.0) == pytest.approx(math.tan(36 * DEG)) and pile.surface(99) == 3.0
    f1 = pile.cutting_force(0.4, 0.0)
    f2 = pile.cutting_force(0.8, 0.0)
    assert f2 == pytest.approx(4 * f1, rel=1e-12)  # gamma term: ~ d^2 without cohesion
    assert pile.resistance(0.8, 0.0, -0.5, 0.0) == (0.0, 0.0)  # passive: no pull when backing out
    # fill: w * kappa * d * u = 2.9 * 0.7 * 0.5 * 0.4 with the bucket level
    assert pile.fill_rate(0.5, 0.0, 0.4, 0.0) == pytest.approx(2.9 * 0.7 * 0.5 * 0.4)
    assert pile.fill_rate(0.5, 0.0, 0.4, 1.1 * 3.4) == 0.0
    # out of the pile a level bucket keeps 0.85 heaped, rolled back 1.05, dumped nothing
    assert pile.capacity(0.0) == pytest.approx(0.85 * 3.4)
    assert pile.capacity(30 * DEG) == pytest.approx(1.05 * 3.4)
    assert pile.capacity(-45 * DEG) == 0.0
    assert pile.spill_rate(3.4, 0.0, False) == pytest.approx(0.15 * 3.4 / 0.25)


def test_articulated_steering_radius():
    l = 3.25 / 2
    phi = 38 * DEG
    r = turning_radius(phi, l, l)
    assert r == pytest.approx((l * math.cos(phi) + l) / math.sin(phi))
    assert heading_rate(2.0, phi, 0.0, l, l) == pytest.approx(2.0 / r)
    assert articulation_rate(1.0, 0.0, 0.5, phi, 0.03) == 0.5
    assert articulation_rate(1.0, phi, 0.5, phi, 0.03) == 0.0
    assert articulation_rate(-1.0, phi, 0.5, phi, 0.03) == -0.5


def test_pile_forces_equal_resistance_and_vertical_force():
    """The lumped plant's one-call ``forces`` is the two documented calls, bit for bit, on a grid."""
    pile = PileModel.from_models(Site().pile, M.bucket)
    for d in (0.0, 0.05, 0.4, 1.5):
        for beta in (-0.3, 0.0, 0.5, 0.9):
            for u in (-0.2, 0.0, 0.01, 0.5):
                for lever in (-1.0, 0.0, 0.1, 1.0):
                    fx, dfx = pile.resistance(d, beta, u, 3000.0)
                    fy = pile.vertical_force(d, beta, u, lever)
                    assert pile.forces(d, beta, u, 3000.0, lever) == (fx, dfx, fy)
