"""Power train and hydraulics of the planar plant, in plain floats (called every physics sub-step).

Engine (full-load curve, idle governor, torque lag, Willans fuel line), torque converter (the
machine's SR/TR/K tables), powershift transmission (ratios, shift time, efficiency) and a shared
load-sensing pump (flow proportional to engine speed, split between lift and tilt when the levers
ask for more than it gives; force capped by relief pressure times piston area).  The multibody side
(wheels, arm, bucket) lives in :mod:`plants.planar_machine`; this module only turns speeds into
torques and flows, so it is the seam where the shared ``plants.components`` can be swapped in.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

__all__ = ["DriveOut", "Powertrain", "interp"]

RPM = 2 * math.pi / 60


def interp(x: float, xs: list[float], ys: list[float]) -> float:
    """Piecewise-linear table lookup, clamped at both ends."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = bisect_right(xs, x) - 1
    f = (x - xs[i]) / (xs[i + 1] - xs[i])
    return ys[i] + f * (ys[i + 1] - ys[i])


@dataclass
class DriveOut:
    """What the power train gives the multibody step."""

    wheel_torque: float  # total over all wheels, + drives forward
    lift_rate: float  # commanded lift-arm angular rate, rad/s (+ raises)
    tilt_rate: float  # commanded bucket angular rate, rad/s (+ rolls back)
    lift_torque_cap: float  # N m at the arm pivot (relief pressure x area x lever arm)
    tilt_torque_cap: float


