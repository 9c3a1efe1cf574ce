#!/usr/bin/env bash
# robocut-jitter against cyclictest, interleaved on the same machine in the same minutes, with and
# without the /dev/cpu_dma_latency hold (issue 16, item 9): the same rate, SCHED_FIFO priority and
# CPU for both. Each round runs the four (tool x hold) measurements back to back, so a noisy
# minute hurts both tools alike; the table gives per-configuration medians over the rounds of
# p50 and p99 and the largest max, and the ratios robocut-jitter / cyclictest.
#
# Usage: tools/bench-jitter.sh [--rounds N] [--seconds S] [--rate HZ] [--priority P] [--cpu C]
# Needs root (SCHED_FIFO, /dev/cpu_dma_latency) and cyclictest (Debian package rt-tests; the
# script says so when it is missing). Writes out/bench-jitter.json.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
rounds=3 secs=20 rate=500 prio=80 cpu=0
while [ $# -gt 0 ]; do
  case "$1" in
    --rounds) rounds="$2"; shift 2 ;;
    --seconds) secs="$2"; shift 2 ;;
    --rate) rate="$2"; shift 2 ;;
    --priority) prio="$2"; shift 2 ;;
    --cpu) cpu="$2"; shift 2 ;;
    -h|--help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench-jitter.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
  esac
done
if ! command -v cyclictest >/dev/null; then
  echo "bench-jitter.sh: cyclictest not found: apt-get install rt-tests (tools/setup-deps.sh does)" >&2
  exit 2
fi
build="${BUILD_DIR:-build}"
cmake --build "$build" --target robocut-jitter >/dev/null
jit="$build/bin/robocut-jitter"
interval_us=$(( 1000000 / rate ))
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p out
echo "robocut-jitter vs cyclictest: $rounds rounds x 4 runs of ${secs} s, ${rate} Hz, SCHED_FIFO $prio, CPU $cpu" >&2
for r in $(seq "$rounds"); do
  for hold in on off; do
    dl=0; laptop=()
    [ "$hold" = off ] && { dl=-1; laptop=(--laptop); }
    echo "round $r/$rounds, hold $hold: robocut-jitter" >&2
    "$jit" --rate "$rate" --priority "$prio" --cpu "$cpu" --seconds "$secs" --dma-latency "$dl" \
      --json > "$work/rj-$r-$hold.json"
    echo "round $r/$rounds, hold $hold: cyclictest" >&2
    # -h: a 1 us histogram up to 20 ms (its percentiles), -q: only the summary at the end.
    cyclictest -m -q -p "$prio" -i "$interval_us" -a "$cpu" -t 1 -D "${secs}s" -h 20000 \
      "${laptop[@]}" > "$work/ct-$r-$hold.txt"
  done
done
/usr/bin/python3 - "$work" "$rounds" "$rate" "$prio" "$cpu" "$secs" <<'PY'
import json, statistics, sys, glob, os, re
work, rounds = sys.argv[1], int(sys.argv[2])

def cyclic(path):
    hist, overflow, mx = {}, 0, None
    for line in open(path):
        m = re.match(r"^(\d{6})\s+(\d+)", line)
        if m:
            hist[int(m.group(1))] = hist.get(int(m.group(1)), 0) + int(m.group(2))
        elif line.startswith("# Histogram Overflows:"):
            overflow = int(line.split(":")[1].split()[0])
        elif line.startswith("# Max Latencies:"):
            mx = float(line.split(":")[1].split()[0])
    n = sum(hist.values()) + overflow
    def pct(q):
        want, acc = q * n, 0
        for us in sorted(hist):
            acc += hist[us]
            if acc >= want:
                return float(us + 1)  # the bucket's upper edge, as robocut-jitter reports
        return float("inf")
    return {"count": n, "p50_us": pct(0.5), "p99_us": pct(0.99), "max_us": mx}

rows = {}
for hold in ("on", "off"):
    for tool in ("robocut-jitter", "cyclictest"):
        runs = []
        for r in range(1, rounds + 1):
            if tool == "robocut-jitter":
                j = json.load(open(f"{work}/rj-{r}-{hold}.json"))
                runs.append({"count": j["ticks"], "p50_us": j["p50_us"], "p99_us": j["p99_us"],
                             "max_us": j["max_us"], "held": j["cpu_dma_latency_us"] is not None})
            else:
                runs.append(cyclic(f"{work}/ct-{r}-{hold}.txt"))
        rows[(tool, hold)] = runs

print(f"| tool | cpu_dma_latency | runs | wake-ups per run | p50 [us] (median) | p99 [us] (median) | max [us] (largest) | p50 per run | p99 per run |")
print("|---|---|---|---|---|---|---|---|---|")
summary = {}
for (tool, hold), runs in rows.items():
    p50 = statistics.median(x["p50_us"] for x in runs)
    p99 = statistics.median(x["p99_us"] for x in runs)
    mx = max(x["max_us"] for x in runs)
    summary[(tool, hold)] = (p50, p99, mx)
    per50 = " / ".join(f"{x['p50_us']:.0f}" for x in runs)
    per99 = " / ".join(f"{x['p99_us']:.0f}" for x in runs)
    print(f"| {tool} | {'held at 0' if hold == 'on' else 'not held'} | {len(runs)} | "
          f"{runs[0]['count']} | {p50:.0f} | {p99:.0f} | {mx:.0f} | {per50} | {per99} |")
print()
print("| cpu_dma_latency | p50 ratio robocut-jitter / cyclictest | p99 ratio | max ratio |")
print("|---|---|---|---|")
for hold in ("on", "off"):
    a, b = summary[("robocut-jitter", hold)], summary[("cyclictest", hold)]
    ratio = [f"{x / y:.2f}" if y else "n/a" for x, y in zip(a, b)]
    print(f"| {'held at 0' if hold == 'on' else 'not held'} | {ratio[0]} | {ratio[1]} | {ratio[2]} |")
for tool in ("robocut-jitter", "cyclictest"):
    on, off = summary[(tool, "on")], summary[(tool, "off")]
    print(f"\n{tool}: not held / held: p50 {off[0] / on[0]:.2f}, p99 {off[1] / on[1]:.2f}, "
          f"max {off[2] / on[2]:.2f}" if all(on) else "")
json.dump({f"{t}/{h}": r for (t, h), r in rows.items()}, open("out/bench-jitter.json", "w"), indent=1)
print(f"\nwritten to out/bench-jitter.json ({rounds} rounds, {sys.argv[6]} s per run, "
      f"{sys.argv[3]} Hz, SCHED_FIFO {sys.argv[4]}, CPU {sys.argv[5]}; kernel {os.uname().release})")
PY
