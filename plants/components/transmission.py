"""Powershift transmission F1-F4 / N / R1-R4 with a shift time, and the axles' final drive.

Ratios in the machine file are overall (gearbox x axle): turbine speed = ratio x wheel speed.  A
reverse gear has a negative ratio.  While a shift is in progress (``shift_time_s`` after a new gear
is selected, also when engaging from N) the clutches are open: no torque passes and the turbine
spins freely.  The driveline efficiency applies to the torque that reaches the wheels in either
direction of power flow.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Shifter", "TransmissionModel"]


@dataclass(frozen=True)
class TransmissionModel:
    ratios: dict[str, float]
    efficiency: float
    shift_time: float
    inertia: float  # turbine + gearbox at the turbine, kg m^2

    @classmethod
    def from_model(cls, tr) -> TransmissionModel:
        if len(tr.forward_ratios) != 4 or len(tr.reverse_ratios) != 4:
            raise ValueError("transmission: forward_ratios and reverse_ratios need four gears each")
        r = {f"F{i + 1}": float(x) for i, x in enumerate(tr.forward_ratios)}
        r.update({f"R{i + 1}": -float(x) for i, x in enumerate(tr.reverse_ratios)})
        r["N"] = 0.0
        return cls(r, tr.efficiency, tr.shift_time_s, tr.inertia_kgm2)

    def ratio(self, gear: str) -> float:
        """Signed overall ratio of ``gear`` (0 for N)."""
        return self.ratios[gear]

    def wheel_torque(self, turbine_torque: float, ratio: float) -> float:
        """Torque at the wheels (all together) from turbine torque: ratio x torque x efficiency."""
        return ratio * turbine_torque * self.efficiency

    def reflected_inertia(self, ratio: float) -> float:
        """Turbine and gearbox inertia seen at the wheels."""
        return self.inertia * ratio * ratio


@dataclass
class Shifter:
    """The gear actually engaged and the shift in progress.

    ``select`` is called once per communication step with the operator's selection; ``advance``
    adds elapsed time.  A shift completes at the first communication-step boundary at which
    ``shift_time`` has elapsed, so the drive-line mode is constant within every step (both the
    fixed-step and the reference integrator then integrate the same piecewise-smooth model).
    """

    shift_time: float
    engaged: str = "N"  # the gear whose clutches are closed ("N": none)
    target: str = "N"
    elapsed: float = 0.0

    def select(self, gear: str) -> None:
        if gear == self.target:
            return
        self.target = gear
        self.elapsed = 0.0
        self.engaged = "N"  # the old clutches open at once
        if gear == "N" or self.shift_time <= 0.0:
            self.engaged = gear

    def advance(self, dt: float) -> None:
        if self.engaged != self.target:
            self.elapsed += dt
            if self.elapsed >= self.shift_time - 1e-12:
                self.engaged = self.target

    @property
    def in_gear(self) -> bool:
        """The selected gear is engaged (True in N: nothing to engage)."""
        return self.engaged == self.target
