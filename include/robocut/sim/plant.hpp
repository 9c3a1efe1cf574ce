// The simulated cell: a kinematic UR5e with the two-knife mount, the wrist F/T sensor, a food in
// the vise on a cutting board. Stepped at the physics rate (1 kHz default) on a virtual clock.
//
// Base frame: z up, board top at z = 0, food centred at x = 0 and lying along y; the knife blade
// lies in the x-z plane. See docs/simulator.md for the frames and sign conventions.
#pragma once

#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "robocut/common/clock.hpp"
#include "robocut/common/types.hpp"
#include "robocut/sim/arm.hpp"
#include "robocut/sim/cutting_model.hpp"
#include "robocut/sim/food.hpp"
#include "robocut/sim/sensor.hpp"

namespace robocut::sim {

struct PlantConfig {
  double physics_dt_s = 0.001;             ///< 1 kHz
  double structure_stiffness_n_m = 30000;  ///< robot + mount + vise + board, in series
  ArmParams arm;
  SensorParams sensor;
};

class Plant {
 public:
  Plant(const FoodLibrary& foods, const KnifeLibrary& knives, PlantConfig cfg, std::uint64_t seed);

  /// Put a new sample of `food_id` in the vise (UsageError if unknown). `randomise` = false uses
  /// the library's nominal values.
  void load_food(const std::string& food_id, std::uint64_t seed, bool randomise = true);
  /// A fresh cross-section for slice `index` (new heterogeneity field, crack reset).
  void start_slice(int index);
  /// Place the TCP so that the knife that is down has its edge `gap_m` above the food's top at x.
  void place_edge_above_food(double gap_m, double x_m = 0.0);
  /// One physics step.
  void step() noexcept;

  KinematicArm& arm() noexcept { return arm_; }
  [[nodiscard]] const KinematicArm& arm() const noexcept { return arm_; }
  [[nodiscard]] common::TimeNs time_ns() const noexcept { return t_ns_; }
  [[nodiscard]] double dt() const noexcept { return cfg_.physics_dt_s; }
  /// Last raw sensor reading (sensor frame, gravity + bias + noise included).
  [[nodiscard]] const common::Wrench& sensor_reading() const noexcept { return reading_; }
  /// True contact force of the environment on the knife, base axes (no noise).
  [[nodiscard]] const common::Vec3& contact_force_base() const noexcept { return contact_base_; }
  [[nodiscard]] const ContactForces& contact() const noexcept { return forces_; }
  /// Cut state of the knife that is down (the fruit knife's while none is).
  [[nodiscard]] const CuttingModel* cut() const noexcept {
    return models_[static_cast<int>(knife_down().value_or(KnifeId::kFruit))].get();
  }
  [[nodiscard]] const FoodSample* food() const noexcept { return sample_ ? &*sample_ : nullptr; }
  /// Knife whose edge points down, or nullopt while wrist 3 is between the two.
  [[nodiscard]] std::optional<KnifeId> knife_down() const noexcept;
  /// Position of the down knife's edge (base frame).
  [[nodiscard]] common::Vec3 edge_position() const noexcept;
  /// Edge of knife `k` relative to the TCP (base frame) when that knife is down.
  [[nodiscard]] common::Vec3 edge_offset(KnifeId k) const noexcept;
  /// Depth of the down knife's edge below the food top (negative above it).
  [[nodiscard]] double edge_depth_m() const noexcept;
  [[nodiscard]] double food_top_z_m() const noexcept;
  [[nodiscard]] const SimSensor& sensor() const noexcept { return sensor_; }
  [[nodiscard]] const KnifeLibrary& knives() const noexcept { return knives_; }
  [[nodiscard]] const PlantConfig& config() const noexcept { return cfg_; }

 private:
  const FoodLibrary& foods_;
  const KnifeLibrary& knives_;
  PlantConfig cfg_;
  KinematicArm arm_;
  SimSensor sensor_;
  std::optional<FoodSample> sample_;
  std::unique_ptr<CuttingModel> models_[2];  // one cut state per knife, made in load_food()
  std::uint64_t food_seed_ = 0;
  common::TimeNs t_ns_ = 0;
  common::Wrench reading_;
  static std::optional<KnifeId> compute_knife_down(double q6) noexcept;
  common::TimeNs dt_ns_;
  mutable double down_q6_ = std::nan("");  // knife-down cache, per wrist angle
  mutable std::optional<KnifeId> down_;
  mutable double edge_q6_ = std::nan("");  // edge offset cache, per wrist angle
  mutable common::Vec3 edge_offset_ = common::Vec3::Zero();
  common::Vec3 contact_base_ = common::Vec3::Zero();
  ContactForces forces_;
};

}  // namespace robocut::sim
