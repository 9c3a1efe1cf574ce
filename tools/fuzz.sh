#!/usr/bin/env bash
# Build and run the libFuzzer target of the RTDE codec for SECONDS (default 60).
# Installs clang-19 if missing (opt-in: the default build does not need it).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
seconds="${1:-60}"
if ! command -v clang++-19 >/dev/null 2>&1; then
  echo "fuzz: installing clang-19"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends clang-19
fi
tools/setup-deps.sh
CXX=clang++-19 cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DROBOCUT_FUZZ=ON \
  -DROBOCUT_RTSAN_TESTS=OFF -DROBOCUT_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build build-fuzz --target rtde_codec_fuzz
mkdir -p build-fuzz/corpus
# Seed corpus: a real handshake and a data package.
printf '\x00\x05\x56\x00\x02\x00\x03\x76\x00\x03\x53' > build-fuzz/corpus/handshake
printf '\x00\x08\x55\x01\x00\x00\x00\x07' > build-fuzz/corpus/data
build-fuzz/bin/rtde_codec_fuzz build-fuzz/corpus -max_total_time="$seconds" -print_final_stats=1 2>&1 | tail -25
