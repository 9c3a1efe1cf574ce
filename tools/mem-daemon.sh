#!/usr/bin/env bash
# Where robocutd's memory goes: starts robocutd --sim (the simulated cell is a separate process,
# not counted), cuts one slice, then prints the daemon's VmRSS, VmLck (mlockall locks every
# mapping, reserved address space included) and threads, the memory actually locked by mapping,
# and the largest anonymous mappings (thread stacks, malloc arenas).
# usage: tools/mem-daemon.sh [BUILD_DIR]    (docs/performance.md, "Memory")
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${1:-$here/build}/bin"
work="$(mktemp -d)"
trap 'kill "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT
sed -e "s|^sensor_max_age_ms = 20.0 |sensor_max_age_ms = 100.0 |; s|^robot_max_age_ms = 20.0 |robot_max_age_ms = 100.0 |" \
    -e "s|^control_script = \"|control_script = \"$here/firmware_cfg/|" \
    -e "s|^knife_model = \"|knife_model = \"$here/firmware_cfg/|" \
    -e "s|^fruit_policy = \"|fruit_policy = \"$here/firmware_cfg/|" \
    -e "s|^serrated_policy = \"|serrated_policy = \"$here/firmware_cfg/|" \
    -e "s|^model_dir = .*|model_dir = \"$work/models\"|" \
    "$here/firmware_cfg/robocut.toml" > "$work/robocut.toml"
"$bin/robocutd" --sim --config "$work/robocut.toml" --foods "$here/firmware_cfg/foods.toml" \
  --knives "$here/firmware_cfg/knives.toml" --food cucumber --socket "$work/s" \
  --log-dir "$work/logs" 2> "$work/robocutd.log" &
pid=$!
for _ in $(seq 600); do
  "$bin/robocutctl" -s "$work/s" status >/dev/null 2>&1 && break
  kill -0 "$pid" 2>/dev/null || { cat "$work/robocutd.log"; exit 1; }
  sleep 0.05
done
"$bin/robocutctl" -s "$work/s" home >/dev/null
"$bin/robocutctl" -s "$work/s" cut --slices 1 >/dev/null || true
echo "robocutd (pid $pid), after start-up, home and one slice:"
grep -E "^(VmRSS|VmLck|Threads)" "/proc/$pid/status" | sed 's/^/  /'
echo "locked by mapping (kB):"
awk '/^[0-9a-f]+-[0-9a-f]+ /{name=($6==""?"[anonymous: thread stacks, malloc arenas]":$6)}
     /^Locked:/{l[name]+=$2} END{for (n in l) if (l[n] > 0) printf "  %8d  %s\n", l[n], n}' \
  "/proc/$pid/smaps" | sort -rn | head -12
echo "largest anonymous mappings (kB: size, locked; 1 MiB + guard = thread stacks, 64 MiB = malloc arenas):"
awk '/^[0-9a-f]+-[0-9a-f]+ /{anon=($6=="")} /^Size:/{size=$2} /^Locked:/{if (anon) print size, $2}' \
  "/proc/$pid/smaps" | sort -rn | head -10 | sed 's/^/  /'
"$bin/robocutctl" -s "$work/s" shutdown >/dev/null
wait "$pid" || true
