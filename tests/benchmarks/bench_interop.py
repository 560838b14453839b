"""Interop: cost per communication step of the FMU plant (against the native lumped plant, measured
in the same run) and of the operator FMU (against the compiled operator).

1. *plant*: one cycle of ``rulesets/short_loading_cycle.rules`` on the native lumped plant is
   recorded (the inputs of every 20 ms step, through ``ruledsl.run.run``); the same inputs are then
   replayed, in turns, into ``LumpedPlant`` and into ``ContractFmuPlant`` (the plant ``fmu``) over
   the lumped plant exported with ``export_plant("lumped", ...)``, ``--repeat`` times.  Per step:
   the block's CPU time (``time.process_time``, the process's own work, which other jobs on the
   machine change least) and wall time over the steps; medians over the repeats; the ratio FMU /
   native of the medians (target: at most 2).  The two replays must end in the same observation.
2. *operator*: the observations of the recorded run are replayed into the compiled operator
   (``Operator.step`` with the runner's clamp, as ``ruledsl run`` does) and into the operator FMU
   through fmpy's ``FMU2Slave`` (``setReal``/``setBoolean`` of the signals read, ``doStep``,
   ``getReal``/``getInteger`` of the commands: what a co-simulation master does per step); per
   step medians and their ratio.  The FMU's commands must equal the operator's.
3. *run*: a whole ``run()`` of one cycle with each plant (ruleset compile, loop, KPIs; no files):
   real-time factor of the loop, median over the repeats.

    python tests/benchmarks/bench_interop.py [--repeat 7] [--json tests/benchmarks/results/interop.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from plants.lumped import LumpedPlant
from ruledsl.interop.export import export_operator, export_plant
from ruledsl.interop.fmu_plant import ContractFmuPlant
from ruledsl.plant.control import ControlStep
from ruledsl.run.loop import RunSpec, run

RULES = ROOT / "rulesets" / "short_loading_cycle.rules"
H = 0.02


class Recording:
    """A plant wrapper that keeps what the runner gave it and what it answered."""

    def __init__(self, plant):
        self.plant, self.spec = plant, plant.spec
        self.inputs: list[dict] = []
        self.observations: list[dict] = []

    def reset(self, machine, site, *, seed=0):
        r = self.plant.reset(machine, site, seed=seed)
        self.observations = [r.observation()]
        return r

    def step(self, inputs, h):
        self.inputs.append(dict(inputs))
        r = self.plant.step(inputs, h)
        self.observations.append(r.observation())
        return r

    def close(self):
        self.plant.close()


def replay_plant(plant, inputs) -> tuple[float, float, dict]:
    plant.reset(None, None)
    c0, w0 = time.process_time(), time.perf_counter()
    r = None
    for u in inputs:
        r = plant.step(u, H)
    c1, w1 = time.process_time(), time.perf_counter()
    n = len(inputs)
    return (c1 - c0) / n, (w1 - w0) / n, r.observation()


def replay_operator(op, control, observations) -> tuple[float, float, list]:
    op.reset()
    out = []
    c0, w0 = time.process_time(), time.perf_counter()
    for k, obs in enumerate(observations):
        u, _ = control.clamp(op.step(k * H, obs))
        out.append(u)
    c1, w1 = time.process_time(), time.perf_counter()
    n = len(observations)
    return (c1 - c0) / n, (w1 - w0) / n, out


class OperatorFmu:
    """The operator FMU through fmpy's FMU2Slave, stepped as a master steps it."""

    def __init__(self, path: Path, channels):
        import fmpy
        from fmpy.fmi2 import FMU2Slave

        md = fmpy.read_model_description(str(path))
        self.v = {x.name: x for x in md.modelVariables}
        self.reals = [x for x in md.modelVariables if x.causality == "input" and x.type == "Real"]
        self.bools = [x for x in md.modelVariables if x.causality == "input" and x.type == "Boolean"]
        self.cont = [c.name for c in channels if c.choices is None]
        self.disc = [c for c in channels if c.choices is not None]
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier)
        self.fmu.instantiate()

    def replay(self, observations) -> tuple[float, float, list]:
        f = self.fmu
        f.reset()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        rv, bv = [x.valueReference for x in self.reals], [x.valueReference for x in self.bools]
        cv, dv = [self.v[n].valueReference for n in self.cont], [self.v[c.name].valueReference for c in self.disc]
        rows = [([o[x.name] for x in self.reals], [o[x.name] > 0.5 for x in self.bools]) for o in observations]
        out = []
        c0, w0 = time.process_time(), time.perf_counter()
        for k, (reals, bools) in enumerate(rows):
            f.setReal(rv, reals)
            f.setBoolean(bv, bools)
            f.doStep(k * H, H)
            out.append((f.getReal(cv), f.getInteger(dv)))
        c1, w1 = time.process_time(), time.perf_counter()
        n = len(rows)
        commands = [dict(zip(self.cont, r)) | {c.name: c.choices[i] for c, i in zip(self.disc, d)} for r, d in out]
        return (c1 - c0) / n, (w1 - w0) / n, commands

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def med(xs):
    return statistics.median(xs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json", default=str(ROOT / "tests" / "benchmarks" / "results" / "interop.json"))
    args = ap.parse_args()
    load0 = os.getloadavg()
    tmp = Path(tempfile.mkdtemp(prefix="bench_interop_"))
    t_export = time.perf_counter()
    plant_fmu = export_plant("lumped", tmp / "loader.fmu")
    export_s = time.perf_counter() - t_export
    op_fmu = export_operator(RULES, tmp / "operator.fmu")

    rec = Recording(LumpedPlant())
    summary = run(RunSpec(ruleset=RULES, cycles=1, out=None), plant=rec)
    inputs, observations = rec.inputs, rec.observations[:-1]
    print(f"recorded {len(inputs)} steps of one cycle ({summary['cycle_time_s']} s); FMU export {export_s:.2f} s")

    native, fmu = LumpedPlant(), ContractFmuPlant(plant_fmu)
    rows: dict[str, list] = {"native": [], "fmu": []}
    for _ in range(args.repeat):
        a, b = replay_plant(native, inputs), replay_plant(fmu, inputs)
        if a[2] != b[2]:
            raise SystemExit("the FMU's replay does not end where the native one does")
        rows["native"].append(a[:2])
        rows["fmu"].append(b[:2])

    from ruledsl.api import load

    compiled = load(RULES, plant=LumpedPlant.spec)
    op, control = compiled.operator(), ControlStep(LumpedPlant.spec, 1.0 / H)
    opf = OperatorFmu(op_fmu, LumpedPlant.spec.inputs)
    reads = sorted(compiled.signals_read)
    signals = [{n: o[n] for n in reads} for o in observations]
    ops: dict[str, list] = {"operator": [], "operator_fmu": []}
    for _ in range(args.repeat):
        a, b = replay_operator(op, control, signals), opf.replay(signals)
        worst = max(abs(x[n] - y[n]) for x, y in zip(a[2], b[2]) for n in x if isinstance(x[n], float))
        if worst > 1e-9 or [x["gear"] for x in a[2]] != [y["gear"] for y in b[2]]:
            raise SystemExit(f"the operator FMU's commands differ from the operator's (worst {worst})")
        ops["operator"].append(a[:2])
        ops["operator_fmu"].append(b[:2])
    opf.close()

    rtf: dict[str, list] = {"native": [], "fmu": []}
    for _ in range(args.repeat):
        for key, plant in (("native", native), ("fmu", fmu)):
            s = run(RunSpec(ruleset=RULES, cycles=1, out=None), plant=plant)
            rtf[key].append(s["simulated_time_s"] / s["wall_time_loop_s"])
    fmu.close()

    def summary_of(pairs):
        return {"cpu_us_median": med([p[0] for p in pairs]) * 1e6, "wall_us_median": med([p[1] for p in pairs]) * 1e6,
                "cpu_us": [p[0] * 1e6 for p in pairs], "wall_us": [p[1] * 1e6 for p in pairs]}

    res = {k: summary_of(v) for k, v in {**rows, **ops}.items()}
    ratio_plant = res["fmu"]["cpu_us_median"] / res["native"]["cpu_us_median"]
    ratio_plant_wall = res["fmu"]["wall_us_median"] / res["native"]["wall_us_median"]
    ratio_op = res["operator_fmu"]["cpu_us_median"] / res["operator"]["cpu_us_median"]
    ratio_op_wall = res["operator_fmu"]["wall_us_median"] / res["operator"]["wall_us_median"]
    load1 = os.getloadavg()

    print()
    print(f"{'per communication step':<34} {'CPU us':>9} {'wall us':>9} {'x native (CPU / wall)':>22}")
    print(f"{'native lumped plant':<34} {res['native']['cpu_us_median']:9.1f} {res['native']['wall_us_median']:9.1f}"
          f" {'1.00':>22}")
    print(f"{'lumped plant FMU (FmuPlant)':<34} {res['fmu']['cpu_us_median']:9.1f} {res['fmu']['wall_us_median']:9.1f}"
          f" {f'{ratio_plant:.2f} / {ratio_plant_wall:.2f}':>22}")
    print(f"{'compiled operator (+ clamp)':<34} {res['operator']['cpu_us_median']:9.1f}"
          f" {res['operator']['wall_us_median']:9.1f} {'1.00':>22}")
    print(f"{'operator FMU (fmpy set/do/get)':<34} {res['operator_fmu']['cpu_us_median']:9.1f}"
          f" {res['operator_fmu']['wall_us_median']:9.1f} {f'{ratio_op:.2f} / {ratio_op_wall:.2f}':>22}")
    print()
    print(f"run() loop RTF, median of {args.repeat}: native {med(rtf['native']):.0f}, FMU {med(rtf['fmu']):.0f}")
    verdict = "met" if ratio_plant <= 2.0 else "NOT met"
    print(f"target FMU plant <= 2x native per step (CPU): {ratio_plant:.2f}x, {verdict}; "
          f"load average {load0[0]:.1f} before, {load1[0]:.1f} after")

    out = {
        "python": platform.python_version(), "machine": platform.machine(), "repeat": args.repeat,
        "steps": len(inputs), "step_s": H, "load_average_before": load0, "load_average_after": load1,
        "fmu_export_s": export_s, "results": res,
        "ratio_fmu_plant_cpu": ratio_plant, "ratio_fmu_plant_wall": ratio_plant_wall,
        "ratio_operator_fmu_cpu": ratio_op, "ratio_operator_fmu_wall": ratio_op_wall,
        "rtf_loop_native": rtf["native"], "rtf_loop_fmu": rtf["fmu"],
        "rtf_loop_native_median": med(rtf["native"]), "rtf_loop_fmu_median": med(rtf["fmu"]),
        "target_fmu_plant_ratio": 2.0, "target_met": ratio_plant <= 2.0,
    }
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
