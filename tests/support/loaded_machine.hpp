// Integration tests run a daemon and a simulator as ordinary processes on a loaded 2-core
// machine (ctest -j2, CI), where either can be descheduled for tens, once in a while over a
// hundred, milliseconds. Their configuration relaxes the time limits that only such a stall
// trips; each exact limit is asserted on a virtual clock instead.
#pragma once

#include <cstdlib>
#include <string>

namespace robocut::test {

/// Data ages of the relaxed configuration (the shipped ones are 20-50 ms).
inline constexpr const char* kRelaxedMaxAgeMs = "250.0";

/// The control program's RTDE input watchdog for integration tests: 4 Hz (0.25 s, the relaxed
/// data age) unless ROBOCUT_TEST_WATCHDOG_HZ says otherwise (CI's TSan stage: 2 Hz). The
/// shipped 10 Hz is asserted cycle by cycle on the simulated controller's virtual clock
/// (sim/sim_robot_test.cpp); the strict stage stalled one daemon's stream past 0.1 s in
/// Daemon.AFullSliceCompletesAndItsLogIsReadable (2026-12-22), as the TSan stage had twice.
inline std::string test_watchdog_hz() {
  if (const char* hz = std::getenv("ROBOCUT_TEST_WATCHDOG_HZ"); hz != nullptr && *hz != 0)
    return hz;
  return "4.0";
}

}  // namespace robocut::test
