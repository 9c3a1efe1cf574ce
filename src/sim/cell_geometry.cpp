#include "robocut/sim/cell_geometry.hpp"

#include "robocut/sim/plant.hpp"
#include "robocut/sim/sim_robot.hpp"

namespace robocut::sim {

CellGeometry geometry_of(const Plant& plant) {
  CellGeometry g;
  g.food_top_z_m = plant.food_top_z_m();
  g.edge_offset_m[0] = plant.edge_offset(KnifeId::kFruit);
  g.edge_offset_m[1] = plant.edge_offset(KnifeId::kSerrated);
  return g;
}

CellGeometry geometry_of(const SimRobot& robot) {
  CellGeometry g;
  g.food_top_z_m = robot.food_top_z_m();
  g.edge_offset_m[0] = robot.edge_offset(KnifeId::kFruit);
  g.edge_offset_m[1] = robot.edge_offset(KnifeId::kSerrated);
  return g;
}

void apply_cell_geometry(const CellGeometry& g, control::SequencerConfig& sc) {
  for (int k = 0; k < 2; ++k)
    for (int i = 0; i < 3; ++i) sc.edge_offset_m[k][i] = g.edge_offset_m[k][i];
  sc.board_z_m = 0.0;
  sc.start_edge_m[0] = 0.0;
  sc.start_edge_m[1] = 0.0;
  sc.start_edge_m[2] = g.food_top_z_m + 0.01;  // 1 cm above the food
}

}  // namespace robocut::sim
