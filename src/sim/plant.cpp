#include "robocut/sim/plant.hpp"

#include <cmath>

#include "robocut/common/error.hpp"

namespace robocut::sim {

using common::Vec3;

Plant::Plant(const FoodLibrary& foods, const KnifeLibrary& knives, PlantConfig cfg,
             std::uint64_t seed)
    : foods_(foods),
      knives_(knives),
      cfg_(cfg),
      arm_(cfg.arm),
      sensor_(knives, cfg.sensor, seed),
      dt_ns_(static_cast<common::TimeNs>(std::llround(cfg.physics_dt_s * 1e9))) {
  arm_.set_position(Vec3(0, 0, 0.3));
}

void Plant::load_food(const std::string& food_id, std::uint64_t seed, bool randomise) {
  sample_ = FoodSample::draw(foods_.get(food_id), seed, randomise);
  food_seed_ = seed;
  for (KnifeId k : {KnifeId::kFruit, KnifeId::kSerrated}) {
    models_[static_cast<int>(k)] =
        std::make_unique<CuttingModel>(*sample_, knives_.get(k), cfg_.structure_stiffness_n_m);
  }  // draw() made the field of slice 0
}

void Plant::start_slice(int index) {
  if (!sample_) throw UsageError("no food loaded");
  sample_->redraw_field(FoodSample::field_seed(food_seed_, index));
  for (auto& m : models_) {
    if (m) m->reset_cut();
  }
}

std::optional<KnifeId> Plant::knife_down() const noexcept {
  if (arm_.wrist() == down_q6_) return down_;
  down_q6_ = arm_.wrist();
  down_ = compute_knife_down(down_q6_);
  return down_;
}

std::optional<KnifeId> Plant::compute_knife_down(double q6) noexcept {
  const double c = std::cos(q6);
  if (c > 0.999) return KnifeId::kFruit;
  if (c < -0.999) return KnifeId::kSerrated;
  return std::nullopt;
}

Vec3 Plant::edge_position() const noexcept {
  if (arm_.wrist() != edge_q6_) {
    edge_q6_ = arm_.wrist();
    const auto k = knife_down().value_or(KnifeId::kFruit);
    const auto& kp = knives_.get(k);
    const Vec3 local(0, k == KnifeId::kFruit ? kp.edge_offset_m : -kp.edge_offset_m,
                     kp.lateral_offset_m);
    edge_offset_ = tool_rotation(edge_q6_) * local;  // between the knives too (not only down)
  }
  return arm_.position() + edge_offset_;
}

Vec3 Plant::edge_offset(KnifeId k) const noexcept {
  const auto& kp = knives_.get(k);
  const Vec3 local(0, k == KnifeId::kFruit ? kp.edge_offset_m : -kp.edge_offset_m,
                   kp.lateral_offset_m);
  return tool_rotation(k == KnifeId::kFruit ? 0.0 : M_PI) * local;
}

double Plant::food_top_z_m() const noexcept { return sample_ ? sample_->p.cut_height_m() : 0.0; }

double Plant::edge_depth_m() const noexcept { return food_top_z_m() - edge_position().z(); }

void Plant::place_edge_above_food(double gap_m, double x_m) {
  const Vec3 edge = edge_position();
  const Vec3 tcp = arm_.position();
  arm_.set_position(tcp + Vec3(x_m - edge.x(), 0, (food_top_z_m() + gap_m) - edge.z()));
}

// Flattened: the arm, cutting-model and sensor steps are inlined here (they are one translation
// unit in the build, see src/CMakeLists.txt); about a fifth of the per-step cost is call overhead
// and the work the compiler cannot share across calls otherwise.
[[gnu::flatten]] void Plant::step() noexcept {
  const double dt = cfg_.physics_dt_s;
  arm_.step(dt);
  t_ns_ += dt_ns_;

  ContactForces f{};
  const auto down = knife_down();
  if (sample_ && down) {
    CuttingModel& model = *models_[static_cast<int>(*down)];
    const Vec3& v = arm_.velocity();
    ContactInput in;
    in.depth_m = edge_depth_m();
    in.vz_down_mps = -v.z();
    in.vx_mps = v.x();
    in.dt_s = dt;
    if (in.depth_m > -0.05) f = model.step(in);
  }
  // The food pushes back on the knife: up, and against the stroke. The sensor takes the two
  // components in registers (a vector built in memory and read back whole stalled store
  // forwarding: the step alone 8 % slower, a whole slice not measurably); the member is written
  // for readers of contact_force_base().
  const double cx = -f.push_x_n, cz = f.push_z_n;
  forces_ = f;
  contact_base_ = Vec3(cx, 0, cz);
  reading_ = sensor_.rt_sample(cx, cz, arm_.wrist(), dt);
}

}  // namespace robocut::sim
