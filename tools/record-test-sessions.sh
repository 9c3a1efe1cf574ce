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
  "$bin/robocut-sim" serve --food "$food" --knife "$knife" > "$work/serve.json" &
  local sim=$!
  for _ in $(seq 100); do [ -s "$work/serve.json" ] && break; sleep 0.05; done
  eval "$(python3 -c '
import json,sys; j=json.load(open(sys.argv[1]))
print("rtde=%d dash=%d prim=%d netft=%d top=%.6f board=%.6f" % (j["rtde_port"], j["dashboard_port"],
      j["primary_port"], j["netft_port"], j["food_top_z_m"], j["board_tcp_z_m"]))' "$work/serve.json")"
  local start_z
  start_z=$(python3 -c "print('%.6f' % ($top + 0.01 + $board))")
  python3 - "$work/robocut.toml" <<PY
import re, sys
t = open("firmware_cfg/robocut.toml").read()
def put(key, val):
    global t
    t, n = re.subn(r"(?m)^%s = .*$" % key, "%s = %s" % (key, val), t, count=1)
    assert n == 1, key
put("rtde_port", "$rtde"); put("dashboard_port", "$dash"); put("primary_port", "$prim")
t = t.replace("[sensor.netft]\nhost = \"127.0.0.1\"          # sensor address\nport = 49152",
              "[sensor.netft]\nhost = \"127.0.0.1\"          # sensor address\nport = $netft")
put("start_m", "[0.0, 0.0, $start_z]"); put("board_tcp_z_m", "$board")
put("control_script", '"$PWD/firmware_cfg/robocut_control.script"')
put("knife_model", '"$PWD/firmware_cfg/models/knife_default.model"')
open(sys.argv[1], "w").write(t)
PY
  grep -q "^port = $netft" "$work/robocut.toml"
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
