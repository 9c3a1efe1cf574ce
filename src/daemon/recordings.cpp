#include "recordings.hpp"

#include <spdlog/spdlog.h>
#include <sys/statvfs.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <thread>
#include <vector>

#include "robocut/common/error.hpp"

namespace robocut::daemon {

using nlohmann::json;
namespace fs = std::filesystem;

std::string now_stamp() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y%m%d-%H%M%S", &tm);
  return b;
}

bool discard_empty_log(const std::string& path, bool no_rows) {
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(path, ec))) return false;
  const auto bytes = fs::file_size(path, ec);
  if (ec || (bytes > 0 && !no_rows)) return false;
  if (!fs::remove(path, ec) || ec) {
    spdlog::error("cannot delete the empty log {}: {}", path, ec.message());
    return false;
  }
  return true;
}

Recordings::Recordings(const common::Config& cfg, std::string log_dir, Notify notify)
    : cfg_(cfg), dir_(std::move(log_dir)), notify_(std::move(notify)) {}

std::uint64_t Recordings::dir_bytes() const {
  std::uint64_t total = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir_, ec)) {
    if (e.is_regular_file(ec) && e.path().extension() == ".csv") total += e.file_size(ec);
  }
  return total;
}

/// Delete the oldest session logs (by modification time; never black boxes, never `keep`) until
/// the directory holds at most 90 % of the cap. Every deletion is logged and announced.
void Recordings::rotate(const std::string& keep) {
  if (!cfg_.paths.log_rotate) return;
  const double target = 0.9 * cfg_.paths.log_cap_mb * 1e6;
  auto used = static_cast<double>(dir_bytes());
  if (used <= target) return;
  std::vector<std::string> removed;
  struct Entry {
    fs::file_time_type t;
    std::string path;
    std::uint64_t bytes;
  };
  std::vector<Entry> logs;
  const std::string keep_name = keep.empty() ? "" : fs::path(keep).filename().string();
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir_, ec)) {
    const std::string fname = e.path().filename().string();
    if (!e.is_regular_file(ec) || e.path().extension() != ".csv") continue;
    if (fname.rfind("blackbox-", 0) == 0 || fname == keep_name) continue;
    logs.push_back({e.last_write_time(ec), e.path().string(), e.file_size(ec)});
  }
  std::sort(logs.begin(), logs.end(), [](const Entry& a, const Entry& b) {
    return a.t != b.t ? a.t < b.t : a.path < b.path;
  });
  for (const auto& l : logs) {
    if (used <= target) break;
    if (!fs::remove(l.path, ec) || ec) {
      spdlog::error("log rotation: cannot delete {}: {}", l.path, ec.message());
      continue;
    }
    used -= static_cast<double>(l.bytes);
    removed.push_back(fs::path(l.path).filename().string());
    spdlog::warn("log rotation: deleted {} ({} kB) to stay under paths.log_cap_mb = {}", l.path,
                 l.bytes / 1000, cfg_.paths.log_cap_mb);
  }
  if (!removed.empty()) notify_({{"event", "logs_rotated"}, {"deleted", removed}});
}

std::string Recordings::begin(const std::string& file, const log::Metadata& meta, ControlLoop& loop,
                              common::TimeNs t0_ns, bool manual, std::uint64_t job) {
  if (!path_.empty()) return "";  // already recording (manual): rows go there
  const double cap = cfg_.paths.log_cap_mb * 1e6;
  if (static_cast<double>(dir_bytes()) >= cap) rotate("");
  const auto used = static_cast<double>(dir_bytes());
  if (used >= cap) {
    return "the log directory " + dir_ + " holds " + std::to_string(used / 1e6).substr(0, 8) +
           " MB, at the cap of " + std::to_string(cfg_.paths.log_cap_mb) +
           " MB (paths.log_cap_mb)" +
           (cfg_.paths.log_rotate ? std::string(" even after rotation (black boxes are never "
                                                "deleted automatically)")
                                  : std::string(", log_rotate is off")) +
           ": archive or delete old logs, or raise the cap";
  }
  // Free space: with less than the floor the recording would hit ENOSPC mid-cut; refuse it
  // before anything moves (issue 16, item 8).
  if (struct statvfs fs_st{};
      cfg_.paths.log_min_free_mb > 0 && ::statvfs(dir_.c_str(), &fs_st) == 0) {
    const double free_mb =
        static_cast<double>(fs_st.f_bavail) * static_cast<double>(fs_st.f_frsize) / 1e6;
    if (free_mb < cfg_.paths.log_min_free_mb) {
      char b[64];
      std::snprintf(b, sizeof b, "%.1f MB", free_mb);
      return "only " + std::string(b) + " free on the file system of the log directory " + dir_ +
             ", below paths.log_min_free_mb = " + std::to_string(cfg_.paths.log_min_free_mb) +
             ": free space (archive or delete old logs) or lower the floor";
    }
  }
  const std::string path = dir_ + "/" + file;
  try {
    recorder_.start(path, meta, cfg_.sensor.log_raw);
  } catch (const Error& e) {
    discard_empty_log(path, true);  // created, but its header could not be written
    return e.what();
  }
  loop.attach_recorder(&recorder_, t0_ns);
  path_ = path;
  manual_ = manual;
  job_ = job;
  return "";
}

