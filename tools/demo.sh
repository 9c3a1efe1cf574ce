#!/usr/bin/env bash
# The main job: a simulated cutting session, no hardware needed.
# Builds what it needs, prints the knife/food outcome table, cuts a soft and a hard food with each
# knife in lockstep with the paper's fixed policies, writes session logs and plots, and says where.
# Safe to run twice. Output: out/demo/ (override with DEMO_OUT=DIR).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
out="${DEMO_OUT:-$here/out/demo}"
build="${BUILD_DIR:-build}"

echo "== set-up"
tools/setup-deps.sh
if [ ! -f "$build/build.ninja" ]; then
  cmake -S . -B "$build" -G Ninja >/dev/null
fi
cmake --build "$build" -j "$(nproc)" --target robocut-sim >/dev/null
sim="$build/bin/robocut-sim"
mkdir -p "$out"

echo
echo "== knife x food x policy outcomes (lockstep simulation, 10 s time-out)"
"$sim" table | tee "$out/table.md"

echo
echo "== four slices: a soft and a hard food with each knife, the paper's fixed policies"
printf '%-10s %-9s %-13s %-8s %8s %9s %10s %10s\n' food knife policy outcome "time[s]" "energy[J]" "peak|Fz|" "peak|Fx|"
run() {  # food knife fz vs label
  local log="$out/$1_$2.csv"
  local j
  j=$("$sim" cut --food "$1" --knife "$2" --fz "$3" --vs "$4" --seed 7 --log "$log" --json)
  /usr/bin/python3 - "$j" "$1" "$2" "$5" <<'PY'
import json, sys
r = json.loads(sys.argv[1])
print(f"{sys.argv[2]:<10} {sys.argv[3]:<9} {sys.argv[4]:<13} {r['outcome']:<8} {r['time_s']:8.2f} "
      f"{r['energy_j']:9.3f} {r['peak_fz_n']:9.1f}N {r['peak_fx_n']:9.1f}N")
PY
  /usr/bin/python3 tools/plot_session.py "$log" -o "$out/$1_$2.png" >/dev/null
}
run cucumber fruit    -30 0 "chop -30N/0"
run potato   fruit    -30 0 "chop -30N/0"
run cucumber serrated -30 2 "saw -30N/2cm/s"
run potato   serrated -30 2 "saw -30N/2cm/s"

echo
echo "== full sessions in lockstep: home, two trial cuts with the fruit knife, knife selection by the"
echo "   shipped SVM (firmware_cfg/models/knife_default.model), knife switch, three slices"
for food in cucumber potato; do
  "$sim" session --food "$food" --slices 3 --log "$out/session_$food.csv"
  /usr/bin/python3 tools/plot_session.py "$out/session_$food.csv" -o "$out/session_$food.png" \
    --title "$food: trial cuts, knife selection, three slices" >/dev/null
done

echo
echo "== written to $out"
ls -1 "$out" | sed 's/^/   /'
echo "Plot a log yourself: /usr/bin/python3 tools/plot_session.py LOG -o PNG"
