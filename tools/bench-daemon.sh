#!/usr/bin/env bash
# Benchmark of the live daemon (robocutd --sim): control-loop wake-up latency at 100 Hz and 500 Hz,
# with the learner thread idle, busy (a CPU-bound stand-in: --learner-busy) and running PPO (the
# two slices cut with --policy ppo: the agent on the control thread, the updates on the learner
# thread after every episode), and the latency
# from the arrival of the newest F/T datagram a tick uses to that tick's RTDE input package.
# Each run homes and cuts two cucumber slices while it is measured. The idle runs are made twice:
# with the control tick phase-locked to the sensor stream (threads.sensor_phase_us, the default)
# and with a free-running timer (-1). Also the data ages every tick saw against the safety
# limits. Prints a markdown table and writes out/bench-daemon.json; then runs
# tools/bench-jitter.sh (robocut-jitter vs cyclictest; BENCH_JITTER=0 skips it).
# Usage: tools/bench-daemon.sh [seconds-per-run, default 20]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
secs="${1:-20}"
build="${BUILD_DIR:-build}"
cmake --build "$build" --target robocutd robocutctl >/dev/null
bin="$build/bin"
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
mkdir -p out
results="out/bench-daemon.json"
echo "[" > "$results"
first=1
printf '| rate | learner | tick timing | ticks | overruns | wake p50 [us] | wake p99 [us] | wake max [us] | tick p50 [us] | tick p99 [us] | F/T->RTDE p50 [us] | p99 [us] | max [us] | sensor age p99 / max [ms] | robot age p99 / max [ms] | PPO updates | end state | SCHED_FIFO |\n'
printf '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n'
# BENCH_RUNS: a subset, e.g. "2:idle:free 2:idle:locked" (period ms : learner : tick timing).
for run in ${BENCH_RUNS:-10:idle:locked 10:idle:free 10:busy:locked 10:ppo:locked 2:idle:locked 2:idle:free 2:busy:locked 2:ppo:locked}; do
    IFS=: read -r period busy timing <<< "$run"
    sed "s/^period_ms = 10.0 /period_ms = $period.0 /" firmware_cfg/robocut.toml > "$work/robocut.toml"
    [ "$timing" = free ] && sed -i "s/^sensor_phase_us = 100 /sensor_phase_us = -1 /" "$work/robocut.toml"
    # Models the PPO runs save go to the scratch directory, never to the system's state directory.
    sed -i "s|^model_dir = .*|model_dir = \"$work/models\"|" "$work/robocut.toml"
    sed -i "s|^control_script = \"robocut_control.script\"|control_script = \"$here/firmware_cfg/robocut_control.script\"|; s|^knife_model = \"models/knife_default.model\"|knife_model = \"$here/firmware_cfg/models/knife_default.model\"|; s|^fruit_policy = \"models/|fruit_policy = \"$here/firmware_cfg/models/|; s|^serrated_policy = \"models/|serrated_policy = \"$here/firmware_cfg/models/|" "$work/robocut.toml"
    if ! uname -v | grep -q PREEMPT_RT; then
      # Not a real-time kernel: stalls of tens of ms happen (robocut-jitter shows them), and the
      # shipped 20 ms staleness limits would end the cut being measured.
      sed -i "s/^sensor_max_age_ms = 20.0 /sensor_max_age_ms = 100.0 /; s/^robot_max_age_ms = 20.0 /robot_max_age_ms = 100.0 /" "$work/robocut.toml"
    fi
    extra=()
    [ "$busy" = busy ] && extra=(--learner-busy)
    sock="$work/d.sock"
    "$bin/robocutd" --sim --config "$work/robocut.toml" --foods firmware_cfg/foods.toml \
      --knives firmware_cfg/knives.toml --socket "$sock" --log-dir "$work/logs" "${extra[@]}" \
      2> "$work/d.log" &
    d=$!
    for _ in $(seq 200); do "$bin/robocutctl" -s "$sock" status >/dev/null 2>&1 && break; sleep 0.05; done
    start=$(date +%s)
    if ! "$bin/robocutctl" -s "$sock" home > "$work/home.txt" 2>&1; then
      echo "bench-daemon: run $run: home failed:" >&2
      cat "$work/home.txt" >&2
      tail -20 "$work/d.log" >&2
      exit 3
    fi
    policy=fixed
    [ "$busy" = ppo ] && policy=ppo
    "$bin/robocutctl" -s "$sock" cut -n 2 --policy $policy --no-record > "$work/cut.txt" 2>&1 ||
      { echo "the cut ended early:" >&2; tail -3 "$work/cut.txt" >&2; }
    while [ $(( $(date +%s) - start )) -lt "$secs" ]; do sleep 1; done
    if ! "$bin/robocutctl" -s "$sock" --json status > "$work/status.json"; then
      echo "bench-daemon: run $run: robocutd did not answer status; its log:" >&2
      tail -20 "$work/d.log" >&2
      exit 3
    fi
    "$bin/robocutctl" -s "$sock" shutdown >/dev/null || true
    rc=0
    wait $d || rc=$?
    if [ "$rc" != 0 ]; then
      echo "bench-daemon: run $run: robocutd exited with $rc; its log:" >&2
      tail -20 "$work/d.log" >&2
    fi
    /usr/bin/python3 - "$work/status.json" "$period" "$busy" "$results" "$first" "$timing" <<'PY'
import json, sys
full = json.load(open(sys.argv[1]))["result"]
s = full["loop"]
rate = 1000 / float(sys.argv[2])
w, l, t = s["wake_latency_us"], s["ft_to_command_us"], s["tick_us"]
ages = s["data_age_ms"]
ph = s["sensor_phase"]
timing = (f"locked ({ph['offset_us']} us, {'locked' if ph['locked'] else 'NOT locked'})"
          if ph["lock"] else "free-running")
updates = full.get("policy", {}).get("updates", 0)
print(f"| {rate:.0f} Hz | {sys.argv[3]} | {timing} | {s['ticks']} | {s['overruns']} | {w['p50']:.0f} | "
      f"{w['p99']:.0f} | {w['max']:.0f} | {t['p50']:.0f} | {t['p99']:.0f} | {l['p50']:.0f} | "
      f"{l['p99']:.0f} | {l['max']:.0f} | {ages['sensor']['p99']:.1f} / {ages['sensor']['max']:.1f} | "
      f"{ages['robot']['p99']:.1f} / {ages['robot']['max']:.1f} | {updates} | "
      f"{full['phase']}{'' if full['fault'] == 'none' else ' (' + full['fault'] + ')'} | "
      f"{'yes' if s['realtime'] else 'no'} |")
with open(sys.argv[4], "a") as f:
    if sys.argv[5] != "1":
        f.write(",\n")
    json.dump({"rate_hz": rate, "learner": sys.argv[3], "timing": sys.argv[6], **s}, f)
PY
    first=0
done
echo "]" >> "$results"
echo
echo "written to $results (kernel $(uname -r); not PREEMPT_RT here: an upper bound)"
echo "(data-age limits in these runs: $(grep -m1 '^sensor_max_age_ms' "$work/robocut.toml" | cut -d'#' -f1))"
if [ "${BENCH_JITTER:-1}" != 0 ]; then
  echo
  tools/bench-jitter.sh
fi
