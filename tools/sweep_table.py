#!/usr/bin/env python3
"""Per-food table from `robocut-sim sweep --json` outputs: the best constant cell against the
paper's fixed policy, how much R varies along each set-point, and the fixed policy's CR against
the paper's fixed-policy CR column.

Usage: sweep_table.py SWEEP.json ... [--markdown]
"""
import argparse
import json
import sys

# The paper's fixed-policy CR column (results table, paper-spec.md), cm/s assumed.
PAPER_FP_CR = {"cucumber": 1.5, "tofu": 1.0, "butter": 1.1, "cheese": 0.9, "sausage": 0.9,
               "baguette": 0.7, "potato": 0.7, "lemon": 0.9, "carrot": 1.1, "sweet_potato": 0.4}
PAPER_FP_CE = {"cucumber": 2.3, "tofu": 3.2, "butter": 3.8, "cheese": 3.6, "sausage": 3.5,
               "baguette": 3.6, "potato": 2.5, "lemon": 3.6, "carrot": 2.2, "sweet_potato": 1.4}


def spread(values):
    """(max - min) / |max| of the values, 0 if fewer than two."""
    if len(values) < 2:
        return 0.0
    top = max(values)
    return (top - min(values)) / abs(top) if top != 0 else 0.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweeps", nargs="+")
    a = ap.parse_args()
    print("| food | knife | best cell (Fz~, Vs~) | R best | R FP | gain | disc. return best / FP "
          "| R spread along Fz~ / Vs~ | FP CR | paper FP CR | CR ratio | FP CE | paper FP CE |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for path in a.sweeps:
        try:
            with open(path) as f:
                d = json.load(f)
        except (OSError, ValueError) as e:
            print(f"sweep_table.py: {path}: {e}", file=sys.stderr)
            return 2
        fz, vs, cells = d["fz_n"], d["vs_cm_s"], d["cells"]
        ok = lambda c: c["cuts"] == c["runs"]  # noqa: E731
        # Spread of R among always-cutting cells: along Fz~ at the best Vs~, along Vs~ at the
        # best Fz~.
        b, fp = d.get("best"), d["fixed_policy"]
        if b:
            col = [c["R"] for c in cells if ok(c) and c["vs_cm_s"] == b["vs_cm_s"]]
            row = [c["R"] for c in cells if ok(c) and c["fz_n"] == b["fz_n"]]
            gain = (b["R"] - fp["R"]) / abs(fp["R"]) * 100 if fp["R"] else 0.0
            best = (f"({b['fz_n']:.1f}, {b['vs_cm_s']:.2f}) | {b['R']:.3f} | {fp['R']:.3f} | "
                    f"{gain:+.0f} % | {b['discounted_return']:.2f} / {fp['discounted_return']:.2f} | "
                    f"{spread(col) * 100:.0f} % / {spread(row) * 100:.0f} %")
        else:
            best = "none always cuts | - | {:.3f} | - | - | -".format(fp["R"])
        p = PAPER_FP_CR.get(d["food"])
        ratio = f"{fp['CR_cm_s'] / p:.2f}" if p else "-"
        pce = PAPER_FP_CE.get(d["food"], "-")
        print(f"| {d['food']} | {d['knife']} | {best} | {fp['CR_cm_s']:.2f} | {p or '-'} | {ratio} "
              f"| {fp['CE']:.2f} | {pce} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
