#!/usr/bin/env bash
# The main job: a simulated cutting session through the real daemon, no hardware needed.
#
# Builds what it needs, starts `robocutd --sim` (simulated UR5e, F/T sensor and food in-process,
# reached over loopback RTDE, dashboard and Net F/T), then drives it with `robocutctl` the way an
# operator would: home; select the knife (two trial cuts with the fruit knife, the shipped SVM,
# a knife switch when it says so); three slices with the paper's fixed policy for that knife;
# the same for a hard food; then a third food with the PPO policy (select-knife loads the chosen
# knife's pre-trained model; the fixed policy first for comparison, then slices with PPO learning
# between episodes), its learning curve printed and plotted; then the few-trial tuner on a fresh
# item (constant set-points per slice, chosen between slices). Prints a per-slice table, writes the
# session logs and plots, shuts the daemon down cleanly. Safe to run twice. Output: out/demo/
# (override with DEMO_OUT=DIR; DEMO_SOFT, DEMO_HARD, DEMO_PPO, DEMO_PPO_SLICES, DEMO_TUNED_SLICES pick the foods).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
out="${DEMO_OUT:-$here/out/demo}"
build="${BUILD_DIR:-build}"
soft="${DEMO_SOFT:-cucumber}"
hard="${DEMO_HARD:-potato}"
ppo_food="${DEMO_PPO:-cheese}"
ppo_slices="${DEMO_PPO_SLICES:-5}"
tuned_slices="${DEMO_TUNED_SLICES:-8}"

echo "== set-up"
tools/setup-deps.sh
if [ ! -f "$build/build.ninja" ]; then
  # The project's default build type, as tools/test.sh configures it: one build for both.
  cmake -S . -B "$build" -G Ninja >/dev/null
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

config=(--config firmware_cfg/robocut.toml)
if ! uname -v | grep -q PREEMPT_RT; then
  # Not a real-time kernel (kernel $(uname -r)): stalls of tens of milliseconds happen here
  # (robocut-jitter shows them) and would trip the shipped 20 ms staleness limits. The demo's copy
  # of the configuration allows 100 ms; a robot PC with PREEMPT_RT keeps the shipped values.
  sed -e "s|^sensor_max_age_ms = 20.0 |sensor_max_age_ms = 100.0 |; s|^robot_max_age_ms = 20.0 |robot_max_age_ms = 100.0 |" \
      -e "s|^control_script = \"|control_script = \"$here/firmware_cfg/|" \
      -e "s|^knife_model = \"|knife_model = \"$here/firmware_cfg/|" \
      -e "s|^fruit_policy = \"|fruit_policy = \"$here/firmware_cfg/|" \
      -e "s|^serrated_policy = \"|serrated_policy = \"$here/firmware_cfg/|" \
      -e "s|^model_dir = .*|model_dir = \"$out/models\"|" \
      firmware_cfg/robocut.toml > "$out/robocut.toml"
  config=(--config "$out/robocut.toml" --foods firmware_cfg/foods.toml --knives firmware_cfg/knives.toml)
  echo "(not a PREEMPT_RT kernel: the demo allows 100 ms sensor and robot staleness, see $out/robocut.toml)"
fi

echo
echo "== starting robocutd --sim with $soft in the vise"
"$bin/robocutd" --sim "${config[@]}" --food "$soft" --socket "$sock" --log-dir "$out/logs" 2> "$out/robocutd.log" &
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
echo "== $ppo_food with the PPO policy: knife selection, 3 slices fixed policy, then a fresh item, $ppo_slices slices PPO"
ctl load-food "$ppo_food" >/dev/null
ctl home
ctl --json select-knife > "$out/select_ppo.json"
ctl --json cut --slices 3 --food "$ppo_food" > "$out/fixed_ppo.json"
ctl load-food "$ppo_food" --seed 2 >/dev/null  # a fresh item for the learner
ctl home >/dev/null
ctl --json cut --policy ppo --slices "$ppo_slices" --food "$ppo_food" > "$out/cut_ppo.json"
ctl save-model "ppo_demo_$ppo_food.model"
/usr/bin/python3 - "$out/select_ppo.json" "$out/fixed_ppo.json" "$out/cut_ppo.json" "$ppo_food" \
    "$out/ppo_curve.png" <<'PY' | tee "$out/ppo.md"
