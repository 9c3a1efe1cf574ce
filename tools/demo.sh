#!/usr/bin/env bash
# The main job: a simulated cutting session through the real daemon, no hardware needed.
#
# Builds what it needs, starts `robocutd --sim` (simulated UR5e, F/T sensor and food in-process,
# reached over loopback RTDE, dashboard and Net F/T), then drives it with `robocutctl` the way an
# operator would: home; select the knife (two trial cuts with the fruit knife, the shipped SVM,
# a knife switch when it says so); three slices with the paper's fixed policy for that knife;
# the same for a hard food. Prints a per-slice table, writes the session logs and plots, shuts the
# daemon down cleanly. Safe to run twice. Output: out/demo/ (override with DEMO_OUT=DIR).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
out="${DEMO_OUT:-$here/out/demo}"
build="${BUILD_DIR:-build}"
soft="${DEMO_SOFT:-cucumber}"
hard="${DEMO_HARD:-potato}"

echo "== set-up"
tools/setup-deps.sh
if [ ! -f "$build/build.ninja" ]; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
cmake --build "$build" -j "$(nproc)" --target robocutd robocutctl robocut-sim robocut-replay >/dev/null
bin="$build/bin"
rm -rf "$out"
mkdir -p "$out/logs"
sock="$out/robocutd.sock"
ctl() { "$bin/robocutctl" --socket "$sock" "$@"; }

echo
echo "== knife x food x policy outcomes (lockstep simulation, 10 s time-out)"
"$bin/robocut-sim" table | tee "$out/table.md"

echo
echo "== starting robocutd --sim with $soft in the vise"
"$bin/robocutd" --sim --food "$soft" --socket "$sock" --log-dir "$out/logs" 2> "$out/robocutd.log" &
daemon=$!
trap 'kill $daemon 2>/dev/null || true' EXIT
for _ in $(seq 200); do
  ctl status >/dev/null 2>&1 && break
  kill -0 $daemon 2>/dev/null || { cat "$out/robocutd.log"; echo "robocutd failed to start" >&2; exit 1; }
  sleep 0.05
done
ctl status

slices="$out/slices.jsonl"
: > "$slices"
session() {  # food
  local food=$1
  echo
  echo "== $food: home, knife selection, three slices"
  ctl home
  ctl --json select-knife > "$out/select_$food.json"
  /usr/bin/python3 - "$out/select_$food.json" "$food" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))["result"]
f = ", ".join(f"{v:.2f}" for v in r["features"])
print(f"   trial-cut features [{f}] -> SVM decision {r['decision']:+.2f} -> {r['knife']} knife"
      f"{' (switched)' if r['switched'] else ''}")
PY
  ctl --json cut --slices 3 > "$out/cut_$food.json"
  /usr/bin/python3 - "$out/cut_$food.json" "$food" "$out/select_$food.json" >> "$slices" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))["result"]
knife = json.load(open(sys.argv[3]))["result"]["knife"]
for s in r["slices"]:
    s.update(food=sys.argv[2], knife=knife, log=r["log"]["path"])
    print(json.dumps(s))
PY
  local log
  log=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["result"]["log"]["path"])' "$out/cut_$food.json")
  /usr/bin/python3 tools/plot_session.py "$log" -o "$out/cut_$food.png" \
    --title "$food through robocutd --sim: three slices" >/dev/null
  "$bin/robocut-replay" "$log" > "$out/replay_$food.txt" || true
}
session "$soft"
ctl load-food "$hard" >/dev/null
session "$hard"

echo
echo "== per slice (robocutd --sim, the paper's fixed policies: fruit chop -30 N / 0, serrated saw -30 N / 2 cm/s)"
/usr/bin/python3 - "$slices" <<'PY' | tee "$out/slices.md"
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
print("| food | knife | slice | outcome | time [s] | energy [J] | peak |Fz| [N] | peak |Fx| [N] |")
print("|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['food']} | {r['knife']} | {r['slice'] + 1} | {r['outcome']} | {r['time_s']:.2f} | "
          f"{r['energy_j']:.3f} | {r['peak_fz_n']:.1f} | {r['peak_fx_n']:.1f} |")
PY

echo
echo "== replay of the recorded cuts through the control step"
grep -h -E "^(/|reproduced|DIVERGED)" "$out"/replay_*.txt | sed 's/^/   /'

echo
echo "== shutting robocutd down"
ctl shutdown >/dev/null
wait $daemon
trap - EXIT
echo "   robocutd exited with status 0"
echo
echo "== written to $out"
ls -1 "$out" "$out/logs" | sed 's/^/   /'
echo "Plot a log yourself: /usr/bin/python3 tools/plot_session.py LOG -o PNG"
