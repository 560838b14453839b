"""Load-sensing working hydraulics: pump flow from engine speed, flow sharing, relief, pump torque.

One variable-displacement LS pump (``displacement_m3`` per rev at full stroke) feeds the lift and
tilt valves.  A lever at full stroke asks for the pump's full flow at high idle; the pump delivers
the sum of the demands up to its maximum at the present engine speed, and when the demand exceeds
it the functions share the flow in proportion to their demands (flow sharing).  The pump pressure is
the highest load pressure of the functions that take flow plus the LS margin (``standby_pressure``),
capped at the relief pressure; a function whose load pressure leaves no margin below the relief
pressure slows to a stop (the pump destrokes at cut-off instead of dumping flow over the relief).

* raising and rolling back push the head side: speed = flow / head area / lever;
* lowering floats on gravity (no pump flow) at ``lower_speed_factor`` times the full raise speed;
* dumping meters the rod side and the load's weight helps: the bucket turns ``dump_speed_factor``
  times faster than the pump flow alone would move it;
* with no demand the pump idles at the standby pressure with a standby flow (``STANDBY_FLOW`` of
  its maximum: leakage and pilot flow).

Relief: a load that would need more than the relief pressure makes the cylinder yield (the port
relief valve opens and passes the oil the load pushes out), whatever the lever says: the cylinder's
pressure rises over the relief setting by at most the valve's override (``relief_override`` of the
setting, reached at the valve's rated flow, taken as the pump's maximum), and the cylinder gives way
at the rate that flow allows.  So no cylinder holds a load far above relief.  ``hold`` is the share
of the load the cylinder carries; the rest is not passed on to the machine.

Anti-stall (engine-speed-sensing pump control): the pump may take at most
``a(n) * tau_max`` from the engine, tau_max its torque at relief and full stroke, with ``a`` rising
linearly from 0 at ``antistall_zero_rpm`` to 1 at ``antistall_full_rpm``; above that limit the pump
destrokes and every working function slows in proportion.  So the hydraulics cannot lug the engine
below idle.

Pump shaft torque  tau = p * D_eff / (2 pi eta_m)  with  D_eff = Q / (n eta_v)  (n in rev/s).
The cylinder speeds slow to zero over a cushion before the end stops (end-of-stroke cushioning), so
the model has no hard discontinuities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["CUSHION", "STANDBY_FLOW", "HydraulicState", "HydraulicsModel", "pump_torque"]

STANDBY_FLOW = 0.02  # fraction of the maximum flow delivered at standby
CUSHION = 2.0 * math.pi / 180.0  # rad before an end stop over which a cylinder slows to zero
RELIEF_BAND = 0.05  # fraction of the relief pressure over which a stalling function slows down


def pump_torque(pressure: float, displacement: float, mechanical_efficiency: float) -> float:
    """Shaft torque [N m] of a pump at ``pressure`` [Pa] and displacement [m^3/rev]."""
    return pressure * displacement / (2.0 * math.pi * mechanical_efficiency)


def _room(angle: float, lo: float, hi: float, rate_sign: float) -> float:
    room = (hi - angle) / CUSHION if rate_sign > 0 else (angle - lo) / CUSHION
    return 0.0 if room <= 0.0 else min(1.0, room)


@dataclass(slots=True)
class HydraulicState:
    """The hydraulic operating point of one instant."""

    lift_rate: float  # rad/s of the lift angle
    tilt_rate: float  # rad/s of the tilt angle
    flow: float  # pump flow, m^3/s
    pressure: float  # pump pressure, Pa
    lift_pressure: float
    tilt_pressure: float
    torque: float  # pump shaft torque, N m
    displacement: float  # effective displacement, m^3/rev
    lift_hold: float = 1.0  # share of the lift load the cylinders carry (< 1 while the relief yields)


@dataclass(frozen=True)
class HydraulicsModel:
    displacement: float
    p_max: float
    p_standby: float
    eta_v: float
    eta_m: float
    a_lift: float  # head-side area of all lift cylinders
    a_tilt: float  # head-side area of the tilt cylinder(s)
    a_tilt_rod: float
    q_valve: float  # flow a full lever asks for: the pump's maximum at high idle
    lower_factor: float
    dump_factor: float
    override: float = 0.05  # relief override at rated flow, fraction of the setting
    w_as0: float = 0.0  # rad/s: anti-stall, no pump torque at or below
    w_as1: float = 0.0  # rad/s: anti-stall, the whole pump torque from here up

    @classmethod
    def from_model(cls, hyd, w_high_idle: float) -> HydraulicsModel:
        def head(c):
            return c.count * math.pi / 4.0 * c.bore_m**2

        def rod_side(c):
            if c.rod_m >= c.bore_m:
                raise ValueError("hydraulics: a cylinder's rod must be thinner than its bore")
            return c.count * math.pi / 4.0 * (c.bore_m**2 - c.rod_m**2)

        return cls(
            displacement=hyd.displacement_m3,
            p_max=hyd.max_pressure_Pa,
            p_standby=hyd.standby_pressure_Pa,
            eta_v=hyd.volumetric_efficiency,
            eta_m=hyd.mechanical_efficiency,
            a_lift=head(hyd.lift),
            a_tilt=head(hyd.tilt),
            a_tilt_rod=rod_side(hyd.tilt),
            q_valve=hyd.displacement_m3 * w_high_idle / (2.0 * math.pi) * hyd.volumetric_efficiency,
            lower_factor=hyd.lower_speed_factor,
            dump_factor=hyd.dump_speed_factor,
            override=hyd.relief_override,
            w_as0=hyd.antistall_zero_rpm * math.pi / 30.0,
            w_as1=hyd.antistall_full_rpm * math.pi / 30.0,
        )

    def max_flow(self, w: float) -> float:
        """Pump flow [m^3/s] at full displacement and engine speed ``w`` rad/s."""
        return self.displacement * max(w, 0.0) / (2.0 * math.pi) * self.eta_v

    def _stall(self, p_load: float) -> float:
        free = (self.p_max - self.p_standby - p_load) / (RELIEF_BAND * self.p_max)
        return 0.0 if free <= 0.0 else min(1.0, free)

    def relief(self, p_load: float) -> tuple[float, float]:
        """(pressure the cylinder holds, yield flow [m^3/s] through its relief) under load ``p_load``."""
        if p_load <= self.p_max:
            return p_load, 0.0
        over = (p_load - self.p_max) / (self.override * self.p_max)
        if over >= 1.0:
            return self.p_max * (1.0 + self.override), self.q_valve
        return p_load, over * self.q_valve

    def torque_limit(self, w: float) -> float:
        """The most torque [N m] the anti-stall control lets the pump take at engine speed ``w`` rad/s."""
        full = pump_torque(self.p_max, self.displacement, self.eta_m)
        if w >= self.w_as1:
            return full
        if w <= self.w_as0:
            return 0.0
        return full * (w - self.w_as0) / (self.w_as1 - self.w_as0)

    def operate(
        self,
        w: float,
        lift: float,
        tilt: float,
        lift_torque: float,
        tilt_torque: float,
        lift_angle: float,
        tilt_angle: float,
        linkage,
        levers: tuple[float, float] | None = None,
    ) -> HydraulicState:
        """Cylinder rates, pump flow, pressure and torque for levers ``lift``, ``tilt`` in -1..1.

        ``lift_torque`` / ``tilt_torque`` are the torques the cylinders must give to hold the load
        (:meth:`LinkageModel.lift_torque`); ``linkage`` supplies the end stops and, unless ``levers``
        gives (lift, tilt) levers (:meth:`LinkageModel.levers` at these angles, as the lumped plant
        passes them), its constant levers stroke / range (the planar plant's).
        """
        # The hot path of both plants: relief, _room, _stall, max_flow, torque_limit and pump_torque
        # are written out here with the same arithmetic, and max(a, b) as (b if b > a else a), which
        # is what max does (NaN included), so the results are bit for bit theirs.
        ll, tl = (linkage.lift_lever, linkage.tilt_lever) if levers is None else levers
        p_max, p_sb, a_lift, q_valve = self.p_max, self.p_standby, self.a_lift, self.q_valve
        lift_min, lift_max = linkage.lift_min, linkage.lift_max
        p_lift_need = (0.0 if 0.0 > lift_torque else lift_torque) / (ll * a_lift)
        p_tilt_need = (0.0 if 0.0 > tilt_torque else tilt_torque) / (tl * self.a_tilt)
        if p_lift_need <= p_max:
            p_lift, yield_l = p_lift_need, 0.0
        else:
            p_lift, yield_l = self.relief(p_lift_need)
        if p_tilt_need <= p_max:
            p_tilt, yield_t = p_tilt_need, 0.0
        else:
            p_tilt, yield_t = self.relief(p_tilt_need)
        q_l = q_t = 0.0
        lower_rate = dump_rate = 0.0
        if yield_l > 0.0:  # the load pushes the arm down through the relief, whatever the lever
            lower_rate = -yield_l / (a_lift * ll) * _room(lift_angle, lift_min, lift_max, -1.0)
            lift = (0.0 if 0.0 < lift else lift) if lift > 0.0 else lift  # min(lift, 0.0)
        if lift > 0.0:
            room = (lift_max - lift_angle) / CUSHION
            q_l = lift * q_valve * (0.0 if room <= 0.0 else (room if room < 1.0 else 1.0))  # min(1.0, room)
            free = (p_max - p_sb - p_lift) / (RELIEF_BAND * p_max)
            q_l *= 0.0 if free <= 0.0 else (free if free < 1.0 else 1.0)
        elif lift < 0.0:
            room = _room(lift_angle, lift_min, lift_max, -1.0)
            lowered = lift * self.lower_factor * q_valve / (a_lift * ll) * room
            if lowered < lower_rate:  # min(lower_rate, lowered)
                lower_rate = lowered
        if tilt > 0.0 and yield_t <= 0.0:
            room = (linkage.tilt_max - tilt_angle) / CUSHION
            q_t = tilt * q_valve * (0.0 if room <= 0.0 else (room if room < 1.0 else 1.0))
            free = (p_max - p_sb - p_tilt) / (RELIEF_BAND * p_max)
            q_t *= 0.0 if free <= 0.0 else (free if free < 1.0 else 1.0)
        elif tilt < 0.0:
            q_t = -tilt * q_valve * _room(tilt_angle, linkage.tilt_min, linkage.tilt_max, -1.0)
        q_avail = self.displacement * (0.0 if 0.0 > w else w) / (2.0 * math.pi) * self.eta_v
        q_sb = STANDBY_FLOW * q_avail
        demand = q_l + q_t
        share = 1.0
        if demand > q_avail - q_sb and demand > 0.0:
            spare = q_avail - q_sb
            share = (0.0 if 0.0 > spare else spare) / demand  # max(q_avail - q_sb, 0.0) / demand
        eta_m = self.eta_m
        if demand > 0.0 and w > 1e-6:
            # anti-stall: the flow whose torque the engine speed allows (standby flow at standby first)
            p_l = p_lift if q_l > 0.0 else 0.0
            p_t = p_tilt if q_t > 0.0 else 0.0
            p_work = (p_t if p_t > p_l else p_l) + p_sb  # min(max(p_l, p_t) + p_sb, p_max)
            if p_max < p_work:
                p_work = p_max
            per_flow = p_work * (2.0 * math.pi / (w * self.eta_v)) / (2.0 * math.pi * eta_m)  # N m per m^3/s
            if w >= self.w_as1:  # torque_limit(w)
                limit = p_max * self.displacement / (2.0 * math.pi * eta_m)  # pump_torque(p_max, ...)
            elif w <= self.w_as0:
                limit = 0.0
            else:
                limit = (p_max * self.displacement / (2.0 * math.pi * eta_m) * (w - self.w_as0)
                         / (self.w_as1 - self.w_as0))
            allowed = (limit - per_flow * q_sb) / per_flow
            if demand * share > allowed:
                share = (0.0 if 0.0 > allowed else allowed) / demand
        q_l *= share
        q_t *= share
        if yield_t > 0.0:  # the pile tips the bucket forward through the tilt relief
            tilt_rate = -yield_t / (self.a_tilt * tl) * _room(tilt_angle, linkage.tilt_min, linkage.tilt_max, -1.0)
            p_t_active = 0.0
        elif tilt < 0.0:
            dump_rate = -q_t * self.dump_factor / (self.a_tilt_rod * tl)
            tilt_rate = dump_rate
            p_t_active = 0.0
        else:
            tilt_rate = q_t / (self.a_tilt * tl)
            p_t_active = p_tilt if q_t > 0.0 else 0.0
        lift_rate = q_l / (a_lift * ll) if lift > 0.0 else lower_rate
        p_l_active = p_lift if q_l > 0.0 else 0.0
        # min(max(p_l_active, p_t_active) + p_sb, p_max)
        pressure = (p_t_active if p_t_active > p_l_active else p_l_active) + p_sb
        if p_max < pressure:
            pressure = p_max
        flow = q_l + q_t + q_sb
        if w > 1e-6:
            disp = flow * 2.0 * math.pi / (w * self.eta_v)
        else:
            disp = 0.0
        torque = pressure * disp / (2.0 * math.pi * eta_m)
        hold = p_lift / p_lift_need if p_lift_need > p_lift else 1.0
        return HydraulicState(lift_rate, tilt_rate, flow, pressure, p_lift, p_tilt, torque, disp, hold)
