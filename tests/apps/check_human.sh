#!/usr/bin/env bash
# robocut-human on the rendered example of tests/data/human (docs/human-evaluation.md): the four
# steps from the command line find what the renderer put in (truth.json), and bad input is
# refused with the documented exit codes.
# usage: check_human.sh BIN_DIR SOURCE_DIR
set -euo pipefail
bin="$1"
data="$2/tests/data/human"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
py() { /usr/bin/python3 -c "$@"; }
h="$bin/robocut-human"

"$h" --help | grep -q "calibrate" || fail "--help does not list the subcommands"
rc=0; "$h" evaluate --bogus >/dev/null 2>&1 || rc=$?
[ $rc -eq 64 ] || fail "an unknown option: exit $rc, expected 64"

# 1. Calibrate with the camera's intrinsics: scale, tilt and residuals.
"$h" --json calibrate --video "$data/calib.mp4" --robot-log "$data/calib_robot.csv" \
  --intrinsics 450,450,160,120 --out "$work/calib.json" > "$work/calib.out"
py "
import json, math
c = json.load(open('$work/calib.out')); t = json.load(open('$data/truth.json'))
cam = t['camera']
assert c['points'] == 9, c
assert c['rms_mm'] < 0.3, c
tilt = math.degrees(math.acos(math.cos(math.radians(cam['tilt_deg'])) * math.cos(math.radians(cam['yaw_deg']))))
# An 80 x 60 mm grid seen over +-6 degrees pins the tilt to about a degree (docs).
assert abs(c['tilt_deg'] - tilt) < 1.5, (c['tilt_deg'], tilt)
f = json.load(open('$work/calib.json'))
assert f['format'] == 'robocut-human-calib/1' and len(f['pairs']) == 9, f.keys()
" || fail "calibration does not match the rendered camera"

# 2. Track with the calibration, and a picture of one frame.
"$h" --json track --video "$data/cut.mp4" --calib "$work/calib.json" --out "$work/track.csv" \
  --annotate "$work/frame.png" --annotate-frame 200 > "$work/track.out"
py "
import json
t = json.load(open('$work/track.out'))
assert t['frames'] == t['detected'] and t['frames'] > 300 and t['missing'] == [], t
lines = open('$work/track.csv').read().splitlines()
assert lines[0] == 'frame,t_s,detected,u_px,v_px,margin,x_m,z_m' and len(lines) == t['frames'] + 1
" || fail "track output"
[ -s "$work/frame.png" ] || fail "no annotated frame"

# 3. Synchronise by the tap: the renderer's offset within one frame (25 fps).
"$h" --json sync --video "$data/cut.mp4" --calib "$work/calib.json" --ft "$data/cut_ft.csv" \
  > "$work/sync.out"
py "
import json
s = json.load(open('$work/sync.out')); t = json.load(open('$data/truth.json'))
assert abs(s['offset_s'] - t['offset_s']) < 1 / 25, (s, t['offset_s'])
" || fail "sync offset"

# 4. Evaluate: three slices, each within 5 % of the truth; the file robocut-eval reads.
"$h" --json evaluate --video "$data/cut.mp4" --calib "$work/calib.json" --ft "$data/cut_ft.csv" \
  --food cucumber --note "rendered example" --example --out "$work/human.json" > "$work/eval.out"
py "
import json
e = json.load(open('$work/eval.out')); t = json.load(open('$data/truth.json'))
sl = [s for s in e['slices'] if s['measured']]
assert len(sl) == 3 == len(t['slices']), e['slices']
for got, want in zip(sl, t['slices']):
    for k in ('time_s', 'energy_j', 'r', 'ce', 'cr'):
        assert abs(got[k] / want[k] - 1) < 0.05, (k, got[k], want[k])
r = json.load(open('$work/human.json'))
assert r['format'] == 'robocut-human-results/1' and r['foods']['cucumber']['slices'] == 3, r
assert r['example'] is True and r['source'] == 'rendered example', r
" || fail "evaluation does not match the rendered cut"
# --append pools a second session of the same food.
"$h" --json evaluate --video "$data/cut.mp4" --calib "$work/calib.json" --ft "$data/cut_ft.csv" \
  --food cucumber --note "rendered example" --subject second --append --out "$work/human.json" >/dev/null
py "
import json
r = json.load(open('$work/human.json'))
assert len(r['sessions']) == 2 and r['foods']['cucumber']['slices'] == 6 and r['foods']['cucumber']['subjects'] == 2
" || fail "--append"

# Bad input: an unreadable video (74), a calibration recording without motion (1), a corrupt
# calibration file (65), an F/T log of another session: no tap (1). Nothing is written.
echo "not a video" > "$work/broken.mp4"
rc=0; "$h" track --video "$work/broken.mp4" 2> "$work/e1" || rc=$?
[ $rc -eq 74 ] && grep -q "broken.mp4" "$work/e1" || fail "unreadable video: exit $rc: $(cat "$work/e1")"
rc=0; "$h" calibrate --video "$data/calib.mp4" --robot-log "$data/cut_ft.csv" --out "$work/c2.json" \
  2> "$work/e2" || rc=$?
[ $rc -eq 1 ] && grep -q "without motion" "$work/e2" && [ ! -e "$work/c2.json" ] \
  || fail "calibration without motion: exit $rc: $(cat "$work/e2")"
sed 's/"x_m_per_px": [-0-9.e]*/"x_m_per_px": "x"/' "$work/calib.json" > "$work/bad_calib.json"
rc=0; "$h" evaluate --video "$data/cut.mp4" --calib "$work/bad_calib.json" --ft "$data/cut_ft.csv" \
  --food cucumber --note x --out "$work/h2.json" 2> "$work/e3" || rc=$?
[ $rc -eq 65 ] && grep -q "scale.x_m_per_px" "$work/e3" && [ ! -e "$work/h2.json" ] \
  || fail "corrupt calibration: exit $rc: $(cat "$work/e3")"
rc=0; "$h" sync --video "$data/cut.mp4" --calib "$work/calib.json" --ft "$data/calib_robot.csv" \
  2> "$work/e4" || rc=$?
[ $rc -eq 1 ] && grep -q "no tap in the F/T log" "$work/e4" || fail "no tap: exit $rc: $(cat "$work/e4")"
rc=0; "$h" evaluate --video "$data/cut.mp4" --calib "$work/calib.json" --ft "$data/cut_ft.csv" \
  --food durian --note x --out "$work/h3.json" 2> "$work/e5" || rc=$?
[ $rc -ne 0 ] && grep -q "durian" "$work/e5" && [ ! -e "$work/h3.json" ] \
  || fail "unknown food: exit $rc: $(cat "$work/e5")"
echo "check_human: ok"
