"""The hot path's written-out arithmetic against the component methods it stands for, bit for bit.

The lumped plant's right-hand side inlines a few component methods (``ConverterModel.torques`` looks
both of its tables up with one bisect, ``LinkageModel.pose_levers`` writes out
``CylinderGeometry.length_and_lever_cs``, ``HydraulicsModel.operate`` writes out ``relief``,
``max_flow`` and ``pump_torque``, and max/min of two as conditionals).  These must give exactly what
the methods give, or a run would change with a speed-up.
"""

from __future__ import annotations

import math

from plants.components.converter import ConverterModel
from plants.components.engine import RPM, EngineModel
from plants.components.hydraulics import STANDBY_FLOW, HydraulicsModel, pump_torque
from plants.components.linkage import DEG, LinkageModel
from plants.machine import Machine
from plants.tables import Table

M = Machine()


def test_the_converters_one_bisect_gives_both_tables_values_exactly():
    conv = ConverterModel.from_model(M.converter)
    assert conv.K.xs is conv.TR.xs  # one grid, so one bisect serves both
    w_p = 1500 * RPM
    srs = [i / 400.0 for i in range(-20, 400)] + list(conv.K.xs)
    for sr in srs:
        tp, tt = conv.torques(w_p, sr * w_p)
        s = (sr * w_p) / w_p
        if s > conv.sr_last:
            continue  # the fluid-coupling end: no table between the points
        ref = (w_p / RPM / conv.K(s)) ** 2
        assert tp == ref and tt == conv.TR(s) * ref, sr


def test_the_pinned_levers_of_a_pose_are_the_geometrys_levers_exactly():
    link = LinkageModel.from_model(M.linkage, M.bucket, M.hydraulics)
    assert link.lift_geometry is not None and link.tilt_geometry is not None
    for i in range(41):
        lift = link.lift_min + (link.lift_max - link.lift_min) * i / 40
        for j in range(41):
            tilt = link.tilt_min + (link.tilt_max - link.tilt_min) * j / 40
            pose = link.pose(lift, tilt)
            ref = (link.lift_geometry.length_and_lever_cs(pose[7], pose[8])[1],
                   link.tilt_geometry.length_and_lever(tilt)[1])
            assert link.pose_levers(pose, tilt) == ref


def test_a_table_passes_nan_through():
    t = Table.of([0, 1], [0, 1])
    assert math.isnan(t(math.nan))


def test_operate_is_the_relief_the_pump_flow_and_the_pump_torque_exactly():
    eng = EngineModel.from_model(M.engine)
    hyd = HydraulicsModel.from_model(M.hydraulics, eng.w_high_idle)
    link = LinkageModel.from_model(M.linkage, M.bucket, M.hydraulics)
    ll, tl = link.levers(10 * DEG, 0.0)
    w = 1400 * RPM
    for torque in (0.0, 1e4, 1e5, 2.5e5, 4e5, 1e6):
        for lift, tilt in ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.6, 0.8), (-0.5, -1.0)):
            hs = hyd.operate(w, lift, tilt, torque, 0.3 * torque, 10 * DEG, 0.0, link, (ll, tl))
            assert hs.lift_pressure == hyd.relief(max(torque, 0.0) / (ll * hyd.a_lift))[0]
            assert hs.tilt_pressure == hyd.relief(max(0.3 * torque, 0.0) / (tl * hyd.a_tilt))[0]
            assert hs.torque == pump_torque(hs.pressure, hs.displacement, hyd.eta_m)
            if lift == 0.0 and tilt == 0.0:
                assert hs.flow == STANDBY_FLOW * hyd.max_flow(w)


def test_the_right_hand_sides_written_out_linkage_is_the_linkages_methods_exactly():
    """``derivatives`` writes out ``LinkageModel.pose``, ``pose_torques``, ``pose_levers`` and
    ``pose_edge_rate`` and ``steering.heading_rate``: its pose, levers, cylinder loads, edge
    velocity and heading rate must be theirs to the last bit, in the pile and out of it."""
    from plants.components.steering import heading_rate
    from plants.lumped.model import I_FH, I_FU, N_STATES, LumpedParams, derivatives
    from plants.machine import Site

    p = LumpedParams(M, Site())
    link, pile, hyd = p.link, p.pile, p.hyd
    seen_in_pile = 0
    for i in range(9):
        tl = link.lift_min + (link.lift_max - link.lift_min) * i / 8
        for j in range(9):
            tt = link.tilt_min + (link.tilt_max - link.tilt_min) * j / 8
            for X, vol, fh, fu in ((0.0, 0.0, 0.0, 0.0), (p.toe_x + 1.0, 1.5, 4e4, 1e4)):
                pose = link.pose(tl, tt)
                x = [0.0] * N_STATES
                x[0], x[1], x[2], x[3] = 150.0, 400.0, 0.5, 0.6
                x[5], x[6], x[7], x[8], x[10], x[11] = tl, tt, vol, X - pose[3], 0.1, 0.2
                x[I_FH], x[I_FU] = fh, fu
                u = (3.0, 0.8, 0.0, 0.3, 0.7, -0.4 if j % 2 else 0.6)
                dx, aux = derivatives(p, x, u, want_aux=True)
                assert (aux.beta, aux.hinge_y, aux.edge_fwd, aux.edge_y, aux.load_x, aux.load_y) == (
                    pose[0], pose[2], pose[3], pose[4], pose[5], pose[6])
                if aux.depth > 0.0:
                    seen_in_pile += 1
                    s_h, v_ratio, s_u = pile.strengths(aux.depth, pose[0], vol,
                                                       opening=pile.opening(pose[0], pose[9], pose[10]),
                                                       edge_y=pose[4])
                else:
                    s_h = v_ratio = s_u = 0.0
                f_x, f_up = min(max(fh, 0.0), s_h), min(max(fu, 0.0), s_u)
                f_y = f_x * v_ratio + f_up
                assert aux.f_x == f_x
                w_bucket = (p.bucket_mass + p.density * vol) * 9.81
                tq_lift, tq_tilt = link.pose_torques(pose, w_bucket, f_x, f_y)
                hs = hyd.operate(x[0], u[4], u[5], tq_lift, tq_tilt, tl, tt, link, link.pose_levers(pose, tt))
                assert aux.hyd == hs and aux.f_y == f_y * hs.lift_hold
                erx, ery = link.pose_edge_rate(pose, hs.lift_rate, hs.tilt_rate)
                assert (aux.u_e, aux.w_e) == (x[3] + erx, ery)
                assert dx[10] == heading_rate(x[3], x[11], dx[11], p.half_wb, p.half_wb)
    assert seen_in_pile > 10  # the edge in the pile at many of the poses
