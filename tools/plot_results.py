#!/usr/bin/env python3
"""Figures of `robocut-eval paper` (docs/results.md) from its output directory.

usage: plot_results.py DIR      writes DIR/img/{learning_curves,setpoints_within_slice,
                                converged_setpoints,metrics_bars,tuner_comparison}.png
Needs python3-matplotlib (apt-get install python3-matplotlib).
"""
import csv
import json
import math
import os
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def grid(n):
    cols = min(5, n)
    rows = (n + cols - 1) // cols
    return rows, cols


def learning_curves(res, curves, out):
    foods = [f["food"] for f in res["foods"]]
    rows, cols = grid(len(foods))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    by = defaultdict(lambda: defaultdict(list))
    for r in curves:
        by[(r["food"], r["method"])][int(r["run"])].append(float(r["return"]))
    for i, food in enumerate(foods):
        ax = axes[i // cols][i % cols]
        for method, colour in (("ppo_scratch", "C0"), ("ppo_pretrained", "C1")):
            runs = list(by[(food, method)].values())
            if not runs:
                continue
            n = max(len(x) for x in runs)
            mean, lo, hi, xs = [], [], [], []
            for k in range(n):
                v = [x[k] for x in runs if k < len(x)]
                m = sum(v) / len(v)
                sd = math.sqrt(sum((y - m) ** 2 for y in v) / max(1, len(v) - 1)) if len(v) > 1 else 0
                xs.append(k + 1)
                mean.append(m)
                lo.append(m - sd)
                hi.append(m + sd)
            label = "from scratch" if method == "ppo_scratch" else "pre-trained"
            ax.plot(xs, mean, color=colour, lw=1, label=label)
            ax.fill_between(xs, lo, hi, color=colour, alpha=0.2, lw=0)
        ax.set_title(food, fontsize=9)
        ax.tick_params(labelsize=7)
        if i % cols == 0:
            ax.set_ylabel("episode return", fontsize=8)
        if i // cols == rows - 1:
            ax.set_xlabel("episode", fontsize=8)
    for j in range(len(foods), rows * cols):
        axes[j // cols][j % cols].axis("off")
    axes[0][0].legend(fontsize=7)
    fig.suptitle("PPO learning curves: mean +- std over %d runs" % res["runs"], fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "learning_curves.png"), dpi=110)
    plt.close(fig)


def setpoints_within_slice(res, trace, out):
    foods = [f["food"] for f in res["foods"]]
    rows, cols = grid(len(foods))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    by = defaultdict(lambda: defaultdict(list))
    for r in trace:
        if r["method"] != "ppo_scratch":
            continue
        by[r["food"]][int(r["slice"])].append((int(r["step"]), float(r["fz_n"]), float(r["vs_cm_s"])))
    for i, food in enumerate(foods):
        ax = axes[i // cols][i % cols]
        slices = sorted(by[food])
        if not slices:
            continue
        picks = sorted({slices[0], slices[len(slices) // 2], slices[-1]})
        ax2 = ax.twinx()
        for k, s in enumerate(picks):
            pts = by[food][s]
            ax.plot([p[0] for p in pts], [p[1] for p in pts], color="C%d" % k, lw=1,
                    label="slice %d" % (s + 1))
            ax2.plot([p[0] for p in pts], [p[2] for p in pts], color="C%d" % k, lw=1, ls="--")
        ax.set_ylim(-31, 1)
        ax2.set_ylim(-0.05, 2.1)
        ax.set_title(food, fontsize=9)
        ax.tick_params(labelsize=7)
        ax2.tick_params(labelsize=7)
        if i % cols == 0:
            ax.set_ylabel("Fz~ [N] (solid)", fontsize=8)
        if i % cols == cols - 1 or i == len(foods) - 1:
            ax2.set_ylabel("Vs~ [cm/s] (dashed)", fontsize=8)
        if i // cols == rows - 1:
            ax.set_xlabel("policy step in the slice", fontsize=8)
        ax.legend(fontsize=6, loc="lower right")
    for j in range(len(foods), rows * cols):
        axes[j // cols][j % cols].axis("off")
    fig.suptitle("Set-points within a slice, PPO from scratch, run 1 (first, middle, last slice)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "setpoints_within_slice.png"), dpi=110)
    plt.close(fig)


def converged_setpoints(res, out):
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for i, f in enumerate(res["foods"]):
        c = "C%d" % (i % 10)
        pts = [(r["fz_n"], r["vs_cm_s"]) for r in f["ppo_scratch"]["runs"] if r["fz_n"] is not None]
        ax.scatter([p[0] for p in pts], [p[1] for p in pts], color=c, s=18, marker="o",
                   label=f["food"])
        tp = [(r["fz_n"], r["vs_cm_s"]) for r in f["tuner"]["runs"]]
        ax.scatter([p[0] for p in tp], [p[1] for p in tp], color=c, s=30, marker="x")
        b = f.get("best_constant")
        if b:
            ax.scatter([b["fz_n"]], [b["vs_cm_s"]], color=c, s=90, marker="*", edgecolor="k",
                       lw=0.5)
    ax.axvline(-30, color="grey", lw=0.8, ls=":")
    ax.text(-29.6, 2.05, "force bound", fontsize=7, color="grey")
    ax.set_xlabel("Fz~ [N]")
    ax.set_ylabel("Vs~ [cm/s]")
    ax.set_xlim(-31, 0)
    ax.set_ylim(-0.1, 2.2)
    ax.set_title("Converged set-points: PPO from scratch (o, per run), tuner (x), best constant (*)\n"
                 "paper: at the force bound with Vs~ = 0 (tofu, butter) or 2 cm/s (cheese); "
                 "cucumber moderate", fontsize=8)
    ax.legend(fontsize=7, ncol=2, loc="center right")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "converged_setpoints.png"), dpi=110)
    plt.close(fig)


def metrics_bars(res, out):
    foods = [f["food"] for f in res["foods"]]
    methods = [("ppo_scratch", "PPO scratch"), ("ppo_pretrained", "PPO pre-trained"),
               ("fp", "fixed policy"), ("tuner", "tuner"), ("human", "human")]
    fig, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    w = 0.16
    humans = [f["human"] for f in res["foods"] if f.get("human")]
    # robocut-human evaluate --example marks the rendered example: never call it a measurement.
    human_example = any(h.get("example") for h in humans)
    human_state = ("rendered example, no people" if human_example else
                   "measured" if humans else "not measured")
    for ai, (key, title) in enumerate((("r", "R"), ("ce", "CE [(cm/s)/J]"), ("cr", "CR [cm/s]"))):
        ax = axes[ai]
        for mi, (m, label) in enumerate(methods):
            if m == "human" and human_example:
                label = "human (rendered example)"
            xs, ys, es = [], [], []
            for i, f in enumerate(res["foods"]):
                d = f.get(m)
                if not d or d.get(key) is None:
                    continue
                xs.append(i + (mi - 2) * w)
                ys.append(d[key])
                es.append(d.get(key + "_std") or 0)
            if xs:
                ax.bar(xs, ys, w, yerr=es, label=label, capsize=1.5, error_kw={"lw": 0.6})
        ax.set_ylabel(title)
        ax.axhline(0, color="k", lw=0.5)
        if ai == 0:
            ax.set_title("Metrics over the last 3 slices (human: %s)" % human_state, fontsize=9)
            ax.legend(fontsize=7, ncol=5)
    axes[-1].set_xticks(range(len(foods)))
    axes[-1].set_xticklabels(foods, rotation=20, fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "metrics_bars.png"), dpi=110)
    plt.close(fig)


def tuner_comparison(res, out):
    foods = [f["food"] for f in res["foods"]]
    methods = [("ppo_scratch", "PPO scratch"), ("ppo_pretrained", "PPO pre-trained"),
               ("tuner", "tuner (GP-EI), FP start"), ("tuner_centre", "tuner, centre start")]
    methods = [m for m in methods if m[0] in res["foods"][0]]
    fig, axes = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    w = 0.2
    never = 0
    for mi, (m, label) in enumerate(methods):
        for i, f in enumerate(res["foods"]):
            v = [r["slices_to_5pct"] for r in f[m]["runs"]]
            limit = max(1, max(r["slices_run"] if "slices_run" in r else 15 for r in f[m]["runs"]))
            ys = [x if (x is not None and x > 0) else limit + 1 for x in v]
            never = max(never, limit + 1)
            xs = [i + (mi - 1.5) * w] * len(ys)
            axes[0].scatter(xs, ys, s=14, color="C%d" % mi, label=label if i == 0 else None,
                            alpha=0.8)
            rs = [r["r"] for r in f[m]["runs"]]
            mean = sum(rs) / len(rs)
            sd = math.sqrt(sum((x - mean) ** 2 for x in rs) / max(1, len(rs) - 1)) if len(rs) > 1 else 0
            axes[1].bar(i + (mi - 1.5) * w, mean, w, yerr=sd, color="C%d" % mi, capsize=2,
                        label=label if i == 0 else None)
        for i, f in enumerate(res["foods"]):
            b = f.get("best_constant")
            if b:
                axes[1].plot([i - 2 * w, i + 2 * w], [b["r"]] * 2, color="k", lw=0.8)
    axes[0].set_ylabel("slices to within 5 %\nof the best constant R")
    axes[0].set_title("Per seed (%d each); points at the top never got there" % res["runs"],
                      fontsize=9)
    axes[0].legend(fontsize=7)
    axes[1].set_ylabel("final R (last 3 slices)\nmean +- std over seeds")
    axes[1].axhline(0, color="k", lw=0.5)
    axes[1].legend(fontsize=7, loc="lower left")
    axes[1].set_xticks(range(len(foods)))
    axes[1].set_xticklabels(foods, rotation=20, fontsize=8)
    axes[1].set_title("black line: the best constant setting of the sweep", fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "tuner_comparison.png"), dpi=110)
    plt.close(fig)


def main():
    if len(sys.argv) != 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        return 2 if len(sys.argv) != 2 else 0
    d = sys.argv[1]
    try:
        with open(os.path.join(d, "results.json")) as f:
            res = json.load(f)
        curves = read_csv(os.path.join(d, "curves.csv"))
        trace = read_csv(os.path.join(d, "setpoints.csv"))
    except (OSError, ValueError) as e:
        print("plot_results.py: %s (run robocut-eval paper --out %s first)" % (e, d),
              file=sys.stderr)
        return 1
    out = os.path.join(d, "img")
    os.makedirs(out, exist_ok=True)
    learning_curves(res, curves, out)
    setpoints_within_slice(res, trace, out)
    converged_setpoints(res, out)
    metrics_bars(res, out)
    tuner_comparison(res, out)
    print("plot_results.py: figures in %s" % out, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
