"""The lumped wheel loader: a few-state ODE of engine, converter, drive line, tyres, hydraulics and bucket.

The model of the plant ``lumped`` (:class:`plants.lumped.plant.LumpedPlant`).  ``docs/plants.md``
describes the states, equations, signals and assumptions; the physics lives in
:mod:`plants.components`, this module wires it together and integrates it.

States (12 physical + 6 integrals, all in :data:`STATE_NAMES`): engine speed, lagged engine torque,
wheel speed, ground speed, free turbine speed (used only while no gear is engaged), lift angle,
tilt angle, bucket volume, top-view position x, y, heading, articulation; fuel, engine work,
drive-train energy, hydraulic energy, delivered and spilled mass.

Integration (the default, ``integrator="imex"``): fixed sub-steps (10 ms; 5 ms while the cutting
edge is at the pile, where the bucket filling varies fastest) of a linearly implicit Euler scheme.  The stiff pair (wheel speed, ground speed), whose tyre-slip,
brake and pile-resistance forces have time constants down to ~0.1 ms at standstill, is advanced
implicitly with its analytic 2x2 Jacobian; every other state is advanced explicitly (their
fastest time constants are ~30 ms: governor droop with the torque lag, end-stop cushions).  The same
right-hand side drives ``integrator="radau"`` (scipy's solve_ivp restarted at every communication
step, for the benchmark's tight-tolerance reference).

Discrete events happen on the communication grid only: a gear shift completes at the first step
boundary after its shift time, so within a step the model is one piecewise-smooth ODE.
"""

from __future__ import annotations

import math
from itertools import repeat
from operator import add, mul

from plants.components.brakes import brake_torque, brake_torque_slope
from plants.components.converter import ConverterModel
from plants.components.engine import EngineModel
from plants.components.hydraulics import HydraulicsModel
from plants.components.linkage import DEG, LinkageModel
from plants.components.pile import PileModel
from plants.components.steering import articulation_rate
from plants.components.transmission import TransmissionModel
from plants.components.tyre import V_EPS, axle_loads

__all__ = ["N_STATES", "PILE_MARGIN", "STATE_NAMES", "STOP_TOL", "G", "LumpedParams", "derivatives", "imex_step", "wrap_angle"]

G = 9.81
STATE_NAMES = (
    "engine_speed", "engine_torque_state", "wheel_speed", "speed", "turbine_speed", "lift_angle",
    "tilt_angle", "bucket_volume", "x", "y", "heading", "articulation",
    "fuel", "energy_engine", "energy_drivetrain", "energy_hydraulics", "delivered", "spilled",
    "pile_force", "uplift_force", "depleted",
)
N_STATES = len(STATE_NAMES)
STOP_TOL = 1.0 * DEG  # an angle within this of its end stop counts as "at the stop"
RR_EPS = 0.05  # m/s, rolling-resistance regularisation
PILE_MARGIN = 0.3  # m: the edge this close to the toe or the pile's top counts as "at the pile"
T_YIELD = 0.02  # s: a resistance above the pile's (shrinking) strength falls back to it this fast
I_FH, I_FU, I_DEP = 18, 19, 20  # the pile's states


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class LumpedParams:
    """Everything the right-hand side needs, resolved once per ``reset`` into plain attributes."""

    def __init__(self, machine, site) -> None:
        m = machine
        self.engine = EngineModel.from_model(m.engine)
        self.conv = ConverterModel.from_model(m.converter)
        self.trans = TransmissionModel.from_model(m.transmission)
        self.hyd = HydraulicsModel.from_model(m.hydraulics, self.engine.w_high_idle)
        self.link = LinkageModel.from_model(m.linkage, m.bucket, m.hydraulics)
        self.pile = PileModel.from_models(site.pile, m.bucket)
        self.mass_op = m.chassis.operating_mass_kg
        self.cg_x = m.chassis.cg_behind_front_axle_m
        self.cg_h = m.chassis.cg_height_m
        self.wheelbase = m.chassis.wheelbase_m
        self.bucket_mass = m.bucket.mass_kg
        self.radius = m.tyres.rolling_radius_m
        self.mu = min(m.tyres.mu_peak, site.cycle.ground_mu)
        self.x_m = site.pile.mobilisation_length_m
        self.s0 = m.tyres.slip_s0
        self.c_rr = m.tyres.rolling_resistance
        self.j_wheels = 4.0 * m.tyres.wheel_inertia_kgm2
        self.j_trans = self.trans.inertia
        self.eta_trans = self.trans.efficiency
        self.w_span = self.engine.w_high_idle - self.engine.w_low_idle
        self.half_wb = 0.5 * m.chassis.wheelbase_m
        self.brake_max = m.brakes.max_torque_Nm
        self.phi_max = m.steering.articulation_max_deg * DEG
        self.phi_rate = m.steering.articulation_rate_deg_s * DEG
        self.density = site.pile.bulk_density_kg_m3
        self.toe_x = site.pile.toe_x_m
        # Top view: the machine starts at the vertex of the V (origin, heading 0 towards the pile along
        # +x); the truck's near side is centred on the V's second leg, truck.distance_m from the vertex
        # at approach_angle_deg to the left, its body square to that leg.
        a = site.truck.approach_angle_deg * DEG
        self.truck_n = (math.cos(a), math.sin(a))
        self.truck_t = (-math.sin(a), math.cos(a))
        c = site.truck.distance_m + 0.5 * site.truck.body_width_m
        self.truck_c = (c * self.truck_n[0], c * self.truck_n[1])
        self.truck_half_w = 0.5 * site.truck.body_width_m
        self.truck_half_l = 0.5 * site.truck.body_length_m
        self.truck_side = site.truck.side_height_m


