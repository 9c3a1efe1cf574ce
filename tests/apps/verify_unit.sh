#!/bin/bash
# The shipped systemd unit passes `systemd-analyze verify` (ExecStart pointed at the built
# robocutd), carries the keys the daemon relies on, is sandboxed to an exposure of 2.5 or lower,
# and the checks themselves catch a broken or unsandboxed unit.
set -euo pipefail
unit="$1" bin="$2" work="$3"
mkdir -p "$work"
sed "s|/usr/local/bin/robocutd|$bin/robocutd|" "$unit" > "$work/robocutd.service"
systemd-analyze verify "$work/robocutd.service"
for key in 'Type=notify' 'WatchdogSec=' 'LimitRTPRIO=' 'LimitMEMLOCK=' 'RuntimeDirectory=robocut' \
           'User=robocut' 'Group=robocut' 'StateDirectory=robocut'; do
  grep -q "^$key" "$work/robocutd.service" || { echo "missing $key" >&2; exit 1; }
done
sed "s|^ExecStart=$bin/robocutd|ExecStart=$work/no-such-robocutd|" "$work/robocutd.service" > "$work/broken.service"
if systemd-analyze verify "$work/broken.service" 2>/dev/null; then
  echo "systemd-analyze accepted a broken unit: the check proves nothing here" >&2
  exit 1
fi
# The sandbox: `systemd-analyze security` rates the unit 2.5 or lower (issue 16, item 13), and the
# same check refuses the unit without its sandbox lines (the check can fail).
systemd-analyze security --offline=true --threshold=25 "$work/robocutd.service" > "$work/security.txt" \
  || { cat "$work/security.txt"; echo "robocutd.service is rated above 2.5" >&2; exit 1; }
grep "Overall exposure" "$work/security.txt"
sed '/^# The sandbox/,/^RestrictAddressFamilies=/{/^NoNewPrivileges\|^ProtectSystem\|^ProtectHome\|^PrivateTmp\|^ReadWritePaths\|^RestrictAddressFamilies/!d}' \
  "$work/robocutd.service" > "$work/weak.service"
if systemd-analyze security --offline=true --threshold=25 "$work/weak.service" > /dev/null 2>&1; then
  echo "the security threshold accepted the unit without its sandbox: it proves nothing" >&2
  exit 1
fi
echo "robocutd.service verified"
