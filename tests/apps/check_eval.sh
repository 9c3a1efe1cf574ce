#!/bin/bash
# robocut-eval paper on two foods (one per knife), one run each, short budgets: the files it
# writes, the methods in its JSON, the human column (absent: "not measured"; a file: its
# numbers; a bad file: refused with the key named), an unknown food refused, --seeds (one
# evaluation per seed and a summary over them).
# usage: check_eval.sh BIN_DIR WORK_DIR
set -u
bin=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }
small=(--runs 1 --max-slices 6 --pretrained-slices 4 --budget 3 --sweep-seeds 1 --no-plots)

"$bin/robocut-eval" paper --only tofu,potato "${small[@]}" --out "$work/a" 2> "$work/a.log" ||
  fail "robocut-eval paper failed: $(tail -3 "$work/a.log")"
for f in results.md results.json curves.csv slices.csv setpoints.csv; do
  [ -s "$work/a/$f" ] || fail "$f not written"
done
grep -q "tofu *ppo_scratch run 1/1" "$work/a.log" || fail "no progress on stderr"
python3 - "$work/a/results.json" <<'PY' || fail "results.json is not what it should be"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["format"] == "robocut-eval-paper/1", j["format"]
foods = {f["food"]: f for f in j["foods"]}
assert set(foods) == {"tofu", "potato"}, foods.keys()
assert foods["tofu"]["knife"]["chosen"] == "fruit"
assert foods["potato"]["knife"]["chosen"] == "serrated"
for f in foods.values():
    for m in ("fp", "ppo_scratch", "ppo_pretrained", "tuner", "tuner_centre", "tuner_safe", "tuner_peak_aware"):
        assert isinstance(f[m]["r"], float), (f["food"], m)
        if m != "fp":
            assert len(f[m]["runs"]) == 1, (f["food"], m)
    assert f["fp"]["slices"] == 3 and len(f["fp"]["runs"]) == 1
    assert f["ppo_scratch"]["runs"][0]["slices_run"] == 6
    assert f["tuner"]["runs"][0]["slices_run"] == 3
    assert f["paper"]["rl"]["r"] > 0
    assert "human" not in f
PY
grep -q "| tofu (FK) |.*| not measured |" "$work/a/results.md" || fail "human column is not 'not measured'"

cat > "$work/human.json" <<'JSON'
{"format": "robocut-human-results/1",
 "foods": {"tofu": {"r": 0.42, "r_std": 0.1, "ce": 3.3, "ce_std": 0.2, "cr": 2.5, "cr_std": 0.4,
                    "slices": 9, "subjects": 3}}}
JSON
"$bin/robocut-eval" paper --only tofu "${small[@]}" --human "$work/human.json" --out "$work/b" \
  2> "$work/b.log" || fail "with a human file: $(tail -3 "$work/b.log")"
grep -q "| tofu (FK) |.*| 0.42 +- 0.10 |" "$work/b/results.md" || fail "human R not in the table"

# A file of rendered data (robocut-human evaluate --example) marks every cell and names itself.
cat > "$work/human_example.json" <<'JSON'
{"format": "robocut-human-results/1", "example": true, "source": "a rendered stand-in",
 "foods": {"tofu": {"r": 0.42, "ce": 3.3, "cr": 2.5}}}
JSON
"$bin/robocut-eval" paper --only tofu "${small[@]}" --human "$work/human_example.json" \
  --out "$work/b2" 2> "$work/b2.log" || fail "with an example human file: $(tail -3 "$work/b2.log")"
grep -q "| tofu (FK) |.*| 0.42 (example) |" "$work/b2/results.md" || fail "example cell not marked"
grep -q "Human: a rendered stand-in (" "$work/b2/results.md" || fail "example source not shown"

echo '{"format": "something-else", "foods": {}}' > "$work/bad.json"
"$bin/robocut-eval" paper --only tofu "${small[@]}" --human "$work/bad.json" --out "$work/c" \
  2> "$work/c.log"
rc=$?
[ $rc -eq 65 ] || fail "a bad human file: exit $rc, expected 65 (a malformed file)"
grep -q "key 'format'" "$work/c.log" || fail "a bad human file: $(cat "$work/c.log")"
[ ! -e "$work/c/results.json" ] || fail "a refused run wrote results"

"$bin/robocut-eval" paper --only durian "${small[@]}" --out "$work/d" 2> "$work/d.log"
rc=$?
[ $rc -eq 64 ] || fail "an unknown food: exit $rc, expected 64 (the command line)"
grep -q "durian" "$work/d.log" || fail "an unknown food is not named: $(cat "$work/d.log")"
# --seeds: one evaluation per seed into seed-S/, the same as a single run at that seed (but for
# wall times), and a summary whose counts are those of each seed's results.json.
"$bin/robocut-eval" paper --only tofu "${small[@]}" --seeds 1,2 --out "$work/s" 2> "$work/s.log" ||
  fail "--seeds: $(tail -3 "$work/s.log")"
"$bin/robocut-eval" paper --only tofu "${small[@]}" --seed 2 --out "$work/s2" 2> /dev/null ||
  fail "--seed 2 failed"
python3 - "$work/s" "$work/s2" <<'PY' || fail "--seeds: the summary or a seed's results are wrong"
import json, sys
def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if k != "wall_s"}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x
d, single = sys.argv[1], sys.argv[2]
sj = json.load(open(d + "/seeds.json"))
assert sj["format"] == "robocut-eval-seeds/1", sj["format"]
assert [r["seed"] for r in sj["seeds"]] == [1, 2], sj["seeds"]
met = 0
for r in sj["seeds"]:
    res = json.load(open("%s/seed-%d/results.json" % (d, r["seed"])))
    assert res["seed"] == r["seed"]
    sh = res["shape"]
    for k in ("rl_above_fp_on_r", "ppo_scratch_converged_runs", "ppo_pretrained_converged_runs"):
        assert r[k] == sh[k], (r["seed"], k, r[k], sh[k])
    foods = res["foods"]
    above = sum(max(f["ppo_scratch"]["r"], f["ppo_pretrained"]["r"]) > f["fp"]["r"] for f in foods)
    assert above == sh["rl_above_fp_on_r"], (above, sh)
    assert sh["ppo_scratch_converged_runs"] == sum(f["ppo_scratch"]["converged_runs"] for f in foods)
    met += above >= len(foods) - 1
assert sj["seeds_with_rl_above_fp_on_all_but_one"] == met
a = json.load(open(d + "/seed-2/results.json"))["foods"]
b = json.load(open(single + "/results.json"))["foods"]
assert strip(a) == strip(b), "seed-2 of --seeds differs from --seed 2"
md = open(d + "/seeds.md").read()
assert "| 1 | " in md and "| 2 | " in md, md
PY
rc=0; "$bin/robocut-eval" paper --only tofu "${small[@]}" --seeds 1,1 --out "$work/dup" 2> "$work/dup.log" || rc=$?
[ $rc -eq 64 ] && grep -q "seed 1 twice" "$work/dup.log" && [ ! -e "$work/dup" ] ||
  fail "--seeds 1,1: exit $rc: $(cat "$work/dup.log")"
echo "robocut-eval checks passed"
