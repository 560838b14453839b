"""The lumped wheel-loader plant: :mod:`plants.lumped.model` behind the ruledsl plant interface.

Registered as the plant ``lumped`` (entry point group ``ruledsl.plants``).  :class:`LumpedPlant`
holds the state, chooses the sub-steps and integrator, shifts gears on the communication grid and
turns the state into the sensed signals and telemetry; the equations are in the model.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from plants.components.linkage import DEG
from plants.components.transmission import Shifter
from plants.components.tyre import axle_loads
from plants.contract import wheel_loader_spec
from ruledsl.errors import PlantError
from ruledsl.plant.base import PlantBase
from ruledsl.plant.interface import StepResult

from .model import (
    N_STATES,
    PILE_MARGIN,
    STATE_NAMES,
    STOP_TOL,
    G,
    LumpedParams,
    derivatives,
    imex_step,
    wrap_angle,
)

__all__ = ["SPEC", "LumpedPlant"]


SPEC = wheel_loader_spec(
    "lumped",
    max_step=0.05,
    doc="Lumped ~20 t wheel loader: engine, 3-element converter, powershift, 4WD tyres, LS hydraulics, "
    "FEE digging on a non-depleting gravel face; IMEX fixed sub-steps (see docs/plants.md).",
)


class LumpedPlant(PlantBase):
    """The lumped wheel-loader plant behind the :mod:`ruledsl.plant` interface."""

    spec = SPEC
    plant_label = "lumped"

    def __init__(self, *, integrator: str = "imex", substep: float = 0.01, substep_pile: float | None = 0.005,
                 rtol: float = 1e-8) -> None:
        if integrator not in ("imex", "radau"):
            raise PlantError(f"lumped: unknown integrator {integrator!r} (use 'imex' or 'radau')")
        for name, val in (("substep", substep), ("substep_pile", substep if substep_pile is None else substep_pile)):
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not (val > 0 and math.isfinite(val)):
                raise PlantError(f"lumped: {name} must be a positive number, got {val!r}")
        self.integrator = integrator
        self.substep = float(substep)
        # the bucket filling is the one fast-varying part of the cycle: finer sub-steps while the edge
        # is in (or within PILE_MARGIN of) the pile, coarse ones elsewhere
        self.substep_pile = float(substep if substep_pile is None else substep_pile)
        self.rtol = float(rtol)
        self._p: LumpedParams | None = None
        self._last = None

    # ------------------------------------------------------------------ interface
    def reset(self, machine=None, site=None, *, seed: int = 0) -> StepResult:
        from plants.machine import Machine, Site

        machine = Machine() if machine is None else machine
        site = Site() if site is None else site
        try:
            p = LumpedParams(machine, site)
        except ValueError as exc:
            raise PlantError(f"lumped: machine or site cannot be modelled: {exc}") from None
        self._p = p
        self.begin_episode()
        eng = p.engine
        w0 = eng.w_low_idle
        x = [0.0] * N_STATES
        x[0] = w0
        x[4] = w0  # the free turbine turns with the pump in N
        x[5] = p.link.lift_min + 2.0 * DEG  # bucket just off the ground
        x[6] = p.link.tilt_for(x[5], 0.0)  # bucket bottom level
        # the engine idles in N: the lag state holds the torque that balances pump and hydraulic drag
        x[1] = self._idle_torque(x)
        self._x = x
        self._shift = Shifter(p.trans.shift_time)
        self._u = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self._last = None
        return self._result("ok", None)

    def step(self, inputs: Mapping[str, float | str], h: float) -> StepResult:
        self.check_step(inputs, h)
        p = self._p
        sh = self._shift
        old_ratio = p.trans.ratio(sh.engaged)
        sh.select(str(inputs["gear"]))
        ratio = p.trans.ratio(sh.engaged)
        x = self._x
        if old_ratio != 0.0 and ratio == 0.0:
            x[4] = old_ratio * x[2]  # the turbine keeps the speed the wheels gave it
        u = (ratio, float(inputs["throttle"]), float(inputs["brake"]), float(inputs["steer"]),
             float(inputs["lift"]), float(inputs["tilt"]))
        try:
            if self.integrator == "imex":
                a = self._last[1] if self._last is not None else None
                near = a is not None and a.edge_x > -PILE_MARGIN and a.edge_y < p.pile.height + PILE_MARGIN
                n = max(1, math.ceil(h / (self.substep_pile if near else self.substep) - 1e-9))
                hs = h / n
                # the observation of the last step evaluated the model at this state: reuse it when the
                # inputs are the same (bit-for-bit the same arithmetic as evaluating again)
                known = self._last if (self._last is not None and u == self._u) else None
                for _ in range(n):
                    x = imex_step(p, x, u, hs, known)
                    known = None
            else:
                x = self._radau(x, u, h)
        except (ArithmeticError, ValueError, IndexError) as exc:
            return self._fail(f"numerical failure: {exc}", h)
        if ratio != 0.0:
            x[4] = ratio * x[2]
        self._x = x
        self._u = u
        sh.advance(h)
        self.advance_time(h)
        if not math.isfinite(sum(x)):  # any NaN or inf makes the sum non-finite
            return self._fail("the state is not finite (NaN or overflow)", 0.0)
        res = self._result("ok", None)
        if res.status == "failed":
            self._failed = res.reason
        return res

    def close(self) -> None:
        self.mark_closed()

    # ------------------------------------------------------------------ internals
    def _idle_torque(self, x: list[float]) -> float:
        p = self._p
        _, aux = derivatives(p, x, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), want_aux=True)
        return aux.tau_p + aux.tau_h

    def _fail(self, reason: str, h: float) -> StepResult:
        if h:
            self.advance_time(h)
        return self.failed_result(reason)

    def _radau(self, x: list[float], u: tuple, h: float) -> list[float]:
        from scipy.integrate import solve_ivp

        p = self._p
        scale = [10.0, 100.0, 1.0, 0.1, 10.0, 0.01, 0.01, 0.01, 0.1, 0.1, 0.01, 0.01,
                 1e-4, 1e3, 1e3, 1e3, 1.0, 1.0, 1e3, 1e3, 0.01]
        atol = [self.rtol * s for s in scale]

        def fun(_t, y):
            return derivatives(p, list(y), u)[0]

        sol = solve_ivp(fun, (0.0, h), x, method="Radau", rtol=self.rtol, atol=atol)
        if not sol.success:
            raise ArithmeticError(f"Radau failed: {sol.message}")
        return [float(v) for v in sol.y[:, -1]]

    def state(self) -> dict[str, float]:
        """The state vector by name (for tests and the energy balance)."""
        return dict(zip(STATE_NAMES, self._x))

    def _result(self, status: str, reason: str | None) -> StepResult:
        p = self._p
        x = self._x
        dx, a = derivatives(p, x, self._u, want_aux=True)
        self._last = (dx, a)
        link = p.link
        we, _, _ww, v, _, tl, tt, vol, X, Y, psi, phi = x[:12]
        beta = a.beta
        eps = p.pile.local_slope(a.edge_x)
        delta = math.atan2(a.w_e, a.u_e)
        cpsi, spsi = math.cos(psi), math.sin(psi)
        ex_w = X + cpsi * a.edge_fwd
        ey_w = Y + spsi * a.edge_fwd
        d_pile = p.toe_x - ex_w
        if cpsi > 0.05:
            d_pile /= cpsi
        d_pile = d_pile if d_pile < 1e6 else 1e6  # max(-1e6, min(1e6, d_pile)), NaN included
        d_pile = d_pile if d_pile > -1e6 else -1e6
        qx, qy = ex_w - p.truck_c[0], ey_w - p.truck_c[1]
        qn = abs(qx * p.truck_n[0] + qy * p.truck_n[1]) - p.truck_half_w
        qt = abs(qx * p.truck_t[0] + qy * p.truck_t[1]) - p.truck_half_l
        d_truck = math.hypot(0.0 if 0.0 > qn else qn, 0.0 if 0.0 > qt else qt)  # max(q, 0.0) of each
        half = 0.5 * p.wheelbase
        cab_x, cab_y = X - half * cpsi, Y - half * spsi
        pile_b = wrap_angle(math.atan2(-cab_y, p.toe_x - cab_x) - psi)
        truck_b = wrap_angle(math.atan2(p.truck_c[1] - cab_y, p.truck_c[0] - cab_x) - psi)
        slip = abs(a.slip)
        if 1.0 < slip:  # min(abs(slip), 1.0)
            slip = 1.0
        signals = {
            "speed": v, "wheel_slip": slip, "engine_speed": we, "lift_angle": tl, "bucket_angle": beta,
            "edge_x": a.edge_x, "edge_y": a.edge_y, "edge_depth": a.depth,
            "edge_in_pile": 1.0 if a.depth > 0.0 else 0.0, "edge_bearing": delta, "pile_slope": eps,
            "attack_angle": wrap_angle(delta - beta), "clearance_angle": eps - beta, "bucket_to_slope": beta - eps,
            "bucket_fill": vol / p.pile.heaped,
            "bucket_tilted_back": 1.0 if tt >= link.tilt_max - STOP_TOL else 0.0,
            "bucket_dumped": 1.0 if tt <= link.tilt_min + STOP_TOL else 0.0,
            "lift_at_top": 1.0 if tl >= link.lift_max - STOP_TOL else 0.0,
            "lift_at_bottom": 1.0 if tl <= link.lift_min + STOP_TOL else 0.0,
            "bucket_height": a.hinge_y, "heading": psi, "articulation": phi,
            "distance_to_pile": d_pile, "distance_to_truck": d_truck,
            "bucket_over_truck": 1.0 if a.over_truck >= 0.5 else 0.0, "pile_bearing": pile_b, "truck_bearing": truck_b,
            "gear_engaged": 1.0 if self._shift.in_gear else 0.0,
        }
        hs = a.hyd
        telemetry = {
            "engine_torque": a.tau_e, "power_engine": a.tau_e * we, "power_drivetrain": a.tau_p * we,
            "power_hydraulics": a.tau_h * we, "fuel_rate": a.fuel, "converter_slip": 1.0 - a.sr,
            "converter_speed_ratio": a.sr, "pump_displacement": hs.displacement, "pump_pressure": hs.pressure,
            "lift_pressure": hs.lift_pressure, "tilt_pressure": hs.tilt_pressure, "tractive_force": a.f_t,
            "digging_force": a.f_x, "payload_mass": p.density * vol, "delivered_mass": x[16],
            "x": X, "y": Y,
        }
        info = {"fuel_kg": x[12], "energy_engine_J": x[13], "energy_drivetrain_J": x[14],
                "energy_hydraulics_J": x[15], "spilled_kg": x[17], "front_axle_N": a.front,
                "rear_axle_N": a.rear, "gear": self._shift.engaged}
        if status == "ok":
            if we < 0.5 * p.engine.w_low_idle:
                status, reason = "failed", f"engine stalled ({we * 30 / math.pi:.0f} rpm)"
            else:
                # Tipping is judged on the static balance: a braking or accelerating machine may lift
                # its rear wheels for a moment (a quasi-static model has no pitch to let it rock back),
                # a bucket load beyond the tipping load tips it over.  In the pile or on the ground the
                # bucket is supported.
                front_s, rear_s = axle_loads(
                    p.mass_op, p.cg_x, p.cg_h, p.wheelbase, bucket_load=p.density * vol * G, bucket_x=a.load_x,
                )
                if rear_s < 0.0 and a.depth <= 0.0 and a.edge_y > 0.05:
                    status, reason = "failed", f"machine tipped forward (static rear axle load {rear_s / 1e3:.1f} kN)"
                elif front_s < 0.0:
                    status, reason = "failed", f"machine tipped backward (front axle load {front_s / 1e3:.1f} kN)"
        return StepResult(self._t, signals, telemetry, status, reason, info)
