// The simulated cell's geometry for the sequencer, in one place for every driver (lockstep,
// robocutd --sim, the tests): the board's top at z = 0, each knife's edge offset from the mount,
// and the first approach 1 cm above the food at x = y = 0.
#pragma once

#include "robocut/common/types.hpp"
#include "robocut/control/sequencer.hpp"

namespace robocut::sim {

class Plant;
class SimRobot;

struct CellGeometry {
  double food_top_z_m = 0;
  common::Vec3 edge_offset_m[2] = {common::Vec3::Zero(),
                                   common::Vec3::Zero()};  ///< fruit, serrated
};

CellGeometry geometry_of(const Plant& plant);
CellGeometry geometry_of(const SimRobot& robot);
/// Write `g` into `sc` (start, board, edge offsets).
void apply_cell_geometry(const CellGeometry& g, control::SequencerConfig& sc);

}  // namespace robocut::sim
