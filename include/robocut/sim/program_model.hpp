// What an uploaded control program does with the registers, read from its text: the simulated
// controller executes the register contract (docs/protocols.md, "the control program's
// contract") with the timing the program's own code gives it, so a program that blocks its main
// loop in a move, calls speedl with a long step or ignores the session token behaves here as it
// would on the arm. The simulator does not interpret URScript: it checks the block structure
// (as the controller's compiler would reject it) and reads these few facts.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "robocut/ur/register_map.hpp"

namespace robocut::sim {

struct ProgramModel {
  std::string name;              ///< the def'd program, e.g. "robocut_control"
  bool token_rule = false;       ///< obeys only SESSION_TOKEN; arms its watchdog on reading it
  std::int32_t token = 0;        ///< SESSION_TOKEN
  bool moves_block = true;       ///< movel/movej in the main loop: nothing is read until they end
  double speedl_block_s = 0.02;  ///< speedl(..., t) returns after t: registers read that often
  double stop_decel_mps2 = 2.0;  ///< STOP_DECEL: the stop after a move is killed
  /// rtde_set_watchdog on input_int_register_25: its period 1 / min_frequency (a number, or a
  /// variable the program assigns one). A program without the call keeps 0.1 s.
  double watchdog_s = 1.0 / ur::regs::kDefaultWatchdogHz;
};

/// A compile error as the controller reports it (primary interface, runtime exception).
struct ProgramError {
  int line = 0, column = 0;
  std::string text;  ///< e.g. "syntax_error_on_line:4:    while True"
};

/// Check the program's block structure and read its model. A program is complete when the
/// `end` of its top-level `def` has arrived; `complete` false means more text is expected.
/// Returns the error instead when the text cannot compile.
struct ParsedProgram {
  bool complete = false;
  std::optional<ProgramError> error;
  ProgramModel model;
};
ParsedProgram parse_program(const std::string& text);

}  // namespace robocut::sim