import json, sys
sel = json.load(open(sys.argv[1]))["result"]
fixed = json.load(open(sys.argv[2]))["result"]
ppo = json.load(open(sys.argv[3]))["result"]
food = sys.argv[4]
print(f"   SVM chose the {sel['knife']} knife; PPO model {sel.get('policy_model', '?')}")
print()
print("| policy | slice | outcome | time [s] | energy [J] | R | CE [(cm/s)/J] | CR [cm/s] |")
print("|---|---|---|---|---|---|---|---|")
for name, r in (("fixed", fixed), ("PPO", ppo)):
    for s in r["slices"]:
        print(f"| {name} | {s['slice'] + 1} | {s['outcome']} | {s['time_s']:.2f} | "
              f"{s['energy_j']:.3f} | {s.get('reward', float('nan')):.3f} | "
              f"{s.get('ce', float('nan')):.2f} | {s.get('cr_cm_s', float('nan')):.2f} |")
print()
print("learning curve (one PPO update after every episode, on the daemon's learner thread):")
print("| slice | episode | steps | return | entropy | approx KL | policy loss | value loss | update [ms] | next Fz~ [N] | next Vs~ [cm/s] |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for e in ppo["episodes"]:
    u = lambda k: f"{e[k]:.4f}" if k in e else "-"
    print(f"| {e['slice'] + 1} | {e['episode']} | {e['steps']} | {e['return']:.2f} | "
          f"{e['entropy']:.2f} | {u('approx_kl')} | {u('policy_loss')} | {u('value_loss')} | "
          f"{e.get('update_ms', 0):.1f} | {e['next_fz_n']:.1f} | {e['next_vs_cm_s']:.2f} |")
m = ppo["model"]
print(f"\nmodel: {m['trained_episodes']} episodes trained, saved after every slice to {m['saved_to']}")
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
    ax[0].plot(range(1, len(ppo["episodes"]) + 1), [e["return"] for e in ppo["episodes"]], "o-")
    ax[0].set_xlabel("episode"); ax[0].set_ylabel("episode return"); ax[0].set_title(f"PPO on {food}")
    ax[1].plot([s["slice"] + 1 for s in fixed["slices"]], [s["reward"] for s in fixed["slices"]], "s-", label="fixed policy")
    ax[1].plot([s["slice"] + 1 for s in ppo["slices"]], [s["reward"] for s in ppo["slices"]], "o-", label="PPO")
    ax[1].set_xlabel("slice"); ax[1].set_ylabel("R (mean step reward)"); ax[1].legend()
    fig.tight_layout(); fig.savefig(sys.argv[5], dpi=110)
    print(f"plot: {sys.argv[5]}")
except ImportError:
    print("(no matplotlib: apt-get install python3-matplotlib for the plot)")
PY

echo
echo "== $ppo_food with the few-trial tuner: a fresh item, $tuned_slices slices, constant set-points per slice (the last 3 at its recommendation)"
ctl load-food "$ppo_food" --seed 3 >/dev/null
ctl home >/dev/null
ctl --json cut --policy tuned --slices "$tuned_slices" --food "$ppo_food" > "$out/cut_tuned.json"
/usr/bin/python3 - "$out/cut_tuned.json" <<'PY' | tee "$out/tuned.md"
import json, sys
r = json.load(open(sys.argv[1]))["result"]
print("| slice | Fz~ [N] | Vs~ [cm/s] | outcome | R | peak |Fz| [N] | chosen by |")
print("|---|---|---|---|---|---|---|")
for t, s in zip(r["trials"], r["slices"]):
    print(f"| {t['slice'] + 1} | {t['fz_n']:.1f} | {t['vs_cm_s']:.2f} | {s['outcome']} | "
          f"{t['reward']:.3f} | {t['peak_fz_n']:.1f} | "
          f"{'recommendation' if t['recommended'] else 'tuner'} |")
b = r["recommendation"]
print(f"\nrecommendation after {r['tune_slices']} slices: ({b['fz_n']:.1f} N, {b['vs_cm_s']:.2f} cm/s), "
      f"predicted R {b['predicted_reward']:.3f}")
PY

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

# The learner's and the tuner's cuts too: their set-points changed while they ran, and the
# replay takes the recorded ones as the policy's decisions (docs/operations.md, "Replay").
for name in ppo tuned; do
  log=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["result"]["log"]["path"])' "$out/cut_$name.json")
  "$bin/robocut-replay" "$log" > "$out/replay_$name.txt" || true
done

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
