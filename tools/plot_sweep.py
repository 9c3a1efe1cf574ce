#!/usr/bin/env python3
"""Heat map of R over (Fz~, Vs~) from `robocut-sim sweep --json` output.

Usage: plot_sweep.py SWEEP.json [SWEEP2.json ...] -o FILE.png
One panel per file; the paper's fixed policy is marked with a white circle, the best cell that
always cuts with a star; cells that did not always cut are hatched.
"""
import argparse
import json
import sys


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweeps", nargs="+", help="robocut-sim sweep --json outputs")
    ap.add_argument("-o", "--output", required=True, help="PNG to write")
    a = ap.parse_args()
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("plot_sweep.py: needs matplotlib (apt-get install python3-matplotlib)", file=sys.stderr)
        return 2
    data = []
    for path in a.sweeps:
        try:
            with open(path) as f:
                data.append(json.load(f))
        except (OSError, ValueError) as e:
            print(f"plot_sweep.py: {path}: {e}", file=sys.stderr)
            return 2
    fig, axes = plt.subplots(1, len(data), figsize=(4.2 * len(data), 3.8), squeeze=False)
    for ax, d in zip(axes[0], data):
        fz, vs = d["fz_n"], d["vs_cm_s"]
        grid = [[d["cells"][i * len(vs) + k]["R"] for k in range(len(vs))] for i in range(len(fz))]
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis",
                       extent=[vs[0] - 0.125, vs[-1] + 0.125, fz[0] - 1.25, fz[-1] + 1.25])
        for i in range(len(fz)):
            for k in range(len(vs)):
                c = d["cells"][i * len(vs) + k]
                if c["cuts"] < c["runs"]:
                    ax.add_patch(plt.Rectangle((vs[k] - 0.125, fz[i] - 1.25), 0.25, 2.5,
                                               fill=False, hatch="xx", color="white", lw=0))
        fp = d["fixed_policy"]
        ax.plot(fp["vs_cm_s"], fp["fz_n"], "o", mfc="none", mec="white", ms=12, mew=2,
                label=f"fixed policy R={fp['R']:.2f}")
        if d.get("best"):
            b = d["best"]
            ax.plot(b["vs_cm_s"], b["fz_n"], "*", color="red", ms=14,
                    label=f"best R={b['R']:.2f}")
        ax.set_title(f"{d['food']} ({d['knife']} knife)")
        ax.set_xlabel("Vs~ [cm/s]")
        ax.set_ylabel("Fz~ [N]")
        ax.legend(loc="upper right", fontsize=7)
        fig.colorbar(im, ax=ax, label="R (mean step reward)")
    fig.tight_layout()
    fig.savefig(a.output, dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
