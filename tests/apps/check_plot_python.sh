#!/usr/bin/env bash
# The apps that draw figures (robocut-sim sweep --png, fit --plot, robocut-eval) find a python3
# that imports matplotlib when the first python3 on PATH does not (a pyenv or venv shim ahead of
# the /usr/bin/python3 that apt's python3-matplotlib serves), and say what failed when none does.
# usage: check_plot_python.sh BIN_DIR
set -euo pipefail
bin="$1"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# A python3 ahead on PATH that has no matplotlib: it refuses the import and anything else.
mkdir "$work/shim"
cat > "$work/shim/python3" <<'SH'
#!/bin/sh
echo "shim python3: No module named 'matplotlib'" >&2
exit 1
SH
chmod +x "$work/shim/python3"

sweep() {
  "$bin/robocut-sim" sweep --food cucumber --fz -30,-20 --vs 0,1 --seeds 1 --png "$1" \
    > "$work/out.txt" 2> "$work/err.txt"
}

if /usr/bin/python3 -c 'import matplotlib' 2>/dev/null; then
  # The shim is skipped for /usr/bin/python3, which draws the map.
  PATH="$work/shim:$PATH" sweep "$work/map.png" || fail "sweep --png failed: $(cat "$work/err.txt")"
  [ -s "$work/map.png" ] || fail "no heat map drawn"
  [ ! -e "$work/map.png.json" ] || fail "the grid's temporary JSON was left behind"
  # ROBOCUT_PYTHON names the interpreter and is not second-guessed: the shim fails, and says so.
  rc=0
  ROBOCUT_PYTHON="$work/shim/python3" sweep "$work/named.png" || rc=$?
  [ $rc -eq 1 ] || fail "a failing ROBOCUT_PYTHON: exit $rc, expected 1"
  grep -q "drawing $work/named.png failed" "$work/err.txt" || fail "no message naming the figure"
  [ -s "$work/named.png.json" ] || fail "the grid was not kept for a later plot"
else
  # No interpreter here can draw: the sweep fails with the message and keeps the grid.
  rc=0
  PATH="$work/shim:$PATH" sweep "$work/map.png" || rc=$?
  [ $rc -eq 1 ] || fail "no matplotlib anywhere: exit $rc, expected 1"
  grep -q "python3-matplotlib" "$work/err.txt" || fail "the message does not say what to install"
  [ -s "$work/map.png.json" ] || fail "the grid was not kept for a later plot"
fi
echo "plot interpreter found"
