#include "robocut/replay/cell_metadata.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "robocut/common/error.hpp"

namespace robocut::replay {

namespace {

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string vec3_text(const double v[3]) { return num(v[0]) + "," + num(v[1]) + "," + num(v[2]); }

void read_vec3(const log::Metadata& m, const char* key, double out[3], const std::string& path) {
  const auto it = m.find(key);
  if (it == m.end()) return;
  std::istringstream in(it->second);
  char c1 = 0, c2 = 0;
  double v[3];
  if (!(in >> v[0] >> c1 >> v[1] >> c2 >> v[2]) || c1 != ',' || c2 != ',' ||
      !(in >> std::ws).eof() || !std::isfinite(v[0]) || !std::isfinite(v[1]) ||
      !std::isfinite(v[2])) {
    throw FormatError(path + ": metadata " + key + " = '" + it->second +
                      "': expected three finite numbers x,y,z");
  }
  for (int i = 0; i < 3; ++i) out[i] = v[i];
}

}  // namespace

void write_cell_geometry(const control::SequencerConfig& sc, log::Metadata& m) {
  m["cell_start_edge_m"] = vec3_text(sc.start_edge_m);
  m["board_z_m"] = num(sc.board_z_m);
  m["edge_offset_fruit_m"] = vec3_text(sc.edge_offset_m[0]);
  m["edge_offset_serrated_m"] = vec3_text(sc.edge_offset_m[1]);
}

void read_cell_geometry(const log::Metadata& m, control::SequencerConfig& sc,
                        const std::string& path) {
  if (m.count("cell_start_m") != 0 || m.count("board_tcp_z_m") != 0) {
    // Before per-knife geometry: TCP start and the TCP height at the board, one for both knives.
    double start[3] = {sc.start_edge_m[0], sc.start_edge_m[1], sc.start_edge_m[2]};
    read_vec3(m, "cell_start_m", start, path);
    const double b = metadata_number(m, "board_tcp_z_m", 0.19, path);
    sc.board_z_m = 0.0;
    for (auto& off : sc.edge_offset_m) {
      off[0] = off[1] = 0.0;
      off[2] = -b;
    }
    sc.start_edge_m[0] = start[0];
    sc.start_edge_m[1] = start[1];
    sc.start_edge_m[2] = start[2] - b;
    return;
  }
  read_vec3(m, "cell_start_edge_m", sc.start_edge_m, path);
  sc.board_z_m = metadata_number(m, "board_z_m", sc.board_z_m, path);
  read_vec3(m, "edge_offset_fruit_m", sc.edge_offset_m[0], path);
  read_vec3(m, "edge_offset_serrated_m", sc.edge_offset_m[1], path);
}

double metadata_number(const log::Metadata& m, const char* key, double fallback,
                       const std::string& path) {
  const auto it = m.find(key);
  if (it == m.end()) return fallback;
  std::istringstream in(it->second);
  double v = 0;
  if (!(in >> v) || !(in >> std::ws).eof() || !std::isfinite(v))
    throw FormatError(path + ": metadata " + key + " = '" + it->second + "' is not a number");
  return v;
}

}  // namespace robocut::replay
