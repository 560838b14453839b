"""The shipped operator driving the lumped plant: whole cycles, not single rules.

These tests run ``rulesets/short_loading_cycle.rules`` unchanged through the runner and check what
a user of the ruleset relies on: every cycle completes without a plant failure, every phase of the
V-pattern is visited in every cycle, and the steady cycle lies inside the *hard* plausibility
bands of the reference sheet (shared/reference/wheel-loader.md, section 8: cycle 20-45 s, bucket
filling 2-12 s, payload above zero and never above half the full-turn tipping load, 6.8 t).  The
narrower target bands the params were tuned to are reported in docs, not asserted here, so that a
change of the plant's physics shows up as a real failure only when the operator stops working.

The last test repeats the paper's experiment (section 6): with a "weaker" torque converter the
same rules run the engine faster, burn more fuel and take longer.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ruledsl.run import RunSpec, run

RULES = Path(__file__).resolve().parents[2] / "rulesets" / "short_loading_cycle.rules"
PHASES = {
    "approach", "fill", "exit", "reverse_from_pile", "to_truck", "dump",
    "reverse_from_truck", "return_to_pile",
}


def _run(**kw) -> dict:
    spec = RunSpec(ruleset=str(RULES), plant="lumped", cycles=2, out=None, figures=False,
                   keep_timeseries=False, **kw)
    return run(spec)


@pytest.fixture(scope="module")
def default_run() -> dict:
    return _run()


@pytest.fixture(scope="module")
def weak_run() -> dict:
    return _run(sets={"machine.converter.K_scale": "1.16"})


def test_two_cycles_complete_and_visit_every_phase(default_run):
    s = default_run
    assert s["failure"] is None, s["failure"]
    assert s["cycles_completed"] == 2
    for c in s["cycles"]:
        assert c["completed"]
        assert set(c["phase_durations_s"]) == PHASES, c["phase_durations_s"]
        assert all(v > 0.0 for v in c["phase_durations_s"].values())


def test_the_steady_cycle_is_inside_the_hard_bands(default_run):
    c = default_run["cycles"][-1]  # the first cycle starts 10 m from the pile, not at the V's vertex
    assert 20.0 <= c["cycle_time_s"] <= 45.0, c["cycle_time_s"]
    assert 2.0 <= c["fill_time_s"] <= 12.0, c["fill_time_s"]
    assert 0.0 < c["payload_kg"] <= 6800.0, c["payload_kg"]
    # the fill ended on the operator's own exit triggers, not on the give-up time-out (12 s)
    assert c["phase_durations_s"]["fill"] < 11.9
    # something was delivered: the dump happened over the truck
    assert c["payload_kg"] > 0.5 * c["payload_at_exit_kg"]


def test_a_weaker_converter_runs_the_engine_faster_and_costs_fuel_and_time(default_run, weak_run):
    assert weak_run["failure"] is None, weak_run["failure"]
    base, weak = default_run["cycles"][-1], weak_run["cycles"][-1]
    assert weak["mean_engine_speed_rpm"] > base["mean_engine_speed_rpm"]
    assert weak["fuel_g"] > base["fuel_g"]
    assert weak["cycle_time_s"] > base["cycle_time_s"]
    # the same rules still end the weak machine's fill themselves (a stall is broken out, not
    # waited out to the 12 s time-out), and the load is still delivered
    assert weak["phase_durations_s"]["fill"] < 11.9
    assert 0.0 < weak["payload_kg"] <= 6800.0, weak["payload_kg"]
