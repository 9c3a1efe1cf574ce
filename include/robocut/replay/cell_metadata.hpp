// The cell geometry of a session as session-log metadata: written by robocutd and the lockstep
// drivers into every log, read back by replay (and by anything that reruns a log).
#pragma once

#include <string>

#include "robocut/control/sequencer.hpp"
#include "robocut/log/session_log.hpp"

namespace robocut::replay {

/// The cell geometry of a session, as session-log metadata: cell_start_edge_m, board_z_m,
/// edge_offset_fruit_m, edge_offset_serrated_m ("x,y,z").
void write_cell_geometry(const control::SequencerConfig& sc, log::Metadata& m);
/// Read it back into `sc` (keys that are absent keep `sc`'s values). Logs written before the
/// per-knife geometry carry cell_start_m (TCP) and board_tcp_z_m: read as a board at z = 0 with
/// both edges that far below the TCP, which is what they meant. Throws FormatError naming `path`,
/// the key and the value.
void read_cell_geometry(const log::Metadata& m, control::SequencerConfig& sc,
                        const std::string& path);
/// Metadata `key` as a finite number, `fallback` when absent. Throws FormatError naming `path`,
/// the key and the value.
double metadata_number(const log::Metadata& m, const char* key, double fallback,
                       const std::string& path);

}  // namespace robocut::replay
