#!/usr/bin/env python3
"""Measured against fitted forces of `robocut-sim fit --plot PNG` (docs/simulator.md).

usage: plot_fit.py DATA.json -o PNG
"""
import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("data")
    ap.add_argument("-o", "--out", required=True)
    a = ap.parse_args()
    try:
        with open(a.data) as f:
            d = json.load(f)
    except (OSError, ValueError) as e:
        print("plot_fit.py: %s" % e, file=sys.stderr)
        return 1
    n = len(d)
    fig, axes = plt.subplots(n, 2, figsize=(11, 2.4 * n), squeeze=False)
    for i, s in enumerate(d):
        t0 = s["t"][0]
        t = [x - t0 for x in s["t"]]
        for j, (k, name) in enumerate((("fz", "Fz [N]"), ("fx", "Fx [N]"))):
            ax = axes[i][j]
            ax.plot(t, s[k], color="k", lw=0.8, label="measured")
            ax.plot(t, s[k + "_prior"], color="C1", lw=0.8, ls="--", label="library prior")
            ax.plot(t, s[k + "_fit"], color="C0", lw=1.0, label="fitted")
            ax.set_ylabel(name, fontsize=8)
            ax.tick_params(labelsize=7)
            title = os.path.basename(s["slice"]) + (" (held out)" if s["holdout"] else "")
            ax.set_title(title, fontsize=8)
            if i == n - 1:
                ax.set_xlabel("time from the first row near the food [s]", fontsize=8)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.out, dpi=100)
    return 0


if __name__ == "__main__":
    sys.exit(main())
