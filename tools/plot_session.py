#!/usr/bin/python3
"""Plot a robocut session log: Fz, Fx, z and x against time, with the phases shaded.

Usage: tools/plot_session.py LOG [-o PNG] [--title TEXT]
Runs with Debian's python3-matplotlib (/usr/bin/python3); installed by tools/setup-deps.sh.
Exit codes: 0 ok, 1 unreadable or malformed log, 2 usage.
"""
import argparse
import csv
import sys

PHASE_COLOURS = {
    "approach": "#dbe9f6", "trial_cut": "#fde8c8", "cutting": "#e3f4e1", "retract": "#eeeeee",
    "advance": "#f3e6f7", "knife_switch": "#fff7c2", "done": "#f0f0f0", "fault": "#f8c9c9",
    "home": "#e8e8f8", "idle": "#ffffff",
}
MAGIC = "# robocut-session v2"


def read_log(path):
    meta, rows = {}, []
    with open(path, newline="") as f:
        first = f.readline().rstrip("\n")
        if not first.startswith("# robocut-session v"):
            raise ValueError(f"{path}:1: not a robocut session log (expected '{MAGIC}')")
        line_no = 1
        header = None
        for line in f:
            line_no += 1
            if line.startswith("# "):
                k, _, v = line[2:].rstrip("\n").partition(": ")
                meta[k] = v
                continue
            header = line.rstrip("\n").split(",")
            break
        if header is None:
            raise ValueError(f"{path}: no column line")
        need = ["t_s", "fx_n", "fz_n", "x_m", "z_m", "phase", "target_fz_n"]
        missing = [c for c in need if c not in header]
        if missing:
            raise ValueError(f"{path}:{line_no}: missing columns {missing}")
        reader = csv.reader(f)
        for rec in reader:
            line_no += 1
            if len(rec) != len(header):
                # A final partial line left by a crash is tolerated; anything else is an error.
                if f.read(1) == "":
                    break
                raise ValueError(f"{path}:{line_no}: {len(rec)} fields, expected {len(header)}")
            rows.append(dict(zip(header, rec)))
    return meta, rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("-o", "--output", help="PNG to write (default: LOG with .png)")
    ap.add_argument("--title", help="plot title (default from the log metadata)")
    args = ap.parse_args()
    try:
        meta, rows = read_log(args.log)
    except (OSError, ValueError) as e:
        print(f"plot_session: {e}", file=sys.stderr)
        return 1
    if not rows:
        print(f"plot_session: {args.log}: no data rows", file=sys.stderr)
        return 1
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = [float(r["t_s"]) for r in rows]
    cols = {k: [float(r[k]) for r in rows] for k in ("fx_n", "fz_n", "x_m", "z_m", "target_fz_n")}
    phases = [r["phase"] for r in rows]
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(9, 8))
    series = [("fz_n", "Fz [N]"), ("fx_n", "Fx [N]"), ("z_m", "z [mm]"), ("x_m", "x [mm]")]
    for ax, (key, label) in zip(axes, series):
        scale = 1000.0 if key.endswith("_m") else 1.0
        ax.plot(t, [v * scale for v in cols[key]], lw=0.9, color="#1f4e79")
        if key == "fz_n":
            ax.plot(t, cols["target_fz_n"], lw=0.8, ls="--", color="#c0504d", label="target Fz~")
            ax.legend(loc="lower right", fontsize=8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        start = 0
        for i in range(1, len(phases) + 1):
            if i == len(phases) or phases[i] != phases[start]:
                ax.axvspan(t[start], t[i - 1], color=PHASE_COLOURS.get(phases[start], "#ffffff"),
                           zorder=0, lw=0)
                start = i
    seen = []
    for p in phases:
        if p not in seen:
            seen.append(p)
    handles = [matplotlib.patches.Patch(color=PHASE_COLOURS.get(p, "#fff"), label=p) for p in seen]
    axes[0].legend(handles=handles + axes[0].get_legend_handles_labels()[0][:1],
                   loc="upper right", fontsize=8, ncol=len(seen) + 1)
    axes[-1].set_xlabel("time [s]")
    title = args.title or f"{meta.get('food', '?')}, {meta.get('knife', '?')} knife, " \
                          f"{meta.get('policy', '')}"
    fig.suptitle(title)
    fig.tight_layout()
    out = args.output or (args.log.rsplit(".", 1)[0] + ".png")
    fig.savefig(out, dpi=90)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
