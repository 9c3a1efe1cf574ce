#!/usr/bin/env python3
"""Summarise PPO runs (`robocut-learn train|run --json`) against a set-point sweep.

Usage: ppo_study.py --runs DIR --sweeps DIR [FOOD ...]
DIR/runs holds FOOD.SEED.json from robocut-learn; DIR/sweeps holds FOOD.json from
`robocut-sim sweep --json`. Prints a markdown table per food: converged slice per seed (the
criterion robocut-learn prints), R over the last 3 slices (mean over seeds), the fixed policy's R
and the best constant cell's R from the sweep, and how many seeds beat each.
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
    ap.add_argument("foods", nargs="*", default=FOODS)
    a = ap.parse_args()
    print("| food | converged at slice (per seed) | R last 3 (mean over seeds) | R FP | R best cell |"
          " seeds above FP | within 5 % of best or above |")
    print("|---|---|---|---|---|---|---|")
    above_fp_foods = 0
    for food in a.foods:
        runs = sorted(glob.glob(os.path.join(a.runs, f"{food}.*.json")))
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
