cmake_minimum_required(VERSION 3.25)
project(robocut VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(ROBOCUT_STRICT "Treat warnings as errors" OFF)
set(ROBOCUT_SANITIZE "" CACHE STRING "Sanitizers: empty, 'address,undefined' or 'thread'")
option(ROBOCUT_HARDWARE_TESTS "Build tests that need a real arm, CAN bus or RT kernel" OFF)
option(ROBOCUT_BUILD_TESTS "Build the tests" ON)
option(ROBOCUT_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(ROBOCUT_RTSAN_TESTS "Link the RTSan runtime into the real-time allocation tests" ON)
option(ROBOCUT_FUZZ "Build libFuzzer targets (needs clang: CXX=clang++-19)" OFF)
# The CPU the binaries are built for. Empty: the compiler's portable x86-64 baseline (SSE2; the
# Debian package). "x86-64-v3" (AVX2, FMA; any robot PC since about 2015) makes the PPO update
# about 1.8x faster (docs/learning.md); such binaries die with SIGILL on an older CPU: check the
# target with `/lib64/ld-linux-x86-64.so.2 --help | grep x86-64-v3` ("supported").
set(ROBOCUT_ARCH "" CACHE STRING "-march for every target (e.g. x86-64-v3); empty = portable baseline")

# Every executable lands in build/bin/.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(NLopt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
find_library(LIBSVM_LIBRARY NAMES svm REQUIRED)
find_path(LIBSVM_INCLUDE_DIR NAMES svm.h PATH_SUFFIXES libsvm REQUIRED)
add_library(robocut_libsvm INTERFACE)
target_link_libraries(robocut_libsvm INTERFACE ${LIBSVM_LIBRARY})
target_include_directories(robocut_libsvm SYSTEM INTERFACE ${LIBSVM_INCLUDE_DIR})

# The human rig (src/human): libapriltag and OpenCV's core, imgproc, imgcodecs and videoio.
# Debian's split OpenCV -dev packages ship no CMake or pkg-config files: find them by name.
pkg_check_modules(APRILTAG REQUIRED IMPORTED_TARGET apriltag)
find_path(OPENCV_INCLUDE_DIR NAMES opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
add_library(robocut_opencv INTERFACE)
foreach(m core imgproc imgcodecs videoio)
  find_library(OPENCV_${m}_LIBRARY NAMES opencv_${m} REQUIRED)
  target_link_libraries(robocut_opencv INTERFACE ${OPENCV_${m}_LIBRARY})
endforeach()
target_include_directories(robocut_opencv SYSTEM INTERFACE ${OPENCV_INCLUDE_DIR})

# Warning and sanitizer flags live on this interface target, not globally.
add_library(robocut_flags INTERFACE)
target_compile_options(robocut_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion)
if(ROBOCUT_STRICT)
  target_compile_options(robocut_flags INTERFACE -Werror)
endif()
if(ROBOCUT_ARCH)
  # Every translation unit alike (not only robocut_flags' users): Eigen's alignment and
  # vectorisation depend on it, and objects built for two CPUs must not meet in one binary.
  string(APPEND CMAKE_CXX_FLAGS " -march=${ROBOCUT_ARCH}")
  message(STATUS "robocut: built for -march=${ROBOCUT_ARCH} (not portable to older CPUs)")
endif()
if(ROBOCUT_SANITIZE)
  target_compile_options(robocut_flags INTERFACE -fsanitize=${ROBOCUT_SANITIZE} -fno-omit-frame-pointer
    -fno-sanitize-recover=all)
  target_link_options(robocut_flags INTERFACE -fsanitize=${ROBOCUT_SANITIZE})
endif()

if(ROBOCUT_FUZZ)
  # Coverage instrumentation for the libraries too, or the fuzzer is blind to the code it tests.
  target_compile_options(robocut_flags INTERFACE -fsanitize=fuzzer-no-link,address,undefined)
  target_link_options(robocut_flags INTERFACE -fsanitize=address,undefined)
endif()

# Version and git hash, baked into the logs and `version` replies: regenerated on every build.
add_custom_target(robocut_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DIN=${PROJECT_SOURCE_DIR}/src/common/version.cpp.in
          -DOUT=${PROJECT_BINARY_DIR}/generated/version.cpp -DVERSION=${PROJECT_VERSION}
          -P ${PROJECT_SOURCE_DIR}/src/common/git_version.cmake
  BYPRODUCTS ${PROJECT_BINARY_DIR}/generated/version.cpp
  COMMENT "git hash for version.cpp"
  VERBATIM)

set(ROBOCUT_FIRMWARE_DIR ${PROJECT_SOURCE_DIR}/firmware_cfg)
include(GNUInstallDirs)
# Two install components: `runtime` (the programs, configuration, unit, docs: package robocut)
# and `dev` (headers, static driver libraries, the CMake package: robocut-dev).
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME runtime)
set(ROBOCUT_SYSCONF_DIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/robocut)

add_subdirectory(src)
add_subdirectory(tools)

if(ROBOCUT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Installed layout. With the prefix /usr (the Debian package, tools/package.sh) the configuration
# goes to /etc/robocut; under any other prefix it stays inside the prefix (<prefix>/etc/robocut),
# so `cmake --install --prefix DIR` and DESTDIR never write outside DIR.
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(ROBOCUT_ETC_DEST ${CMAKE_INSTALL_FULL_SYSCONFDIR}/robocut)
else()
  set(ROBOCUT_ETC_DEST ${CMAKE_INSTALL_SYSCONFDIR}/robocut)
endif()
install(DIRECTORY firmware_cfg/ DESTINATION ${ROBOCUT_ETC_DEST}
  PATTERN "systemd" EXCLUDE)
# The unit with this prefix's paths (the shipped file names the default /usr/local prefix).
file(READ firmware_cfg/systemd/robocutd.service ROBOCUT_UNIT)
string(REPLACE "/usr/local/bin" "${CMAKE_INSTALL_FULL_BINDIR}" ROBOCUT_UNIT "${ROBOCUT_UNIT}")
string(REPLACE "/usr/local/etc" "${CMAKE_INSTALL_FULL_SYSCONFDIR}" ROBOCUT_UNIT "${ROBOCUT_UNIT}")
string(REPLACE "/usr/local/share/doc/robocut" "${CMAKE_INSTALL_FULL_DOCDIR}" ROBOCUT_UNIT
  "${ROBOCUT_UNIT}")
string(REPLACE "# Installed by `cmake --install` with the paths of the install prefix substituted.\n" ""
  ROBOCUT_UNIT "${ROBOCUT_UNIT}")
file(WRITE ${PROJECT_BINARY_DIR}/systemd/robocutd.service "${ROBOCUT_UNIT}")
install(FILES ${PROJECT_BINARY_DIR}/systemd/robocutd.service DESTINATION lib/systemd/system)
install(FILES firmware_cfg/systemd/60-robocut.conf DESTINATION lib/sysctl.d)
install(FILES firmware_cfg/systemd/60-robocut.rules DESTINATION lib/udev/rules.d)
install(FILES firmware_cfg/systemd/robocut.sysusers DESTINATION lib/sysusers.d RENAME robocut.conf)
install(FILES firmware_cfg/systemd/robocut.tmpfiles DESTINATION lib/tmpfiles.d RENAME robocut.conf)
install(FILES README.md docs/operations.md docs/architecture.md docs/protocols.md docs/simulator.md
  docs/learning.md docs/metrics.md docs/results.md docs/log-format.md docs/performance.md
  docs/human-evaluation.md
  DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY docs/img DESTINATION ${CMAKE_INSTALL_DOCDIR})
# The plotting scripts the programs call (robocut-sim sweep --png, robocut-eval, robocut-sim fit
# --plot) and the session plot; found here when the source tree's tools/ is not there.
install(PROGRAMS tools/plot_session.py tools/plot_sweep.py tools/plot_results.py tools/plot_fit.py
  DESTINATION ${CMAKE_INSTALL_DATADIR}/robocut/tools)

# The Debian package: tools/package.sh (docs/operations.md, "Install").
include(tools/package.cmake)
