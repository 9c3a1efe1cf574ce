#!/usr/bin/env python3
"""Summarise PPO runs (`robocut-learn train|run --json`) against a set-point sweep.

Usage: ppo_study.py --runs DIR --sweeps DIR [--within 3,4,5,10,15] [FOOD ...]
DIR/runs holds FOOD.SEED.json from robocut-learn; DIR/sweeps holds FOOD.json from
`robocut-sim sweep --json`. Prints a markdown table per food: converged slice per seed (the
criterion robocut-learn prints), R over the last 3 slices (mean over seeds), the fixed policy's R
and the best constant cell's R from the sweep, and how many seeds beat each; then, for each k of
--within, how many runs converged at slice k or earlier. The criterion judges three slices, so a
run converged at slice k is stable from slice k - 2 (converged at 3: stable from the first).
"""
import argparse
import glob
import json
import os
import statistics
import sys

FOODS = ["cucumber", "tofu", "butter", "cheese", "sausage", "baguette", "potato", "lemon",
         "carrot", "sweet_potato"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", required=True)
    ap.add_argument("--sweeps", required=True)
    ap.add_argument("--within", default="3,4,5,10,15",
                    help="slice counts for the summary lines (comma-separated)")
    ap.add_argument("foods", nargs="*", default=FOODS)
    a = ap.parse_args()
    try:
        within = [int(k) for k in a.within.split(",")]
    except ValueError:
        print(f"--within {a.within!r}: expected comma-separated slice counts", file=sys.stderr)
        return 64
    converged_at = []  # every run's convergence slice (None: not within the run)
    print("| food | converged at slice (per seed) | R last 3 (mean over seeds) | R FP | R best cell |"
          " seeds above FP | within 5 % of best or above |")
    print("|---|---|---|---|---|---|---|")
    above_fp_foods = 0
    for food in a.foods:
        # By seed, numerically (FOOD.10.json after FOOD.9.json).
        runs = sorted(glob.glob(os.path.join(a.runs, f"{food}.*.json")),
                      key=lambda p: int(p.rsplit(".", 2)[-2]) if p.rsplit(".", 2)[-2].isdigit()
                      else 0)
        if not runs:
            continue
        sw_path = os.path.join(a.sweeps, f"{food}.json")
        fp = best = None
        if os.path.exists(sw_path):
            sw = json.load(open(sw_path))
            fp = sw.get("fixed_policy", {}).get("R")
            b = sw.get("best")
            best = b.get("R") if b else None
        conv, r3 = [], []
        for p in runs:
            try:
                j = json.load(open(p))
            except json.JSONDecodeError as e:
                print(f"{p}: not JSON ({e})", file=sys.stderr)
                return 1
            c = j.get("converged_at_slice")
            conv.append("-" if c is None else str(c))
            converged_at.append(c)
            r3.append(j["last3"]["r"])
        mean = statistics.mean(r3)
        n_fp = sum(1 for r in r3 if fp is not None and r > fp)
        n_best = sum(1 for r in r3 if best is not None and r >= best - 0.05 * abs(best))
        if fp is not None and mean > fp:
            above_fp_foods += 1
        fmt = lambda v: "-" if v is None else f"{v:.3f}"
        print(f"| {food} | {' '.join(conv)} | {mean:.3f} | {fmt(fp)} | {fmt(best)} |"
              f" {n_fp}/{len(r3)} | {n_best}/{len(r3)} |")
    print(f"\nfoods where the mean over seeds is above the fixed policy: {above_fp_foods}")
    n = len(converged_at)
    for k in within:
        conv_k = sum(1 for c in converged_at if c is not None and c <= k)
        print(f"converged at slice {k} or earlier (stable from slice {max(1, k - 2)}): "
              f"{conv_k} of {n} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
