#!/bin/bash
# find_package(robocut): install into a scratch prefix, build tests/package/consumer against it
# (outside this tree, no robocut sources on its include path) and run it.
# usage: check_package_consumer.sh BUILD_DIR WORK_DIR
set -euo pipefail
build="$1" work="$2"
src="$(cd "$(dirname "${BASH_SOURCE[0]}")/../package/consumer" && pwd)"
rm -rf "$work"
mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" > /dev/null
for f in lib/cmake/robocut/robocutConfig.cmake lib/cmake/robocut/robocutConfigVersion.cmake \
         lib/cmake/robocut/robocutTargets.cmake include/robocut/ur/rtde_codec.hpp \
         include/robocut/ft/rdt.hpp; do
  [ -e "$work/prefix/$f" ] || { echo "not installed: $f" >&2; exit 1; }
done
cmake -S "$src" -B "$work/build" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release \
  > "$work/configure.log" 2>&1 || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/build" > "$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
"$work/build/consumer"
# A version the package does not provide is refused.
mkdir -p "$work/v9" && sed 's/robocut 0.1/robocut 9.0/' "$src/CMakeLists.txt" > "$work/v9/CMakeLists.txt"
cp "$src/main.cpp" "$work/v9/"
if cmake -S "$work/v9" -B "$work/v9/build" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/v9.log" 2>&1; then
  echo "find_package(robocut 9.0) was accepted" >&2
  exit 1
fi
echo "package consumer checks passed"
