#!/bin/bash
# Record the replay fixtures in tests/data/sessions/ through the full protocol path: robocutd
# (live mode, no --sim) talking RTDE, dashboard, primary and Net F/T over loopback to a separate
# `robocut-sim serve` process. Run from the repository root after a build:
#   tools/record-test-sessions.sh [build]
set -euo pipefail
build="${1:-build}"
bin="$build/bin"
out=tests/data/sessions
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$work"' EXIT
mkdir -p "$out"

record() {  # name food knife robocutctl-args...
  local name=$1 food=$2 knife=$3
  shift 3
  "$bin/robocut-sim" serve --food "$food" --knife "$knife" --rtde-port 0 --netft-port 0 \
    --dashboard-port 0 --primary-port 0 --write-config "$work/robocut.toml" > "$work/serve.json" &
  local sim=$!
  for _ in $(seq 100); do [ -s "$work/serve.json" ] && break; sleep 0.05; done
  local netft
  netft=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["netft_port"])' "$work/serve.json")
  grep -qE "^ *port = $netft" "$work/robocut.toml"
  rm -rf "$work/logs"
  "$bin/robocutd" --config "$work/robocut.toml" --socket "$work/d.sock" --log-dir "$work/logs" \
    2> "$work/robocutd.log" &
  local d=$!
  for _ in $(seq 200); do [ -S "$work/d.sock" ] && break; sleep 0.05; done
  "$bin/robocutctl" -s "$work/d.sock" home > /dev/null
  "$bin/robocutctl" -s "$work/d.sock" "$@" --food "$food" > /dev/null 2>&1
  "$bin/robocutctl" -s "$work/d.sock" shutdown > /dev/null
  wait $d
  kill $sim; wait $sim || true
  local f
  f=$(ls "$work"/logs/*.csv | grep -v blackbox | head -1)
  cp "$f" "$out/$name.csv"
  echo "recorded $out/$name.csv ($(wc -l < "$out/$name.csv") lines): $food, $knife knife, $*"
}

record cucumber_fruit_chop cucumber fruit cut --slices 1 --fz -30 --vs 0
record potato_serrated_saw potato serrated cut --slices 1 --fz -30 --vs 2
record tofu_fruit_saw tofu fruit cut --slices 2 --fz -20 --vs 1