class Powertrain:
    """Engine, converter, transmission and pump state; advanced with :meth:`advance`."""

    def __init__(self, machine):
        m = machine
        self.m = m
        e = m.engine
        self.rpm_curve = [float(v) for v in e.full_load_rpm]
        self.nm_curve = [float(v) for v in e.full_load_Nm]
        c = m.converter
        self.sr = [float(v) for v in c.speed_ratio]
        self.tr = [float(v) for v in c.torque_ratio]
        self.kk = [float(v) * float(c.K_scale) for v in c.capacity_K]
        h = m.hydraulics
        lk = m.linkage
        self.lift_area = h.lift.count * math.pi * h.lift.bore_m**2 / 4
        self.tilt_area = h.tilt.count * math.pi * h.tilt.bore_m**2 / 4
        lift_range = math.radians(lk.lift_angle_max_deg - lk.lift_angle_min_deg)
        tilt_range = math.radians(lk.bucket_angle_max_deg - lk.bucket_angle_min_deg)
        # lever arm of each cylinder about its pivot: stroke over swept angle (a linear linkage)
        self.lift_arm = h.lift.stroke_m / lift_range
        self.tilt_arm = h.tilt.stroke_m / tilt_range
        self.reset()

    def reset(self) -> None:
        self.w_e = float(self.m.engine.low_idle_rpm) * RPM
        self.t_e = 0.0  # delivered engine torque (lagged)
        self.gear = "N"
        self.shift_left = 0.0
        self.fuel = 0.0
        # last-step outputs for telemetry
        self.t_pump = 0.0
        self.t_turb = 0.0
        self.sr_now = 0.0
        self.p_pump = float(self.m.hydraulics.standby_pressure_Pa)
        self.q_pump = 0.0
        self.p_hyd = 0.0
        self.p_lift = 0.0
        self.p_tilt = 0.0
        self.fuel_rate = 0.0

    # ----------------------------------------------------------------- gearbox
    def ratio(self) -> float:
        """Signed overall ratio of the engaged gear (0 in neutral or during a shift)."""
        g = self.gear
        if self.shift_left > 0 or g == "N":
            return 0.0
        tr = self.m.transmission
        if g[0] == "F":
            return float(tr.forward_ratios[int(g[1]) - 1])
        return -float(tr.reverse_ratios[int(g[1]) - 1])

    def select(self, gear: str) -> None:
        if gear != self.gear:
            self.gear = gear
            self.shift_left = float(self.m.transmission.shift_time_s) if gear != "N" else 0.0

    @property
    def engaged(self) -> bool:
        return self.gear != "N" and self.shift_left <= 0

    # ----------------------------------------------------------------- one sub-step
    def converter(self, w_turbine: float) -> tuple[float, float]:
        """Pump and turbine torque for the current engine speed and a turbine speed."""
        w_e = max(self.w_e, 1.0)
        sr = w_turbine / w_e
        n = w_e / RPM
        if sr < 0.95:
            s = max(sr, 0.0)
            tp = (n / interp(s, self.sr, self.kk)) ** 2
            tt = tp * interp(s, self.sr, self.tr)
        else:  # coupling range: torque falls through zero at SR 1 (engine braking above)
            tp = (n / self.kk[-1]) ** 2 * (1.0 - sr) / 0.05
            tt = tp
        self.sr_now = sr
        return tp, tt

    def advance(self, dt: float, throttle: float, lift: float, tilt: float, w_wheel: float,
                lift_torque: float, tilt_torque: float, lift_w: float, tilt_w: float) -> DriveOut:
        """Advance the engine by ``dt`` and return the torques and rates for the next sub-step.

        ``w_wheel`` is the wheel speed (rad/s, + forward); ``lift_torque``/``tilt_torque`` the
        actuator torques of the last sub-step (from the joint impulses), ``lift_w``/``tilt_w`` the
        actuators' angular rates, used for the hydraulic pressures and power.
        """
        m = self.m
        e = m.engine
        if self.shift_left > 0:
            self.shift_left = max(0.0, self.shift_left - dt)
        n = self.w_e / RPM
        t_max = interp(n, self.rpm_curve, self.nm_curve)
        # idle governor: fuel up to full torque over the 60 rpm below low idle
        gov = min(1.0, max(0.0, (e.low_idle_rpm + 20.0 - n) / 60.0))
        t_cmd = max(throttle, gov) * t_max
        tau = max(float(e.torque_time_constant_s), dt)
        self.t_e += (t_cmd - self.t_e) * min(1.0, dt / tau)
        friction = float(e.friction_Nm) * (n / float(e.rated_speed_rpm))
        # drive train
        ratio = self.ratio()
        if ratio != 0.0:
            w_t = w_wheel * ratio
            tp, tt = self.converter(w_t)
            eta = float(m.transmission.efficiency)
            t_wheel = tt * ratio * (eta if tt * ratio * w_wheel >= 0 else 1.0 / eta)
        else:
            tp, tt = self.converter(self.w_e)  # turbine spins free with the pump: no torque
            tp = tt = 0.0
            t_wheel = 0.0
        self.t_pump, self.t_turb = tp, tt
        # hydraulics: pump flow shared between lift and tilt
        h = m.hydraulics
        q_max = h.displacement_m3 * self.w_e / (2 * math.pi) * h.volumetric_efficiency
        v_lift_full = q_max / self.lift_area  # cylinder speed with the whole flow
        v_tilt_full = q_max / self.tilt_area
        q_lift = max(lift, 0.0) * q_max  # lowering floats: no pump flow
        q_tilt = abs(tilt) * q_max
        share = min(1.0, q_max / (q_lift + q_tilt)) if q_lift + q_tilt > 0 else 1.0
        if lift >= 0:
            lift_rate = lift * share * v_lift_full / self.lift_arm
        else:
            lift_rate = lift * h.lower_speed_factor * v_lift_full / self.lift_arm
        tilt_rate = tilt * share * v_tilt_full / self.tilt_arm
        p_lift = abs(lift_torque) / (self.lift_arm * self.lift_area)
        p_tilt = abs(tilt_torque) / (self.tilt_arm * self.tilt_area)
        p_relief = float(h.max_pressure_Pa)
        self.p_lift = min(p_lift, p_relief)
        self.p_tilt = min(p_tilt, p_relief)
        active = []
        if lift > 0.01:
            active.append(self.p_lift)
        if abs(tilt) > 0.01:
            active.append(self.p_tilt)
        q_used = (q_lift + q_tilt) * share
        self.p_pump = min(p_relief, (max(active) if active else 0.0) + float(h.standby_pressure_Pa))
        self.q_pump = q_used
        self.p_hyd = self.p_pump * q_used / float(h.mechanical_efficiency)
        t_hyd = self.p_hyd / max(self.w_e, 1.0)
        # engine speed
        j = float(e.inertia_kgm2)
        self.w_e += dt * (self.t_e - friction - tp - t_hyd) / j
        self.w_e = max(self.w_e, 0.0)
        p_e = max(self.t_e, 0.0) * self.w_e
        p0 = e.p0_fraction * e.rated_power_W * (n / e.rated_speed_rpm) ** 2
        self.fuel_rate = (p_e + p0) / (e.eta_indicated * e.lhv_J_per_kg) if self.w_e > 1.0 else 0.0
        self.fuel += self.fuel_rate * dt
        return DriveOut(t_wheel, lift_rate, tilt_rate,
                        p_relief * self.lift_area * self.lift_arm, p_relief * self.tilt_area * self.tilt_arm)
