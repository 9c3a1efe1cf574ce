#!/usr/bin/env bash
# Build the Debian packages robocut and robocut-dev with CPack (tools/package.cmake), from a tree
# configured for /usr with Debian's hardening flags (dpkg-buildflags).
#
# usage: tools/package.sh [--build-dir DIR] [--check]
#   --build-dir DIR  where to configure and build (default build-deb/); the .deb files land there
#   --check          as root, on this machine: lintian, dpkg -i, check the installed files (the
#                    user and group, state directories, conffiles, robocutd --check-config,
#                    systemd-analyze verify, man pages, dpkg -V, a find_package(robocut)
#                    consumer), then dpkg -r and dpkg --purge, checking that nothing is left.
#                    Refuses when robocut is installed already. The user and group `robocut`
#                    stay after the purge, as Debian keeps every system user.
# Environment: ROBOCUT_STRICT=ON adds -Werror (CI).
# Exit codes: 0 built (and checked), 1 a check failed, 2 usage or environment.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"

build="build-deb"
check=0
while [ $# -gt 0 ]; do
  case "$1" in
    --build-dir) build="${2:?--build-dir needs a directory}"; shift 2 ;;
    --check) check=1; shift ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "package.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done

fail() { echo "package.sh: FAILED: $*" >&2; exit 1; }
step() { echo "== package: $*"; }

tools/setup-deps.sh
if [ "$check" = 1 ] && [ "$(id -u)" != 0 ]; then
  echo "package.sh: --check installs the package with dpkg -i and needs root" >&2
  exit 2
fi

# Debian's build flags: -O2, stack protector, _FORTIFY_SOURCE, RELRO and BIND_NOW.
export DEB_BUILD_MAINT_OPTIONS="hardening=+all"
cxxflags="$(dpkg-buildflags --get CXXFLAGS) $(dpkg-buildflags --get CPPFLAGS)"
ldflags="$(dpkg-buildflags --get LDFLAGS)"

step "configure $build (prefix /usr, Debian build flags)"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=None -DCMAKE_INSTALL_PREFIX=/usr \
  -DROBOCUT_DEB=ON -DROBOCUT_BUILD_TESTS=OFF -DROBOCUT_BUILD_BENCHMARKS=OFF \
  -DROBOCUT_STRICT="${ROBOCUT_STRICT:-OFF}" \
  -DCMAKE_CXX_FLAGS="$cxxflags" -DCMAKE_EXE_LINKER_FLAGS="$ldflags" >/dev/null
