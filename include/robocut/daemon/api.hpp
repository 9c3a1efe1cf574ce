// The command API of robocutd: one JSON object per line over a Unix socket, one reply line per
// request (plus event lines for `subscribe` and for requests sent with "wait": true).
//
//   request: {"cmd": "cut", "slices": 3, "fz_n": -30, "vs_cm_s": 2, "wait": true, "id": 7}
//   reply:   {"ok": true, "id": 7, "cmd": "cut", "result": {...}}
//            {"ok": false, "id": 7, "error": {"code": "out_of_range", "message": "..."}}
//   event:   {"event": "slice", "job": 3, ...}
//
// Parsing and validation are pure functions here (unit-tested); the daemon executes requests.
// docs/operations.md lists every request with its fields.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "robocut/common/config.hpp"

namespace robocut::daemon {

inline constexpr std::size_t kMaxRequestBytes = 64 * 1024;  ///< longer lines are refused

enum class Command : std::uint8_t {
  kStatus,
  kVersion,
  kSubscribe,
  kHome,
  kTrialCut,
  kSelectKnife,
  kSwitchKnife,
  kCut,
  kStop,
  kReset,
  kRecordStart,
  kRecordStop,
  kLoadFood,  ///< --sim only: another food in the vise
  kSimFault,  ///< --sim only: inject one of kSimFaults
  kShutdown,
  kSaveModel,  ///< write the PPO model the daemon holds to a file in paths.model_dir
};

/// What `sim_fault` can inject (robocutd --sim): the sensor stream stops or resumes, the RTDE
/// connections drop, the control thread stops or resumes ticking, the controller's safety states
/// and their clearing at the cell, the acknowledge button, the pendant's local control, a
/// sideways push on the blade. The names are the simulated cell's own (sim::ServedCell).
enum class SimFault : std::uint8_t {
  kSensorSilent,
  kSensorResume,
  kRtdeDrop,
  kProtectiveStop,
  kControlStall,
  kControlResume,
  kSafeguardStop,
  kSafeguardReset,
  kReducedMode,
  kReducedModeEnd,
  kEmergencyStop,
  kEmergencyRelease,
  kSafetyFault,
  kAckButton,  ///< press the protective-stop acknowledge button (the configured input)
  kLocalControl,
  kRemoteControl,
  kPowerOn,        ///< a person at the pendant powers the arm on and releases the brakes
  kRestartSafety,  ///< a person at the pendant restarts safety after a safety fault
  kLateralPush,    ///< a sideways force on the blade (base y, "force_n", default 100 N)
  kLateralRelease,
};
struct SimFaultName {
  SimFault fault;
  std::string_view name;
};
inline constexpr std::array<SimFaultName, 20> kSimFaults{{
    {SimFault::kSensorSilent, "sensor_silent"},
    {SimFault::kSensorResume, "sensor_resume"},
    {SimFault::kRtdeDrop, "rtde_drop"},
    {SimFault::kProtectiveStop, "protective_stop"},
    {SimFault::kControlStall, "control_stall"},
    {SimFault::kControlResume, "control_resume"},
    {SimFault::kSafeguardStop, "safeguard_stop"},
    {SimFault::kSafeguardReset, "safeguard_reset"},
    {SimFault::kReducedMode, "reduced_mode"},
    {SimFault::kReducedModeEnd, "reduced_mode_end"},
    {SimFault::kEmergencyStop, "emergency_stop"},
    {SimFault::kEmergencyRelease, "emergency_release"},
    {SimFault::kSafetyFault, "safety_fault"},
    {SimFault::kAckButton, "ack_button"},
    {SimFault::kLocalControl, "local_control"},
    {SimFault::kRemoteControl, "remote_control"},
    {SimFault::kPowerOn, "power_on"},
    {SimFault::kRestartSafety, "restart_safety"},
    {SimFault::kLateralPush, "lateral_push"},
    {SimFault::kLateralRelease, "lateral_release"},
}};
std::string_view sim_fault_name(SimFault f);

std::string_view command_name(Command c);
/// Read-only requests are open to every client that can connect; the rest need the motion
/// permission (root or the configured group).
bool is_read_only(Command c);
/// Requests that move the robot and so need an idle sequencer.
bool is_motion(Command c);

struct Request {
  Command cmd = Command::kStatus;
  std::string id_json;  ///< the client's "id" echoed verbatim (any JSON value), "" if absent
  bool wait = false;    ///< stream progress events and reply when the motion has finished
  // cut
  int slices = 1;
  std::string policy = "fixed";  ///< "fixed", "ppo" or "tuned"
  /// cut with tuned: the slices the tuner chooses (default: all but the last 3, at least 1);
  /// the rest are cut at its recommendation.
  std::optional<int> tune_slices;
  std::optional<double> peak_bound_n;  ///< cut with tuned: safe mode, peak |Fz| bound [N]
  std::string model;    ///< cut with ppo: the model file to start from ("" = the knife's model)
  bool frozen = false;  ///< cut with ppo: run the policy without learning
  std::optional<double> fz_n;     ///< fixed policy target force; default by knife
  std::optional<double> vs_cm_s;  ///< fixed policy sawing speed; default by knife
  // trial_cut
  int samples = 200;
  // cut, trial_cut, select_knife: record the session (default true)
  bool record = true;
  // select_knife: append the trial features to this dataset CSV ("" = no)
  std::string dataset;
  std::string food;   ///< load_food; the food named in session logs and dataset rows
  std::string label;  ///< select_knife with a dataset: the true class ("fruit" or "serrated")
  std::uint64_t seed = 1;
  std::optional<SimFault> fault;  ///< sim_fault
  double force_n = 100.0;         ///< sim_fault lateral_push: the push [N], |force_n| <= 1000
  bool protective_stop = false;   ///< reset: unlock a protective stop (root: a person checked)
  std::string path;  ///< record_start, save_model: a file name inside the log or model directory
};

/// Error codes of the API (stable strings).
namespace errc {
inline constexpr const char* kParse = "parse_error";        ///< not JSON, or not an object
inline constexpr const char* kBadRequest = "bad_request";   ///< unknown command/field, type
inline constexpr const char* kOutOfRange = "out_of_range";  ///< value outside its bounds
inline constexpr const char* kTooLong = "line_too_long";    ///< over kMaxRequestBytes
inline constexpr const char* kPermission = "permission_denied";
inline constexpr const char* kBusy = "busy";                  ///< a motion is running
inline constexpr const char* kRefused = "refused";            ///< the sequencer said no
inline constexpr const char* kFault = "fault";                ///< the motion ended in a fault
inline constexpr const char* kUnavailable = "not_available";  ///< e.g. sim-only in live mode
inline constexpr const char* kIo = "io_error";
inline constexpr const char* kInternal = "internal";
}  // namespace errc

struct ApiError {
  std::string code;
  std::string message;
  std::string id_json;  ///< the request's id if it could be read
};

/// Parse and validate one request line against the configured bounds. Returns the request or
/// the error to send back; never throws.
struct ParseResult {
  std::optional<Request> request;
  ApiError error;
};
ParseResult parse_request(std::string_view line, const common::ControlConfig& bounds);

/// {"ok":false,...} line (without the newline).
std::string error_reply(const ApiError& e);

/// The line is a well-formed stop request (the command loop takes those before anything else).
bool is_stop_request(std::string_view line);

/// Printable text of untrusted bytes for an error message: ASCII kept, every other byte as
/// \xNN, at most `max` bytes of the input (then "...").
std::string printable(std::string_view bytes, std::size_t max = 120);

}  // namespace robocut::daemon
