#include "robocut/sim/plant.hpp"

#include <cmath>

#include "robocut/common/error.hpp"

namespace robocut::sim {

using common::Vec3;

Plant::Plant(const FoodLibrary& foods, const KnifeLibrary& knives, PlantConfig cfg,
             std::uint64_t seed)
    : foods_(foods), knives_(knives), cfg_(cfg), arm_(cfg.arm), sensor_(knives, cfg.sensor, seed) {
  arm_.set_position(Vec3(0, 0, 0.3));
}

void Plant::load_food(const std::string& food_id, std::uint64_t seed, bool randomise) {
  sample_ = FoodSample::draw(foods_.get(food_id), seed, randomise);
  food_seed_ = seed;
  for (KnifeId k : {KnifeId::kFruit, KnifeId::kSerrated}) {
    models_[static_cast<int>(k)] =
        std::make_unique<CuttingModel>(*sample_, knives_.get(k), cfg_.structure_stiffness_n_m);
  }
  start_slice(0);
}

void Plant::start_slice(int index) {
  if (!sample_) throw UsageError("no food loaded");
  sample_->redraw_field(food_seed_ * 1315423911ULL + static_cast<std::uint64_t>(index) + 1);
  for (auto& m : models_) {
    if (m) m->reset_cut();
  }
}

std::optional<KnifeId> Plant::knife_down() const noexcept {
  const double c = std::cos(arm_.wrist());
  if (c > 0.999) return KnifeId::kFruit;
  if (c < -0.999) return KnifeId::kSerrated;
  return std::nullopt;
}

Vec3 Plant::edge_position() const noexcept {
  const auto k = knife_down().value_or(KnifeId::kFruit);
  const auto& kp = knives_.get(k);
  const Eigen::Matrix3d r = tool_rotation(arm_.wrist());
  const Vec3 local(0, k == KnifeId::kFruit ? kp.edge_offset_m : -kp.edge_offset_m, kp.lateral_offset_m);
  return arm_.position() + r * local;
}

double Plant::food_top_z_m() const noexcept { return sample_ ? sample_->p.cut_height_m() : 0.0; }

double Plant::edge_depth_m() const noexcept { return food_top_z_m() - edge_position().z(); }

void Plant::place_edge_above_food(double gap_m, double x_m) {
  const Vec3 edge = edge_position();
  const Vec3 tcp = arm_.position();
  arm_.set_position(tcp + Vec3(x_m - edge.x(), 0, (food_top_z_m() + gap_m) - edge.z()));
}

void Plant::step() noexcept {
  const double dt = cfg_.physics_dt_s;
  arm_.step(dt);
  t_ns_ += static_cast<common::TimeNs>(std::llround(dt * 1e9));

  forces_ = ContactForces{};
  contact_base_.setZero();
  const auto down = knife_down();
  if (sample_ && down) {
    CuttingModel& model = *models_[static_cast<int>(*down)];
    const Vec3 v = arm_.velocity();
    ContactInput in;
    in.depth_m = edge_depth_m();
    in.vz_down_mps = -v.z();
    in.vx_mps = v.x();
    if (in.depth_m > -0.05) forces_ = model.step(in);
    // The food pushes back on the knife: up, and against the stroke.
    contact_base_ = Vec3(-forces_.push_x_n, 0, forces_.push_z_n);
  }
  reading_ = sensor_.rt_sample(contact_base_, arm_.wrist(), dt);
}

}  // namespace robocut::sim
