// Lumped 2-D knife-food cutting model (docs/simulator.md; after cutting-physics section 4).
// Rate-independent return mapping for the crack, quasi-static force balance through a series
// structural compliance (robot, mount, vise, board), explicit friction. O(1) per step, no
// allocation after draw().
#pragma once

#include <array>
#include <cstdint>

#include "robocut/sim/food.hpp"

namespace robocut::sim {

/// One food sample: the library's parameters with per-sample variability applied, plus the
/// toughness heterogeneity field of the current slice.
struct FoodSample {
  static constexpr int kFieldN = 1024;        ///< samples of h(c)
  static constexpr double kFieldStep = 1e-4;  ///< [m] between samples (10.24 cm deep in all)

  FoodParams p;                    ///< randomised parameters
  std::array<float, kFieldN> h{};  ///< toughness heterogeneity h(c), clipped to [0.5, 1.6]

  /// Draw a sample of `base` from `seed`; `randomise` = false gives the nominal food.
  static FoodSample draw(const FoodParams& base, std::uint64_t seed, bool randomise = true);
  /// New heterogeneity field for another slice of the same sample.
  void redraw_field(std::uint64_t seed);
  /// Seed of the heterogeneity field of slice `slice` of the sample drawn from `sample_seed`.
  static std::uint64_t field_seed(std::uint64_t sample_seed, int slice);
  [[nodiscard]] double field(double c) const noexcept;
};

/// Kinematic input for one step. Depth is measured down from the food's top surface.
struct ContactInput {
  double depth_m = 0;      ///< nominal edge depth below the top (TCP-side, before compliance)
  double vz_down_mps = 0;  ///< edge velocity, positive downward
  double vx_mps = 0;       ///< edge velocity along the blade (sawing)
  double dt_s = 1e-3;      ///< length of the step [s] (the plant's physics step)
};

/// Forces the knife applies to the food and board (push positive down, x along +x).
struct ContactForces {
  double push_z_n = 0;  ///< vertical force [N], >= 0 when pressing
  double push_x_n = 0;  ///< horizontal force [N]
  double edge_n = 0;    ///< edge (indentation/fracture) part of push_z
  double board_n = 0;   ///< board part of push_z
  double friction_z_n = 0;
  bool advancing = false;  ///< the crack advanced this step
};

class CuttingModel {
 public:
  /// `structure_stiffness_n_m`: stiffness in series with the contact (robot + mount + board).
  CuttingModel(const FoodSample& food, const KnifeParams& knife, double structure_stiffness_n_m);

  /// Advance by one step. RT-safe and allocation-free.
  ContactForces step(const ContactInput& in) noexcept;
  /// Forget the crack (a new slice): crack depth 0, not initiated.
  void reset_cut() noexcept;

  [[nodiscard]] double crack_m() const noexcept { return c_; }
  [[nodiscard]] double edge_depth_m() const noexcept { return d_e_; }
  [[nodiscard]] bool initiated() const noexcept { return initiated_; }
  [[nodiscard]] double height_m() const noexcept { return height_; }
  /// Crack through, or the edge at the board (for foams also a crack within 1 cm of the board).
  [[nodiscard]] bool complete() const noexcept;
  /// Current propagation threshold [N] for a given edge velocity (for tests and docs).
  [[nodiscard]] double threshold_n(double vz_down_mps, double vx_mps) const noexcept;

  static constexpr double kBoardStiffness = 2e5;  ///< [N/m]
  static constexpr double kBoardFriction = 0.3;
  static constexpr double kWedgeLength = 4e-3;    ///< l_w [m]
  static constexpr double kFrictionScale = 0.01;  ///< lambda_f
  static constexpr double kMinPushSpeed = 5e-4;   ///< floor of v_z in the slice-push ratio [m/s]
  static constexpr double kFrictionVel = 1e-4;    ///< regularisation speed of friction [m/s]
  /// Pre-sliding displacement of the horizontal drag [m]: tissue stuck to the blade shears
  /// elastically over this travel before it slides (Dahl's law), so the drag changes sign
  /// smoothly over the first ~1 mm of a new stroke instead of at the velocity reversal.
  static constexpr double kPreSlide = 5e-4;

 private:
  [[nodiscard]] double chord(double s) const noexcept;
  [[nodiscard]] double chord_exact(double s) const noexcept;
  [[nodiscard]] double flank_area(double d) const noexcept;
  [[nodiscard]] double flank_area_exact(double d) const noexcept;
  [[nodiscard]] bool in_skin(double c) const noexcept;
  /// Edge force and its slope at edge depth d with the crack at c_ (no advance).
  void edge_force(double d, double& f, double& df) const noexcept;
  [[nodiscard]] double foam_strain_for(double f_edge, double L) const noexcept;

  /// Material constants of one layer (flesh or skin), fixed per sample and knife.
  struct Layer {
    double e = 0;      // modulus in the indentation law
    double r_eff = 0;  // R * S_k * (1 + X (1 - T_k))
    double wedge = 0;  // W = p_w t_k / 2
  };
  [[nodiscard]] const Layer& layer(double c) const noexcept { return in_skin(c) ? skin_ : flesh_; }

  static constexpr int kTableN = 128;
  std::array<double, kTableN + 1> area_{};   // flank area at depth i * height / kTableN
  std::array<double, kTableN + 1> chord_{};  // chord at depth i * height / kTableN
  double table_scale_ = 1;                   // kTableN / height
  Layer flesh_, skin_;
  double eta_ = 0;          // slicing efficiency eta_k * chi
  double init_chord_ = 0;   // contact chord before initiation
  double friction_pw_ = 0;  // wedge pressure of the flesh (flank clamping)
  // Skin where c < skin_top_ or c > skin_bottom_ (+-infinity when there is none): in_skin() is
  // two compares on the per-step path.
  double skin_top_ = 0, skin_bottom_ = 0;
  const FoodSample& food_;
  const KnifeParams& knife_;
  double k_s_;
  double inv_k_s_;
  double height_;
  double c_ = 0;     // crack depth [m]
  double d_e_ = -1;  // edge depth after compliance [m]
  double slip_ = 0;  // Dahl state of the horizontal drag, in [-1, 1] (sign of the sliding)
  double decay_arg_ = 0, decay_ = 1;  // exp(decay_arg_): the last pre-sliding decay
  bool initiated_ = false;
};

}  // namespace robocut::sim
