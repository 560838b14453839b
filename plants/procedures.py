"""Standard test procedures run on any wheel-loader plant (they use only the contract's names).

``empty_hydraulic_cycle`` is the SAE J732-style hydraulic cycle of the reference sheet: standing in
N at full throttle, the empty bucket fully rolled back, then full lift lever to the upper stop,
full dump to the dump stop, and lowering to the bottom stop.  The LiuGong 856III sheet gives
10.5 s for raise + dump + lower.
"""

from __future__ import annotations

from typing import Any

__all__ = ["empty_hydraulic_cycle"]

NEUTRAL = {"throttle": 1.0, "brake": 0.0, "steer": 0.0, "lift": 0.0, "tilt": 0.0, "gear": "N"}


def _u(**kw: Any) -> dict[str, Any]:
    out = dict(NEUTRAL)
    out.update(kw)
    return out


def empty_hydraulic_cycle(plant: Any, machine: Any, site: Any, *, h: float = 0.02,
                          max_steps: int = 2000) -> tuple[float, list[float]]:
    """(total s, [raise, dump, lower] s) of the empty bucket's hydraulic cycle on ``plant``.

    Raises RuntimeError when the bucket does not roll back in the 4 s spin-up (the dump time is
    defined from full roll-back) or a stop is not reached within ``max_steps`` steps.
    """
    r = plant.reset(machine, site)
    for _ in range(200):  # roll the bucket back fully and spin the engine up
        r = plant.step(_u(tilt=1.0), h)
    if not r.signals["bucket_tilted_back"]:
        raise RuntimeError("the bucket did not roll back fully before the hydraulic cycle")
    start, parts = r.t, []
    for inputs, done in ((_u(lift=1.0), "lift_at_top"), (_u(tilt=-1.0), "bucket_dumped"),
                         (_u(lift=-1.0), "lift_at_bottom")):
        t0 = r.t
        for _ in range(max_steps):
            r = plant.step(inputs, h)
            if r.signals[done]:
                break
        else:
            raise RuntimeError(f"{done} not reached within {max_steps * h:g} s")
        parts.append(r.t - t0)
    return r.t - start, parts