class _Aux:
    """Intermediate values of one right-hand-side evaluation (signals, telemetry, Jacobian)."""

    __slots__ = (
        "a11",
        "a12",
        "a21",
        "a22",
        "a23",
        "a32",
        "a33",
        "ax",
        "beta",
        "brake_cap",
        "depth",
        "dtb",
        "edge_fwd",
        "edge_x",
        "edge_y",
        "f_t",
        "f_x",
        "f_y",
        "front",
        "fuel",
        "fz",
        "hinge_y",
        "hyd",
        "j_w",
        "load_x",
        "load_y",
        "over_truck",
        "rear",
        "slip",
        "sr",
        "t_b",
        "tau_e",
        "tau_h",
        "tau_p",
        "u_e",
        "w_e",
    )


def derivatives(p: LumpedParams, x: list[float], u: tuple, want_aux: bool = False):
    """dx/dt of the lumped model for state ``x`` and held inputs ``u``.

    ``u = (ratio, throttle, brake, steer, lift, tilt)``, ratio 0 when no gear is engaged.  Returns
    ``(dx, aux)``; ``aux`` (an :class:`_Aux`) also carries the 2x2 Jacobian of the (wheel speed,
    ground speed) pair that the IMEX integrator needs.
    """
    ratio, throttle, brake, steer, lift, tilt = u
    we, te, ww, v, wt, tl, tt, vol, X, Y, psi, phi = x[:12]
    link, pile, hyd_m, eng = p.link, p.pile, p.hyd, p.engine
    # max(a, b) and min(a, b) of two floats are written out as (b if b > a else a) and
    # (b if b < a else a): what the builtins do, NaN and signed zeros included, without the call
    m_load = p.density * (vol if vol > 0.0 else 0.0)  # max(0.0, vol)
    mass = p.mass_op + m_load

    # --- linkage and pile: LinkageModel.pose, pose_torques, pose_levers and pose_edge_rate written
    # out (the same arithmetic)
    coupling, arm = link.coupling, link.arm
    beta = tt + coupling * tl
    cl, sl = math.cos(tl), math.sin(tl)
    cb, sb = math.cos(beta), math.sin(beta)
    hx, hy = link.px + arm * cl, link.py + arm * sl
    b_depth, h_drop = link.depth, link.hinge_drop
    efwd = hx + b_depth * cb + h_drop * sb
    ey = hy + b_depth * sb - h_drop * cb
    lx = hx + 0.5 * b_depth * cb
    ly = hy + 0.5 * b_depth * sb
    cpsi, spsi = math.cos(psi), math.sin(psi)
    ex_rel = X + cpsi * efwd - p.toe_x
    fh, fu, dep = x[I_FH], x[I_FU], x[I_DEP]
    # PileModel.depth_below, written out
    if ex_rel <= 0.0:
        depth = 0.0
    else:
        surf = ex_rel * pile.tan_slope
        if not surf < pile.height:  # min(pile.height, surf)
            surf = pile.height
        depth = surf - ey - dep
        if not depth > 0.0:
            depth = 0.0
    w_bucket = (p.bucket_mass + m_load) * G
    # The pile's resistances are states mobilised by the edge's own motion (plants.components.pile):
    # the forces below are those of the state, so the cylinders' rates follow from them without an
    # algebraic loop; a state above the (shrinking) strength falls back to it.  ``opening``: the
    # bucket's tables at this angle, looked up once for the strengths, intake, depletion and spill.
    opening = pile.opening(beta, cb, sb) if depth > 0.0 else None
    s_h, v_ratio, s_u = pile.strengths(depth, beta, vol, opening=opening, edge_y=ey) if opening else (0.0, 0.0, 0.0)
    f_x = 0.0 if 0.0 > fh else fh  # max(fh, 0.0)
    if s_h < f_x:  # min(f_x, s_h)
        f_x = s_h
    f_up = 0.0 if 0.0 > fu else fu
    if s_u < f_up:
        f_up = s_u
    f_y = f_x * v_ratio + f_up
    px, py = link.px, link.py
    tq_lift = w_bucket * (lx - px) + f_y * (efwd - px) + f_x * (py - ey) + link.arm_weight * 0.5 * arm * cl
    tq_tilt = w_bucket * (lx - hx) + f_y * (efwd - hx) + f_x * (hy - ey)
    g = link.lift_geometry  # the levers at this pose (CylinderGeometry.length_and_lever_cs)
    if g is None:
        l_lever = link.lift_lever
    else:
        bx, by = cl * g.bx - sl * g.by, sl * g.bx + cl * g.by
        l_lever = (g.ax * by - g.ay * bx) / math.hypot(bx - g.ax, by - g.ay)
    g = link.tilt_geometry
    if g is None:
        t_lever = link.tilt_lever
    else:
        ct, st = math.cos(tt), math.sin(tt)
        bx, by = ct * g.bx - st * g.by, st * g.bx + ct * g.by
        t_lever = (g.ax * by - g.ay * bx) / math.hypot(bx - g.ax, by - g.ay)
    hs = hyd_m.operate(we, lift, tilt, tq_lift, tq_tilt, tl, tt, link, (l_lever, t_lever))
    lift_rate, tilt_rate = hs.lift_rate, hs.tilt_rate
    brate = tilt_rate + coupling * lift_rate
    erx = -arm * sl * lift_rate + (-b_depth * sb + h_drop * cb) * brate
    ery = arm * cl * lift_rate + (b_depth * cb + h_drop * sb) * brate
    u_e = v + erx
    x_m = p.x_m
    if fh > s_h:
        dfh = -(fh - s_h) / T_YIELD
        dfh_dv = s_h / x_m if u_e < 0.0 else 0.0
        dfh_dfh = -1.0 / T_YIELD
        dfh_dv_sign = 0.0
    else:
        dfh = pile.mobilise(f_x, s_h, u_e, x_m)
        dfh_dv = (s_h - f_x) / x_m if u_e >= 0.0 else f_x / x_m
        dfh_dfh = -abs(u_e) / x_m
        dfh_dv_sign = 1.0
    dfu = -(fu - s_u) / T_YIELD if fu > s_u else pile.mobilise(f_up, s_u, ery, x_m)
    f_y_frame = f_y * hs.lift_hold  # what the cylinders pass on to the machine

    # --- engine, converter, drive line
    w_turb = ratio * ww if ratio != 0.0 else wt
    tau_p, tau_t = p.conv.torques(we, w_turb)
    # governor and fuelling (EngineModel.demand / brake_torque, with the full-load curve read once)
    tmax = eng.full_load(we)
    # EngineModel.setpoint and .drag, inlined (the same arithmetic)
    tau_dem = eng.droop * (eng.w_low_idle + throttle * p.w_span - we)
    if tmax < tau_dem:  # min(tau_dem, tmax)
        tau_dem = tmax
    drag = -(eng.friction * (0.0 if 0.0 > we else we) / eng.w_rated)
    if drag > tau_dem:  # max(tau_dem, drag)
        tau_dem = drag
    if eng.lag > 0.0:
        dte = (tau_dem - te) / eng.lag
        tau_e = tmax if tmax < te else te
    else:
        dte = 0.0
        tau_e = tau_dem
    tau_h = hs.torque
    dwe = (tau_e - tau_p - tau_h) / eng.inertia
    if ratio != 0.0:
        t_axle = ratio * tau_t * p.eta_trans  # TransmissionModel.wheel_torque
        j_w = p.j_wheels + p.j_trans * ratio * ratio  # + TransmissionModel.reflected_inertia
        dwt = 0.0
    else:
        t_axle = 0.0
        j_w = p.j_wheels
        dwt = tau_t / p.trans.inertia

    # --- tyres, brakes, resistance (the stiff pair)
    R = p.radius
    fz = mass * G + f_y_frame
    a = ww * R
    aa, av = abs(a), abs(v)
    den = av if av > aa else aa
    if V_EPS > den:
        den = V_EPS
    s = (a - v) / den
    if den == aa and aa >= av and aa > V_EPS:
        ds_da = 1.0 / den - (a - v) * (1.0 if a > 0 else -1.0) / (den * den)
        ds_dv = -1.0 / den
    elif den == av and av > V_EPS:
        ds_da = 1.0 / den
        ds_dv = -1.0 / den - (a - v) * (1.0 if v > 0 else -1.0) / (den * den)
    else:
        ds_da = 1.0 / den
        ds_dv = -1.0 / den
    if fz > 0.0:  # tyre.traction_and_slope, written out
        e = math.exp(-abs(s) / p.s0)
        f_t = p.mu * fz * (1.0 - e)
        if not s >= 0.0:
            f_t = -f_t
        k_s = p.mu * fz * e / p.s0
    else:
        f_t = k_s = 0.0
    if brake > 0.0:
        t_b = brake_torque(p.brake_max, brake, ww)
        dtb = brake_torque_slope(p.brake_max, brake, ww)
    else:
        t_b = dtb = 0.0
    th = math.tanh(v / RR_EPS)
    f_rr = p.c_rr * fz * th
    dfrr = p.c_rr * fz * (1.0 - th * th) / RR_EPS
    dww = (t_axle - f_t * R - t_b) / j_w
    dv = (f_t - f_rr - f_x) / mass

    # --- bucket contents, steering, integrals
    in_pile = depth > 0.0
    if in_pile:
        # velocity of the opening's middle (E + T) / 2 relative to the pile: T is the back-wall top
        arm_rate = arm * lift_rate
        tdrop = pile.bucket.height - h_drop
        u_o = v + 0.5 * (erx - arm_rate * sl - brate * tdrop * cb)
        w_o = 0.5 * (ery + arm_rate * cl - brate * tdrop * sb)
        fill = pile.intake(depth, beta, u_o, w_o, vol, opening=opening, cos_sin=(cb, sb))
        ddep = pile.depletion_rate(depth, beta, u_o, w_o, dep, opening=opening, surface_y=surf)
    else:
        fill = 0.0
        ddep = pile.depletion_rate(0.0, beta, 0.0, 0.0, dep)
    spill = pile.spill_rate(vol, beta, in_pile, math.atan2(dv, G), opening=opening)
    over = 0.0  # the share of the bucket's outflow that lands in the truck body
    if spill > 0.0 or want_aux:
        low = hy - h_drop
        if not low < ey:  # min(ey, hy - hinge_drop)
            low = ey
        if low > p.truck_side - 0.1:
            qx = X + cpsi * lx - p.truck_c[0]
            qy = Y + spsi * lx - p.truck_c[1]
            # across the side: material pours from a lip ~0.3 m deep; along the body: the share of
            # the bucket's width over it (the bucket's width lies along the heading's normal)
            qn = abs(qx * p.truck_n[0] + qy * p.truck_n[1])
            across = min(1.0, max(0.0, (p.truck_half_w - qn) / 0.3 + 0.5))
            qt = qx * p.truck_t[0] + qy * p.truck_t[1]
            half = 0.5 * pile.width * abs(cpsi * p.truck_n[0] + spsi * p.truck_n[1]) + 1e-9
            along = max(0.0, min(qt + half, p.truck_half_l) - max(qt - half, -p.truck_half_l)) / (2.0 * half)
            height = min(1.0, max(0.0, (low - p.truck_side) / 0.1 + 1.0))
            over = across * along * height
    dphi = articulation_rate(steer, phi, p.phi_rate, p.phi_max, 2.0 * DEG) if steer != 0.0 else 0.0
    half = p.half_wb
    dpsi = (v * math.sin(phi) + half * dphi) / (half * math.cos(phi) + half)  # steering.heading_rate
    r = we / eng.w_rated  # EngineModel.fuel_rate, written out
    fuel = tau_e * we + eng.p0_rated * r * r
    fuel = fuel / (eng.eta_i * eng.lhv) if fuel > 0.0 else 0.0
    dm_out = p.density * spill
    dx = [
        dwe, dte, dww, dv, dwt, lift_rate, tilt_rate, fill - spill, v * cpsi, v * spsi, dpsi, dphi,
        fuel, tau_e * we, tau_p * we, tau_h * we, dm_out * over, dm_out * (1.0 - over),
        dfh, dfu, ddep,
    ]
    aux = _Aux()
    aux.a11 = (-R * k_s * ds_da * R - dtb) / j_w
    aux.a12 = -R * k_s * ds_dv / j_w
    aux.a21 = k_s * ds_da * R / mass
    aux.a22 = (k_s * ds_dv - dfrr) / mass
    aux.a23 = -dfh_dv_sign / mass
    aux.a32 = dfh_dv
    aux.a33 = dfh_dfh
    aux.t_b, aux.dtb, aux.j_w = t_b, dtb, j_w
    aux.brake_cap = p.brake_max * brake if brake > 0.0 else 0.0
    if want_aux:
        aux.tau_e, aux.tau_p, aux.tau_h = tau_e, tau_p, tau_h
        aux.sr = w_turb / we if we > 1e-6 else 0.0
        aux.slip, aux.f_t, aux.f_x, aux.f_y, aux.fz, aux.hyd = s, f_t, f_x, f_y_frame, fz, hs
        aux.edge_fwd, aux.edge_y, aux.edge_x, aux.u_e, aux.w_e = efwd, ey, ex_rel, u_e, ery
        aux.depth, aux.beta, aux.over_truck, aux.load_x, aux.load_y, aux.fuel = depth, beta, over, lx, ly, fuel
        aux.ax = dv
        aux.hinge_y = hy
        aux.front, aux.rear = axle_loads(
            p.mass_op, p.cg_x, p.cg_h, p.wheelbase, ax=dv, bucket_load=m_load * G, bucket_x=lx,
            pile_fx=f_x, pile_fy=f_y_frame, edge_x=efwd, edge_y=ey,
        )
    return dx, aux


