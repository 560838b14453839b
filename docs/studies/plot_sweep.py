"""Plot a sweep's fuel per tonne against cycle time (the figures of docs/studies.md).

    python docs/studies/plot_sweep.py studies/converter/results.parquet converter_sweep.png
    python docs/studies/plot_sweep.py studies/spread/results.parquet operator_spread.png --by machine
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

ap = argparse.ArgumentParser()
ap.add_argument("results")
ap.add_argument("png")
ap.add_argument("--by", default="param.fill_throttle", help="colour the points by this column")
args = ap.parse_args()

df = pd.read_parquet(args.results)
ok = df[df["status"] == "ok"]
print(f"{len(df)} runs, {len(ok)} ok")

fig, ax = plt.subplots(figsize=(6.5, 4.5))
for value, group in ok.groupby(args.by):
    group = group.sort_values("cycle_time_s")
    style = "o-" if "set.converter.K_scale" in group else "o"
    ax.plot(group["cycle_time_s"], group["fuel_per_tonne_g"], style, label=f"{args.by} = {value}")
    if "set.converter.K_scale" in group:
        for _, run in group.iterrows():
            ax.annotate(f"K x{run['set.converter.K_scale']:.2f}", (run["cycle_time_s"], run["fuel_per_tonne_g"]),
                        textcoords="offset points", xytext=(4, 4), fontsize=7)
ax.set_xlabel("cycle time [s]")
ax.set_ylabel("fuel per tonne loaded [g/t]")
ax.set_title("Fuel per tonne against cycle time")
ax.grid(alpha=0.3)
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(args.png, dpi=110)
