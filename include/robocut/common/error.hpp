// The exception hierarchy for set-up, configuration, CLI and tools. The real-time path never
// throws: it returns codes and latches faults (see fault.hpp).
#pragma once

#include <stdexcept>
#include <string>

namespace robocut {

/// Base of every robocut exception. The message names what was wrong, where, and what is allowed.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A configuration file or value is invalid (message carries file:line, key, value, allowed).
class ConfigError : public Error {
 public:
  using Error::Error;
};

/// A file or socket operation failed (message carries the path or endpoint and errno text).
class IoError : public Error {
 public:
  using Error::Error;
};

/// Bytes from a peer or a file do not follow the expected format.
class FormatError : public Error {
 public:
  using Error::Error;
};

/// Real-time set-up (priority, affinity, memory locking) failed under the `enforce` policy.
class RealtimeError : public Error {
 public:
  using Error::Error;
};

/// Wrong use of an API or a command-line tool.
class UsageError : public Error {
 public:
  using Error::Error;
};

/// The input is readable and well formed, but what it holds does not allow the result: no tag
/// in any frame of a video, a calibration recording without motion, no tap in a force log. The
/// tools exit 1 for it (the answer is no), not 64 (the command line) or 65 (a malformed file).
class InsufficientDataError : public Error {
 public:
  using Error::Error;
};

/// The robot controller refused something or reported an error: the control program did not
/// start (a runtime exception with its line, local control), the robot is not in a state to run
/// it (power, safety mode). The message carries the controller's own text.
class RobotError : public Error {
 public:
  using Error::Error;
};

/// Describe errno `err` as "<name>: <text>" (e.g. "EPERM: Operation not permitted").
std::string errno_text(int err);

}  // namespace robocut
