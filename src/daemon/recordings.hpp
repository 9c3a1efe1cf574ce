// Session logs on the robot PC: recordings of jobs (or manual ones), the log directory's size cap
// and its rotation, and the black box written when a fault latches. Every deletion and every
// stopped recording is told to subscribers through `notify`.
//
// Thread contract: the command thread only (the control thread pushes rows into the recorder's
// ring through ControlLoop::attach_recorder).
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <string>

#include "robocut/common/config.hpp"
#include "robocut/common/fault.hpp"
#include "robocut/daemon/control_loop.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/log/session_recorder.hpp"

namespace robocut::daemon {

class Recordings {
 public:
  using Notify = std::function<void(const nlohmann::json& event)>;
  Recordings(const common::Config& cfg, std::string log_dir, Notify notify);

  /// Start recording `file` (in the log directory) with `meta` from `loop`'s next tick. "" on
  /// success, else what is wrong (the cap reached after rotation, the file cannot be opened).
  std::string begin(const std::string& file, const log::Metadata& meta, ControlLoop& loop,
                    common::TimeNs t0_ns, bool manual, std::uint64_t job);
  /// Stop: the rows written, dropped, bytes (and the error if writing failed); null if none.
  nlohmann::json end(ControlLoop& loop, bool control_running);
  /// Once per command-loop pass: a recording over the cap (after rotation) or failing is
  /// stopped and announced.
  void check(ControlLoop& loop, bool control_running);
  /// Write the frozen black box of `f` with `meta` and release it. Returns what the fault event
  /// tells: {"blackbox": path or null} and, when it could not be written, "blackbox_error".
  nlohmann::json dump_blackbox(common::Fault f, log::Metadata meta, ControlLoop& loop);

  [[nodiscard]] bool recording() const noexcept { return !path_.empty(); }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] bool manual() const noexcept { return manual_; }
  [[nodiscard]] std::uint64_t job() const noexcept { return job_; }
  [[nodiscard]] const std::string& last_blackbox() const noexcept { return last_blackbox_; }
  [[nodiscard]] std::uint64_t blackbox_dumps() const noexcept { return blackbox_dumps_; }
  /// Why the last black box could not be written; "" when it was (or none was due).
  [[nodiscard]] const std::string& blackbox_error() const noexcept { return blackbox_error_; }
  [[nodiscard]] const std::string& dir() const noexcept { return dir_; }

 private:
  std::uint64_t dir_bytes() const;
  void rotate(const std::string& keep);

  const common::Config& cfg_;
  std::string dir_;
  Notify notify_;
  log::SessionRecorder recorder_{16384};
  std::string path_;  // "" = not recording
  bool manual_ = false;
  std::uint64_t job_ = 0;
  std::string last_blackbox_;
  std::string blackbox_error_;
  std::uint64_t blackbox_dumps_ = 0;
};

/// Delete `path` when it is a regular file holding nothing worth keeping: 0 bytes on disk, or
/// `no_rows` (a write failed before any data row). Symbolic links and devices are never touched.
/// True if it was deleted.
bool discard_empty_log(const std::string& path, bool no_rows);

/// "YYYYMMDD-HHMMSS" in local time (log and black-box file names).
std::string now_stamp();

}  // namespace robocut::daemon
