#!/bin/bash
# The shipped systemd unit passes `systemd-analyze verify` (ExecStart pointed at the built
# robocutd), carries the keys the daemon relies on, and the check itself catches a broken unit.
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
echo "robocutd.service verified"