step "build"
cmake --build "$build" -j "$(nproc)"
step "cpack"
rm -f "$build"/*.deb
(cd "$build" && cpack -G DEB >/dev/null)
mapfile -t debs < <(ls "$build"/robocut_*.deb "$build"/robocut-dev_*.deb)
[ ${#debs[@]} = 2 ] || fail "cpack made ${#debs[@]} packages, not robocut and robocut-dev"
for d in "${debs[@]}"; do echo "  $d ($(du -h "$d" | cut -f1))"; done
[ "$check" = 1 ] || exit 0

# ---- --check -------------------------------------------------------------------------------
installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "installed"; }
for p in robocut robocut-dev; do
  if installed "$p"; then
    echo "package.sh: $p is installed on this machine; --check installs and removes it. Remove it" \
         "first (dpkg -r robocut-dev robocut) or build without --check." >&2
    exit 2
  fi
done

# The purge check below asserts that nothing of robocut stays; state a robocutd (or a benchmark
# run with the shipped paths) left on this machine would make it fail for the wrong reason.
for d in /etc/robocut /var/lib/robocut /usr/share/robocut; do
  if [ -e "$d" ]; then
    echo "package.sh: $d exists on this machine before the package is installed (left by an" \
         "earlier install or a robocutd run with the shipped paths: $(ls -A "$d" | head -3 | tr '\n' ' '))." \
         "--check's purge test needs it absent: archive and remove it first." >&2
    exit 2
  fi
done

step "lintian"
lintian --fail-on error,warning --display-info --tag-display-limit 0 "${debs[@]}" \
  || fail "lintian reports errors or warnings (above): mend them or explain them in tools/package/lintian-overrides"

work="$(mktemp -d)"
we_installed=0
cleanup() {
  if [ "$we_installed" = 1 ]; then dpkg --purge robocut-dev robocut >/dev/null 2>&1 || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

step "dpkg -i"
dpkg -i "${debs[@]}" > "$work/dpkg-i.log" 2>&1 || { cat "$work/dpkg-i.log"; fail "dpkg -i"; }
we_installed=1
grep -A2 "^robocut: installed" "$work/dpkg-i.log" || true  # postinst's three-line hint
dpkg -L robocut robocut-dev | sort -u > "$work/files"
grep -q "^/usr/bin/robocutd$" "$work/files" || fail "/usr/bin/robocutd is not in the package"

step "the user, the group and the state directories"
getent group robocut >/dev/null || fail "postinst did not create the group robocut"
getent passwd robocut >/dev/null || fail "postinst did not create the user robocut"
for d in /var/lib/robocut /var/lib/robocut/logs /var/lib/robocut/models; do
  [ "$(stat -c '%U:%G %a' "$d" 2>/dev/null)" = "robocut:robocut 750" ] \
    || fail "$d is '$(stat -c '%U:%G %a' "$d" 2>&1)', not robocut:robocut 750"
done

step "conffiles"
dpkg-query -W -f='${Conffiles}\n' robocut | awk 'NF {print $1}' | sort > "$work/conffiles"
for f in /etc/robocut/robocut.toml /etc/robocut/foods.toml /etc/robocut/models/knife_default.model; do
  grep -qx "$f" "$work/conffiles" || fail "$f is not a conffile"
done
find /etc/robocut -type f | sort | diff - "$work/conffiles" \
  || fail "files under /etc/robocut that are not conffiles (or the reverse)"

step "robocutd --check-config, systemd-analyze verify, the service not enabled"
robocutd --check-config /etc/robocut/robocut.toml > "$work/check-config.log" 2>&1 \
  || { cat "$work/check-config.log"; fail "robocutd --check-config on the installed file"; }
systemd-analyze verify /usr/lib/systemd/system/robocutd.service || fail "systemd-analyze verify"
grep -q "^ExecStart=/usr/bin/robocutd --config /etc/robocut/robocut.toml$" \
  /usr/lib/systemd/system/robocutd.service || fail "the unit's ExecStart does not name the installed paths"
state="$(systemctl is-enabled robocutd.service 2>/dev/null || true)"
[ "$state" = "disabled" ] || fail "robocutd.service is '$state' after install, not 'disabled'"
if [ -d /run/systemd/system ]; then
  active="$(systemctl is-active robocutd.service 2>/dev/null || true)"
  [ "$active" = "inactive" ] || fail "robocutd.service is '$active' after install: it must not start"
fi

step "man pages"
for p in robocutd:8 robocutctl:1 robocut-sim:1 robocut-replay:1 robocut-eval:1 robocut-human:1; do
  page="/usr/share/man/man${p#*:}/${p%:*}.${p#*:}.gz"
  [ -s "$page" ] || fail "no man page $page"
  zcat "$page" | grep -qiE "^\.TH \"?${p%:*}\"? \"${p#*:}\"" || fail "$page has no .TH header for ${p%:*}(${p#*:})"
done
zcat /usr/share/man/man8/robocutd.8.gz | grep -q -- 'check\\-config' \
  || fail "robocutd(8) does not document --check-config"

step "dpkg -V"
dpkg -V robocut robocut-dev || fail "dpkg -V: installed files differ from the package"

step "find_package(robocut) from robocut-dev"
cmake -S tests/package/consumer -B "$work/consumer" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  > "$work/consumer.log" 2>&1 || { cat "$work/consumer.log"; fail "consumer configure"; }
grep -q "/usr/lib/.*cmake/robocut" "$work/consumer/CMakeCache.txt" \
  || fail "the consumer did not find the installed robocut-dev package"
cmake --build "$work/consumer" >> "$work/consumer.log" 2>&1 || { cat "$work/consumer.log"; fail "consumer build"; }
"$work/consumer/consumer" || fail "consumer run"

step "dpkg -r: only the conffiles stay"
dpkg -r robocut-dev robocut > "$work/dpkg-r.log" 2>&1 || { cat "$work/dpkg-r.log"; fail "dpkg -r"; }
left=()
while read -r f; do
  [ -e "$f" ] && [ ! -d "$f" ] && ! grep -qx "$f" "$work/conffiles" && left+=("$f")
done < "$work/files"
[ ${#left[@]} = 0 ] || fail "dpkg -r left: ${left[*]}"
[ -f /etc/robocut/robocut.toml ] || fail "dpkg -r removed a conffile (only --purge may)"

step "dpkg --purge: nothing stays"
dpkg --purge robocut-dev robocut > "$work/dpkg-purge.log" 2>&1 || { cat "$work/dpkg-purge.log"; fail "dpkg --purge"; }
we_installed=0
left=()
while read -r f; do [ -e "$f" ] && [ ! -d "$f" ] && left+=("$f"); done < "$work/files"
for d in /etc/robocut /var/lib/robocut /usr/share/robocut /usr/share/doc/robocut \
         /usr/share/doc/robocut-dev /usr/include/robocut; do
  [ -e "$d" ] && left+=("$d")
done
[ ${#left[@]} = 0 ] || fail "dpkg --purge left: ${left[*]}"
echo "package checks passed: ${debs[*]}"
