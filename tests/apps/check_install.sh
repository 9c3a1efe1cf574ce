#!/bin/bash
# `cmake --install` into a staging directory installs the programs, the configuration with the
# control program and the shipped model, the systemd unit (with this prefix's paths), sysusers,
# tmpfiles and udev entries, the docs and the plotting scripts, all inside the staging directory.
set -euo pipefail
build="$1" stage="$2"
rm -rf "$stage"
DESTDIR="$stage" cmake --install "$build" > /dev/null
prefix=$(sed -n 's/^CMAKE_INSTALL_PREFIX:PATH=//p' "$build/CMakeCache.txt")
root="$stage$prefix"
for f in bin/robocutd bin/robocutctl bin/robocut-sim bin/robocut-replay bin/robocut-knife bin/robocut-human \
         etc/robocut/robocut.toml etc/robocut/robocut_control.script etc/robocut/foods.toml \
         etc/robocut/knives.toml etc/robocut/models/knife_default.model \
         lib/systemd/system/robocutd.service lib/sysusers.d/robocut.conf lib/sysctl.d/60-robocut.conf \
         lib/tmpfiles.d/robocut.conf lib/udev/rules.d/60-robocut.rules share/doc/robocut/operations.md \
         share/doc/robocut/img share/robocut/tools/plot_sweep.py share/robocut/tools/plot_results.py; do
  [ -e "$root/$f" ] || { echo "not installed: $prefix/$f" >&2; exit 1; }
done
grep -q "^ExecStart=$prefix/bin/robocutd --config $prefix/etc/robocut/robocut.toml" \
  "$root/lib/systemd/system/robocutd.service" || { echo "unit paths not substituted" >&2; exit 1; }
outside=$(find "$stage" -type f ! -path "$stage$prefix/*")
[ -z "$outside" ] || { echo "installed outside the prefix: $outside" >&2; exit 1; }
"$root/bin/robocutd" --check-config "$root/etc/robocut/robocut.toml" > /dev/null
echo "install staged under $stage$prefix"