def imex_step(p: LumpedParams, x: list[float], u: tuple, h: float, known=None) -> list[float]:
    """One linearly implicit Euler sub-step: (wheel speed, ground speed) implicit, the rest explicit.

    The service brake is Coulomb friction solved at the velocity level (as rigid-body engines do):
    the step first asks which brake torque would hold the wheels at rest at its end; if that is
    within the pedal's capacity the wheels stick (wheel speed exactly 0, no creep), otherwise the
    brake slips at full capacity against that torque's direction.  The right-hand side's smooth
    (tanh-regularised) brake is what the Radau reference integrates; here it is taken out again.
    ``known`` may pass ``derivatives(p, x, u)`` when the caller already has it (same state, same inputs).
    """
    dx, aux = known if known is not None else derivatives(p, x, u)
    j_w = aux.j_w
    # (I - h A) d = h f  for the stiff pair, without the brake
    m11 = 1.0 - h * (aux.a11 + aux.dtb / j_w)
    m12 = -h * aux.a12
    m21 = -h * aux.a21
    m22 = 1.0 - h * aux.a22
    f1, f2 = h * (dx[2] + aux.t_b / j_w), h * dx[3]
    # the pile's horizontal resistance is the third implicit state; eliminate it from row 2
    m23 = -h * aux.a23
    m32 = -h * aux.a32
    m33 = 1.0 - h * aux.a33
    f3 = h * dx[I_FH]
    m22 -= m23 * m32 / m33
    f2 -= m23 * f3 / m33
    cap = aux.brake_cap
    if cap > 0.0:
        # stick: the wheel speed ends at 0; the brake torque that takes is what row 1 leaves over
        d1 = -x[2]
        d2 = (f2 - m21 * d1) / m22
        t_need = (f1 - m11 * d1 - m12 * d2) * j_w / h
        if abs(t_need) > cap:  # slip at full capacity, opposing the motion it could not stop
            f1 -= h * math.copysign(cap, t_need) / j_w
            det = m11 * m22 - m12 * m21
            d1 = (f1 * m22 - m12 * f2) / det
            d2 = (m11 * f2 - m21 * f1) / det
    else:
        det = m11 * m22 - m12 * m21
        d1 = (f1 * m22 - m12 * f2) / det
        d2 = (m11 * f2 - m21 * f1) / det
    out = list(map(add, x, map(mul, repeat(h), dx)))  # [xi + h * di for xi, di in zip(x, dx)]
    out[2] = x[2] + d1
    out[3] = x[3] + d2
    out[I_FH] = x[I_FH] + (f3 - m32 * d2) / m33
    link = p.link
    if out[5] > link.lift_max:
        out[5] = link.lift_max
    elif out[5] < link.lift_min:
        out[5] = link.lift_min
    if out[6] > link.tilt_max:
        out[6] = link.tilt_max
    elif out[6] < link.tilt_min:
        out[6] = link.tilt_min
    # out[i] = max(out[i], 0.0) for the volume and the pile's states
    if 0.0 > out[7]:
        out[7] = 0.0
    if 0.0 > out[I_FH]:
        out[I_FH] = 0.0
    if 0.0 > out[I_FU]:
        out[I_FU] = 0.0
    if 0.0 > out[I_DEP]:
        out[I_DEP] = 0.0
    return out
