#!/usr/bin/env bash
# The test command: installs dependencies, configures build/ with Ninja, builds with all cores,
# runs the default ctest set (everything but the `slow` and `hardware` labels).
# Environment: ROBOCUT_STRICT=ON adds -Werror; BUILD_DIR overrides build/; CTEST_ARGS adds to ctest.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
tools/setup-deps.sh
build="${BUILD_DIR:-build}"
cmake -S . -B "$build" -G Ninja \
  -DROBOCUT_STRICT="${ROBOCUT_STRICT:-OFF}" \
  ${ROBOCUT_CMAKE_ARGS:-} >/dev/null
cmake --build "$build" -j "$(nproc)"
cd "$build"
# shellcheck disable=SC2086
ctest --output-on-failure -j "$(nproc)" -LE 'slow|hardware' ${CTEST_ARGS:-}
