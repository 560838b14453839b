"""The planar wheel loader: a 2-D pymunk machine that digs a settled granular gravel pile.

Registered as ``planar`` in the entry-point group ``ruledsl.plants``.  It offers the same inputs,
sensed signals and telemetry as the lumped plant (``plants.contract``), so one ruleset drives both.
What the lumped plant takes from an empirical digging formula here emerges from contacts: the
digging resistance is the contact impulse of the particles on the bucket, and the payload is the mass
of the particles inside the bucket.

Modules: :mod:`plants.planar.pile` (build, settle, cache), :mod:`plants.planar.world` (space,
lanes, batch reads), :mod:`plants.planar.machine` (bodies and joints), :mod:`plants.planar.drive`
(engine, converter, transmission, pump), :mod:`plants.planar.topview` (heading, V-pattern),
:mod:`plants.planar.run` (one operator step: sub-steps, accounting, failures, signals),
:mod:`plants.planar.view` (snapshot and animation).  The KPIs are the wheel-loader ones of
:mod:`plants.report` plus ``particles``.  Building the spec imports none of them, so
``ruledsl check`` does not import pymunk.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

from ruledsl.errors import PlantError
from ruledsl.plant.base import PlantBase
from ruledsl.plant.interface import Signal, StepResult

from ..contract import wheel_loader_spec

__all__ = ["ACCOUNTING", "PlanarPlant", "cycle_kpis"]

DOC = ("2-D side view in pymunk: chassis on two driven wheels, lift arm and bucket on pivots with "
       "force-capped hydraulic actuators, digging a settled pile of >= 2,000 particles")

#: The planar plant's own telemetry beside the contract's: the mass balance of the bucket, each a
#: running total over the episode like ``delivered_mass`` (the particles are counted one by one).
ACCOUNTING: tuple[Signal, ...] = (
    Signal("carried_mass", "kg", 0.0, 1e12, False,
           "mass of material carried out of the pile so far (riding on the bucket as it leaves the pile lane)"),
    Signal("spilled_mass", "kg", 0.0, 1e12, False,
           "mass of carried material that fell beside the truck so far (it stays on the haul road)"),
    Signal("returned_mass", "kg", 0.0, 1e12, False,
           "mass of carried material still in the bucket when it came back to the pile, so far"),
)


def cycle_kpis(df_cycle, *, machine, site, rate: float) -> dict[str, float | None]:
    """:func:`plants.report.cycle_kpis`, ``particles`` (the pile's size, ``site.pile.particles``) and
    the bucket's mass balance over the cycle:

    * ``carried_kg``: the mass that rode out of the pile on the bucket (the rise of ``carried_mass``);
    * ``spilled_kg``: what of it fell beside the truck; ``returned_kg``: what was still in the bucket
      when it came back to the pile (it is carried out again with the next bucket);
    * ``payload_kg`` (what reached the truck) is then ``carried_kg - spilled_kg - returned_kg``,
      particle for particle; ``balance_error`` is the relative miss of that sum (0 when every
      particle is accounted for).

    The runner averages every numeric per-cycle KPI into ``summary.json``, so ``particles`` appears
    there beside the lumped plant's keys.
    """
    import numpy as np

    from ..report.kpis import column
    from ..report.kpis import cycle_kpis as wheel_loader_kpis

    out = dict(wheel_loader_kpis(df_cycle, machine=machine, site=site, rate=rate))
    out["particles"] = int(site.pile.particles)
    for key, name in (("carried_kg", "carried_mass"), ("spilled_kg", "spilled_mass"),
                      ("returned_kg", "returned_mass")):
        vals = column(df_cycle, name)
        good = vals[np.isfinite(vals)]
        out[key] = float(good[-1] - good[0]) if good.size else None
    carried, delivered = out["carried_kg"], out.get("payload_kg")
    if carried and delivered is not None:
        out["balance_error"] = (carried - out["spilled_kg"] - out["returned_kg"] - delivered) / carried
    else:
        out["balance_error"] = None
    return out


#: ``particles`` is a setting of the run: the summary has the integer, not a mean (``ruledsl.run``).
cycle_kpis.per_run = ("particles",)
#: What a cycle delivered to the truck: a completed cycle with 0 is a warning (``ruledsl.timeouts``).
cycle_kpis.delivered = "payload_kg"


class PlanarPlant(PlantBase):
    """The planar plant.  Options (the runner passes ``plant_options`` as keyword arguments):

    ``animate``: record frames for ``animation.gif``; ``particles``: override the site's particle
    count; ``dt``: physics step (s, default 1/240: the pile slumps at 1/60); ``iterations``: solver
    iterations (10); ``sleep``: resting bodies sleep after 0.5 s below 0.05 m/s (on by default: about
    twice as fast, since most of the pile rests while the machine is away; it changes the result a
    little, so ``sleep=False`` is the reference); ``use_cache``: load and store settled piles (on).
    """

    spec = wheel_loader_spec("planar", max_step=0.05, doc=DOC, kpis=cycle_kpis)
    spec = dataclasses.replace(spec, signals=spec.signals + ACCOUNTING)

    def __init__(self, *, animate: bool = False, particles: int | None = None, dt: float = 1 / 240,
                 iterations: int = 10, sleep: bool = True, use_cache: bool = True,
                 frame_interval: float = 0.2, jam_time: float = 2.5, stuck_time: float = 6.0):
        if not (dt > 0 and dt <= 0.02):
            raise PlantError(f"plant 'planar': dt must be in (0, 0.02] s, got {dt!r}")
        if particles is not None and int(particles) < 0:
            raise PlantError(f"plant 'planar': particles must be >= 0, got {particles!r}")
        self.options = {"animate": bool(animate), "particles": None if particles is None else int(particles),
                            "dt": float(dt), "iterations": int(iterations), "sleep": bool(sleep),
                            "use_cache": bool(use_cache), "frame_interval": float(frame_interval),
                            "jam_time": float(jam_time), "stuck_time": float(stuck_time)}
        self._sim = None
        self.last_pile = None  # the PileState of the last reset (tests read from_cache)

    # ------------------------------------------------------------------ interface
    def reset(self, machine=None, site=None, *, seed: int = 0) -> StepResult:
        from .run import Simulation

        if machine is None:
            machine = self.spec.model("machine")()
        if site is None:
            site = self.spec.model("site")()
        self._sim = Simulation(machine, site, seed=int(seed), **self.options)
        self.begin_episode()
        self.last_pile = self._sim.pile
        return self._sim.observe()

    def step(self, inputs: Mapping[str, float | str], h: float) -> StepResult:
        self.check_step(inputs, h)
        r = self._sim.step(inputs, float(h))
        if r.status == "failed":
            self._failed = r.reason
        return r

    def close(self) -> None:
        self.mark_closed()
        # keep the recorded frames for artifacts(); drop the space (the heavy part)
        if self._sim is not None:
            self._sim.release()

    def artifacts(self, out_dir, progress=None) -> list[Path]:
        """Write ``planar_snapshot.png`` (always) and ``animation.gif`` (when built with animate).

        ``progress(stage, done, total)`` hears of each file and of every frame of the animation.
        """
        if self._sim is None:
            return []
        from .view import write_artifacts

        return write_artifacts(self._sim, Path(out_dir), animate=self.options["animate"], progress=progress)
