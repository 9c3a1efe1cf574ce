#!/usr/bin/env bash
# Installs exactly the Debian 12 packages that robocut's build, tests and tools need.
# Idempotent: when every package is already installed it does nothing (no apt-get update).
set -euo pipefail

# The one list. Keep it sorted; README and docs/operations.md refer to this file.
PACKAGES=(
  build-essential          # g++ 12, make
  cmake                    # >= 3.25
  dpkg-dev                 # dpkg-buildflags, dpkg-shlibdeps (tools/package.sh)
  help2man                 # man pages from --help (tools/package.sh)
  libapriltag-dev          # AprilTag detection (the human rig, src/human)
  libbenchmark-dev         # Google Benchmark
  libboost-dev             # header-only helpers (lockfree is not used, see docs/architecture.md)
  libceres-dev             # gravity-compensation calibration
  libclang-rt-19-dev       # RTSan runtime for the allocation tests of the RT path
  libcli11-dev             # command-line parsing
  libeigen3-dev            # fixed-size linear algebra
  libgmock-dev             # GoogleMock
  libgtest-dev             # GoogleTest
  libnlopt-cxx-dev         # initial-value selector
  libopencv-imgcodecs-dev  # the human rig: images, video, drawing
  libopencv-imgproc-dev
  libopencv-videoio-dev
  libspdlog-dev            # logging (never on RT threads)
  libsvm-dev               # knife classifier
  libsystemd-dev           # sd_notify / watchdog
  libtomlplusplus-dev      # configuration
  lintian                  # checks the Debian packages (tools/package.sh --check)
  ninja-build              # build tool used by tools/test.sh
  nlohmann-json3-dev       # JSON for the command API and --json outputs
  pkg-config
  python3-matplotlib       # tools/plot_session.py (run with /usr/bin/python3)
  strace                   # the unit's system-call filter test
  rt-tests                 # cyclictest: tools/bench-jitter.sh compares robocut-jitter with it
  systemd                  # systemd-analyze verify in the unit test
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO=sudo; else
    echo "setup-deps: missing packages (${missing[*]}) and not root; run as root or install them" >&2
    exit 1
  fi
else
  SUDO=
fi

echo "setup-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup-deps: done"
