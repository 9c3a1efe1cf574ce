#!/usr/bin/env bash
# The offline tools' one exit-code table (src/apps/exit_codes.hpp, docs/operations.md), and the
# own tables of robocutd and robocutctl: each code from each tool that can give it, on inputs that
# fail for a known reason, and every --help ends with its table. Fails naming the tool, the input,
# the code it gave and the message.
# usage: check_exit_codes.sh BIN_DIR SOURCE_DIR
set -uo pipefail
bin="$1"
src="$2"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
failures=0
# expect CODE WHAT TOOL ARGS...: run, compare the exit code, keep stderr for the report.
expect() {
  local want="$1" what="$2"
  shift 2
  "$@" > "$work/out" 2> "$work/err"
  local rc=$?
  if [ "$rc" -ne "$want" ]; then
    echo "FAIL: $what: $(basename "$1") exited $rc, expected $want: $(head -c 400 "$work/err")"
    failures=$((failures + 1))
  fi
}

tools=(robocut-sim robocut-knife robocut-learn robocut-eval robocut-replay robocut-human
       robocut-ft-calib robocut-jitter)
for t in "${tools[@]}"; do
  expect 64 "an unknown option" "$bin/$t" --no-such-option
  expect 0 "--help" "$bin/$t" --help
  grep -q "Exit codes: 0 done; 1 the run failed" "$work/out" \
    || { echo "FAIL: $t --help does not end with the exit codes"; failures=$((failures + 1)); }
done

printf 'x = [\n' > "$work/syntax.toml"
printf '[control]\nperiod_ms = -3\n' > "$work/range.toml"
printf 'robocut-ppo v1\ngarbage\n' > "$work/corrupt.model"
for t in robocut-sim robocut-knife robocut-learn robocut-eval; do
  case $t in
    robocut-sim) sub=(cut --food tofu) ;;
    robocut-knife) sub=(experiment) ;;
    robocut-learn) sub=(train --food tofu --slices 1 --out "$work/never.model") ;;
    robocut-eval) sub=(paper --only tofu --out "$work/never") ;;
  esac
  expect 78 "a TOML syntax error" "$bin/$t" --config "$work/syntax.toml" "${sub[@]}"
  expect 78 "a value out of range" "$bin/$t" --config "$work/range.toml" "${sub[@]}"
  expect 74 "a missing configuration file" "$bin/$t" --config "$work/none.toml" "${sub[@]}"
done
expect 78 "a TOML syntax error" "$bin/robocut-replay" --config "$work/syntax.toml" --metrics \
  "$src/tests/data/sessions/tofu_fruit_saw.csv"

expect 64 "an unknown food" "$bin/robocut-sim" cut --food durian
expect 64 "an unknown knife" "$bin/robocut-sim" cut --food tofu --knife cleaver
expect 64 "a sweep force outside the set-point box" "$bin/robocut-sim" sweep --food tofu --fz -40
grep -q -- "--fz: -40 N is outside the set-point box \[-30, 0\] N" "$work/err" \
  || { echo "FAIL: robocut-sim sweep --fz -40: $(cat "$work/err")"; failures=$((failures + 1)); }
expect 64 "a sweep speed that is not a number" "$bin/robocut-sim" sweep --food tofu --vs 1,x
expect 64 "an unknown food" "$bin/robocut-eval" paper --only durian --out "$work/never"
expect 64 "an unknown parameter to fit" "$bin/robocut-sim" fit --food tofu \
  --log "$src/tests/data/sessions/tofu_fruit_saw.csv" --free colour --out "$work/never.toml"

expect 65 "a corrupt model" "$bin/robocut-learn" run --model "$work/corrupt.model" --food tofu \
  --slices 1
expect 65 "a session log with a bad header" "$bin/robocut-replay" \
  "$src/tests/data/bad_header_session.csv"

# Readable, well-formed input that does not allow the result: the answer is no (1).
printf 'food,label,rep,seed,fz_n,vs_cm_s,fx_mean_n,fz_mean_n,descent_mm\n' > "$work/one_class.csv"
for rep in 0 1 2 3 4 5; do
  printf 'tofu,fruit,%d,1,-5,0,0.1,-4.9,\ntofu,fruit,%d,1,-10,0.5,0.3,-9.8,\n' $rep $rep \
    >> "$work/one_class.csv"
done
expect 1 "a dataset of one knife only" "$bin/robocut-knife" train "$work/one_class.csv" \
  -o "$work/never.model"
sed 's/^tofu,fruit,0,/tofu,cleaver,0,/' "$work/one_class.csv" > "$work/bad_label.csv"
expect 65 "a dataset row with an unknown knife" "$bin/robocut-knife" train "$work/bad_label.csv" \
  -o "$work/never.model"
printf 'rx,ry,rz,fx,fy,fz,tx,ty,tz\n0,0,0,0,0,-9.8,0,0,0\n0,0,0,0,0,-9.8,0,0,0\n' > "$work/two.csv"
(grep '^#' "$src/tests/data/sessions/tofu_fruit_saw.csv"
 grep -v '^#' "$src/tests/data/sessions/tofu_fruit_saw.csv" | head -n 1) > "$work/no_cut.csv"
expect 1 "a session log without a cut" "$bin/robocut-sim" fit --food tofu --log "$work/no_cut.csv" \
  --free r_j_m2 --out "$work/never.toml"
expect 1 "two calibration poses" "$bin/robocut-ft-calib" "$work/two.csv" -o "$work/g.toml"

expect 74 "a log in a directory that does not exist" "$bin/robocut-sim" cut --food tofu \
  --log "$work/no/such/dir/x.csv"
expect 74 "a learning run's log in a directory that does not exist" "$bin/robocut-learn" run \
  --model "$src/firmware_cfg/models/ppo_fruit_cucumber.model" --food tofu --slices 1 \
  --log "$work/no/such/dir/x.csv"
# A path the parser checks (CLI::ExistingFile) is part of the command line.
expect 64 "a missing session log" "$bin/robocut-replay" "$work/none.csv"
expect 74 "a missing pose file" "$bin/robocut-ft-calib" "$work/none.csv" -o "$work/g.toml"

# robocutd and robocutctl keep their own tables (docs/operations.md).
for t in robocutd robocutctl; do
  expect 64 "an unknown option" "$bin/$t" --no-such-option
  expect 0 "--help" "$bin/$t" --help
  grep -q "^Exit codes: 0 " "$work/out" \
    || { echo "FAIL: $t --help does not end with its exit codes"; failures=$((failures + 1)); }
done
expect 2 "a TOML syntax error" "$bin/robocutd" --check-config "$work/syntax.toml"
expect 2 "no daemon on the socket" "$bin/robocutctl" --socket "$work/none.sock" status

# No file is left behind by any of the refusals above.
leftovers=$(find "$work" -name 'never*' -o -name 'g.toml' -o -name 'x.csv' | head -5)
[ -z "$leftovers" ] || { echo "FAIL: a refused run wrote $leftovers"; failures=$((failures + 1)); }

[ "$failures" -eq 0 ] || { echo "$failures exit-code checks failed"; exit 1; }
echo "exit-code checks passed"
