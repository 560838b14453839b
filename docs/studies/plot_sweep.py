"""Plot a sweep's fuel per tonne against cycle time (the figures of docs/studies.md).

    python docs/studies/plot_sweep.py studies/k-scale/results.parquet converter_sweep.png
    python docs/studies/plot_sweep.py studies/spread/results.parquet operator_spread.png --by machine

One colour per value of the ``--by`` column.  When the table has a converter K scale axis, each
colour's points are joined in the order of that axis (strong to weak converter) and labelled with
it, so a line shows what weakening the converter does at one operator setting; otherwise the
points stand alone (a Monte Carlo cloud).
"""

import argparse

K_AXIS = "set.converter.K_scale"


def main() -> None:
    """Read the results table, draw the figure and write it to the PNG path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="a sweep's results.parquet")
    ap.add_argument("png", help="the figure to write")
    ap.add_argument("--by", default="param.fill_throttle", help="colour the points by this column")
    args = ap.parse_args()

    df = pd.read_parquet(args.results)
    ok = df[df["status"] == "ok"]
    print(f"{len(df)} runs, {len(ok)} ok")

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for value, group in ok.groupby(args.by):
        if K_AXIS in group:
            group = group.sort_values(K_AXIS)
            ax.plot(group["cycle_time_s"], group["fuel_per_tonne_g"], "o-", label=f"{args.by} = {value}")
            for _, run in group.iterrows():
                ax.annotate(f"K x{run[K_AXIS]:.2f}", (run["cycle_time_s"], run["fuel_per_tonne_g"]),
                            textcoords="offset points", xytext=(4, 4), fontsize=7)
        else:
            ax.plot(group["cycle_time_s"], group["fuel_per_tonne_g"], "o", label=f"{args.by} = {value}")
    ax.set_xlabel("cycle time [s]")
    ax.set_ylabel("fuel per tonne loaded [g/t]")
    ax.set_title("Fuel per tonne against cycle time")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.png, dpi=110)


if __name__ == "__main__":
    main()
