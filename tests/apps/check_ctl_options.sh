#!/bin/bash
# robocutctl: --socket, --json and --config are accepted before and after every subcommand.
# Against a socket that does not exist, each must fail with exit 2 naming that socket (the
# option was taken), never with the usage error 64. A mistyped option is still exit 64.
# usage: check_ctl_options.sh BIN_DIR
set -u
ctl="$1/robocutctl"
sock=/nonexistent-robocut-test/robocutd.sock
fail=0
while read -r cmd; do
  for form in "--socket $sock --json $cmd" "$cmd --json --socket $sock" "$cmd -s $sock --json"; do
    # shellcheck disable=SC2086
    out=$("$ctl" $form 2>&1)
    rc=$?
    if [ $rc -ne 2 ] || ! grep -q "$sock" <<< "$out"; then
      echo "FAIL: robocutctl $form: exit $rc: $out"
      fail=1
    fi
  done
done <<'CMDS'
status
version
watch
home
trial-cut
select-knife
switch-knife
cut -n 2
cut -n 3 --policy tuned --tune-slices 2
save-model x.model
stop
reset
record-start
record-stop
load-food tofu
sim-fault sensor_silent
shutdown
CMDS
"$ctl" status --bogus > /dev/null 2>&1
rc=$?
[ $rc -eq 64 ] || { echo "FAIL: a mistyped option: exit $rc, expected 64"; fail=1; }
[ $fail -eq 0 ] && echo "robocutctl option positions: all accepted"
exit $fail
