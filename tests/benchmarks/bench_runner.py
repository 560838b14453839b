"""Runner overhead: what ``ruledsl.run.run`` costs per operator step beyond the plant and operator.

Three measurements, medians of ``--repeat`` runs:

1. *bare*: the toy plant (tests/toyplant.py) and the scripted operator stepped in a plain loop,
   nothing recorded: the floor;
2. *runner*: the same pair through ``run()`` without output files (clamping, checks, recording,
   cycle bookkeeping, building the DataFrame, KPIs, operability);
3. *runner + files*: the same with ``--out`` (parquet, config and summary JSON, toy figures).

The difference (2) - (1) per step is the runner's overhead; against a real plant (the lumped plant
takes ~10 ms wall per simulated second, see docs/benchmarks.md) it should stay a few percent.

    python tests/benchmarks/bench_runner.py [--seconds 300] [--repeat 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from ruledsl.run import RunSpec, run
from tests.toyplant import FakeRuleset, ToyPlant


def bare(seconds: float, rate: float) -> float:
    plant, rules = ToyPlant(), FakeRuleset()
    op = rules.operator({"push": 1.5, "band": 0.1})
    from tests.toyplant import ToyMachine, ToySite

    t0 = time.perf_counter()
    r = plant.reset(ToyMachine(), ToySite(), seed=0)
    op.reset()
    h = 1.0 / rate
    for k in range(round(seconds * rate)):
        u = op.step(k / rate, r.observation())
        u["throttle"] = min(1.0, u["throttle"])
        r = plant.step(u, h)
    return time.perf_counter() - t0


def through_runner(seconds: float, rate: float, out: Path | None) -> tuple[float, dict]:
    cycles = round(seconds / 1.5)
    spec = RunSpec(ruleset="toy.rules", plant="tests.toyplant:ToyPlant", cycles=cycles, rate=rate, out=out,
                   cycle_time_limit=10.0)
    t0 = time.perf_counter()
    s = run(spec, compiled=FakeRuleset())
    return time.perf_counter() - t0, s


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=300.0, help="simulated seconds per run")
    ap.add_argument("--rate", type=float, default=50.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None, help="write the results here")
    args = ap.parse_args()
    steps = round(args.seconds * args.rate)
    rows = []
    b = statistics.median(bare(args.seconds, args.rate) for _ in range(args.repeat))
    rows.append(("bare loop (toy plant + scripted operator)", b))
    r = statistics.median(through_runner(args.seconds, args.rate, None)[0] for _ in range(args.repeat))
    rows.append(("run(), no files", r))
    with tempfile.TemporaryDirectory() as d:
        f = statistics.median(through_runner(args.seconds, args.rate, Path(d) / f"r{i}")[0] for i in range(args.repeat))
    rows.append(("run(), parquet + json + toy figures", f))
    print(f"{steps} operator steps ({args.seconds:g} s at {args.rate:g} Hz), median of {args.repeat}")
    print(f"{'what':44s} {'wall s':>8s} {'us/step':>8s}")
    for name, wall in rows:
        print(f"{name:44s} {wall:8.3f} {wall / steps * 1e6:8.1f}")
    overhead = (r - b) / steps * 1e6
    print(f"runner overhead: {overhead:.1f} us per step ({overhead * args.rate / 1e4:.2f} % of real time)")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "steps": steps, "rate_hz": args.rate, "repeat": args.repeat,
            "wall_s": {name: wall for name, wall in rows},
            "overhead_us_per_step": overhead,
        }, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
