#!/bin/bash
# robocutd --check-config on what an operator may give it by mistake: each is exit 2 with a
# message naming the problem, and nothing hangs (a FIFO would block a naive open).
#   check_config.sh ROBOCUTD SHIPPED_CONFIG WORKDIR
set -euo pipefail
robocutd=$1 shipped=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
fail=0
expect() {  # description file pattern
  local out rc=0
  out=$(timeout 10 "$robocutd" --check-config "$2" 2>&1) || rc=$?
  if [ "$rc" -ne 2 ] || ! grep -qE "$3" <<<"$out"; then
    echo "FAIL: $1: exit $rc, output: $out"
    fail=1
  else
    echo "ok: $1"
  fi
}
mkdir "$work/adir"
expect "a directory" "$work/adir" "is a directory"
mkfifo "$work/afifo"
expect "a FIFO" "$work/afifo" "is a FIFO"
sed "s|^control_script = .*|control_script = \"$work/missing.script\"|" "$shipped" > "$work/noscript.toml"
expect "a missing control program" "$work/noscript.toml" "robot.control_script = .*missing.script"
sed "s|^knife_model = .*|knife_model = \"$work/missing.model\"|" "$shipped" > "$work/nomodel.toml"
sed -i "s|^control_script = .*|control_script = \"$(dirname "$shipped")/robocut_control.script\"|" "$work/nomodel.toml"
expect "a missing knife model" "$work/nomodel.toml" "paths.knife_model = .*missing.model"
sed "s|^gravity_file = .*|gravity_file = \"$work/missing.toml\"|" "$shipped" > "$work/nograv.toml"
sed -i "s|^control_script = .*|control_script = \"$(dirname "$shipped")/robocut_control.script\"|; s|^knife_model = .*|knife_model = \"$(dirname "$shipped")/models/knife_default.model\"|" "$work/nograv.toml"
expect "a missing gravity file" "$work/nograv.toml" "sensor.gravity_file = .*missing.toml"
printf '#!/bin/sh\n' > "$work/foreign.script"
sed "s|^control_script = .*|control_script = \"$work/foreign.script\"|" "$shipped" > "$work/foreign.toml"
sed -i "s|^knife_model = .*|knife_model = \"$(dirname "$shipped")/models/knife_default.model\"|" "$work/foreign.toml"
expect "a program that is not robocut's" "$work/foreign.toml" "SESSION_TOKEN"
sed "s|^target_force_min_n = .*|target_force_min_n = -5.0|; s|^target_force_max_n = .*|target_force_max_n = -10.0|" "$shipped" > "$work/cross.toml"
expect "a cross-key rule names its line" "$work/cross.toml" "cross.toml:[0-9]+: control.target_force_min_n"
exit $fail