json Recordings::end(ControlLoop& loop, bool control_running) {
  if (path_.empty()) return nullptr;
  loop.detach_recorder();
  // The control thread may be inside rt_push for the current tick: two ticks later it has seen
  // the detach. (No control thread running: nothing to wait for.)
  const auto hb = loop.heartbeat();
  for (int i = 0; i < 1000 && control_running && loop.heartbeat() < hb + 2; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const auto st = recorder_.stop();
  json j{{"path", path_},
         {"rows", st.rows_written},
         {"rows_dropped", st.rows_dropped},
         {"bytes", st.bytes}};
  if (st.failed) {
    j["error"] = recorder_.error();
    // A recording that failed before its first row reached the disk leaves nothing to read: no
    // 0-byte (or header-only) files behind (issue 16, item 8).
    if (discard_empty_log(path_, st.rows_written == 0)) {
      j["deleted"] = true;
      spdlog::warn("recording {} failed before any row was written; the empty file was deleted",
                   path_);
    }
  }
  path_.clear();
  manual_ = false;
  job_ = 0;
  return j;
}

void Recordings::check(ControlLoop& loop, bool control_running) {
  if (path_.empty()) return;
  const auto st = recorder_.stats();
  const double cap = cfg_.paths.log_cap_mb * 1e6;
  bool over = static_cast<double>(dir_bytes()) > cap;
  if (over && !st.failed) {
    rotate(path_);
    over = static_cast<double>(dir_bytes()) > cap;
  }
  if (st.failed || over) {
    const json info = end(loop, control_running);
    spdlog::error("recording stopped: {}", info.dump());
    notify_({{"event", "recording_stopped"},
             {"reason", st.failed ? "write failed" : "log cap reached"},
             {"log", info}});
  }
}

json Recordings::dump_blackbox(common::Fault f, log::Metadata meta, ControlLoop& loop) {
  const auto rows = loop.blackbox();
  if (rows.empty()) {
    loop.release_blackbox();
    return {{"blackbox", nullptr}};
  }
  const std::string path =
      dir_ + "/blackbox-" + now_stamp() + "-" + std::string(common::fault_name(f)) + ".csv";
  // The longest interval between two control ticks in it: every tick sends the robot a command,
  // so a gap beyond the program's input watchdog (1 / robot.watchdog_hz) says this daemon went
  // silent (program_not_running); one near the control period says it did not. Reported also
  // when the file cannot be written.
  double gap_s = 0;
  for (std::size_t i = 1; i < rows.size(); ++i)
    gap_s = std::max(gap_s, rows[i].t_s - rows[i - 1].t_s);
  const double gap_ms = std::round(gap_s * 1e4) / 10;  // 0.1 ms
  json out;
  try {
    meta["policy"] = "black box";
    meta["fault"] = std::string(common::fault_name(f));
    meta["source"] = "robocutd black box: the last seconds before the fault";
    log::add_standard_metadata(meta);
    {
      log::SessionLogWriter w(path, meta, cfg_.sensor.log_raw);
      const double t_last = rows.back().t_s;
      for (auto r : rows) {
        r.t_s -= t_last;  // seconds before the last row (negative)
        w.write(r);
      }
      w.close();
    }
    last_blackbox_ = path;
    blackbox_error_.clear();
    ++blackbox_dumps_;
    out = {{"blackbox", path}, {"longest_tick_gap_ms", gap_ms}};
    spdlog::warn(
        "fault {}: black box ({} rows, longest gap between control ticks {} ms) written "
        "to {}",
        common::fault_name(f), rows.size(), gap_ms, path);
  } catch (const Error& e) {
    // Keep what reached the disk (a partial black box is still evidence); an empty file is not.
    const bool deleted = discard_empty_log(path, false);
    blackbox_error_ = std::string(e.what()) + (deleted ? " (the empty file was deleted)" : "");
    out = {{"blackbox", nullptr},
           {"blackbox_error", blackbox_error_},
           {"longest_tick_gap_ms", gap_ms}};
    spdlog::error("fault {}: the black box could not be written: {}", common::fault_name(f),
                  blackbox_error_);
  }
  loop.release_blackbox();
  return out;
}

}  // namespace robocut::daemon
