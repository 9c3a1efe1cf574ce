// Food and knife parameters of the lumped knife-food cutting model (docs/simulator.md), loaded
// from firmware_cfg/foods.toml and knives.toml. SI units.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace robocut::sim {

enum class Shape { kCylinder, kBlock };
enum class KnifeId { kFruit = 0, kSerrated = 1 };

/// "fruit" / "serrated".
const char* knife_name(KnifeId k);
/// Inverse of knife_name(); throws UsageError naming the allowed values.
KnifeId parse_knife(const std::string& s);

/// Foam constitutive law (bread): plateau then densification.
struct FoamParams {
  double eps_y = 0.1;        ///< yield strain
  double sigma_p_pa = 8000;  ///< plateau stress [Pa]
  double eps_d = 0.85;       ///< densification strain (stress diverges)
  double width_m = 0.02;     ///< effective compressed width w_s [m]
};

/// Relative per-sample variability (log-standard deviation for material, uniform +- for size).
struct Variability {
  double e = 0.15;
  double r = 0.15;
  double skin_r = 0.15;
  double mu = 0.15;
  double size = 0.10;
  double heterogeneity = 0.15;   ///< amplitude of the toughness field h(c)
  double correlation_m = 0.002;  ///< correlation length of h(c)
};

struct FoodParams {
  std::string id;     ///< lower_case_with_underscores
  std::string label;  ///< "fruit" or "serrated": the knife the paper's rule picks
  Shape shape = Shape::kCylinder;
  double diameter_m = 0.05;    ///< cylinder lying across the blade
  double height_m = 0.04;      ///< block: cut depth
  double width_m = 0.06;       ///< block: length of blade in contact (chord)
  double e_pa = 1e6;           ///< Young's modulus of the flesh
  double sigma_y_pa = 1e5;     ///< crushing / yield stress (caps the wedge pressure)
  double r_j_m2 = 100;         ///< toughness of the flesh
  double skin_r_j_m2 = 0;      ///< toughness of skin/rind (0 = no skin)
  double skin_t_m = 0;         ///< skin thickness
  double skin_e_pa = 0;        ///< skin modulus (0 = same as flesh)
  double skin_sigma_y_pa = 0;  ///< skin yield stress (0 = same as flesh)
  double delta_i_m = 0.001;    ///< skin deflection at initiation (contact chord on round foods)
  double mu = 0.5;             ///< flank friction coefficient
  double chi = 0.8;            ///< slice sensitivity (scales the knife's slicing efficiency)
  double extensibility = 0;    ///< X: penalty for plain edges on tough, extensible foods
  double c_v = 0;              ///< rate term [N s / m^2]
  double tau_a_pa = 0;         ///< adhesion shear stress on the flanks
  std::optional<FoamParams> foam;
  Variability variability;
  std::map<std::string, std::string> sources;  ///< per-value source or "estimate" note

  /// Height of the food above the board (cut depth) [m].
  [[nodiscard]] double cut_height_m() const {
    return shape == Shape::kCylinder ? diameter_m : height_m;
  }
};

struct KnifeParams {
  KnifeId id = KnifeId::kFruit;
  double push_penalty = 1.0;         ///< S_k
  double slicing_efficiency = 0.35;  ///< eta_k
  bool kerf_removal = false;         ///< serrations remove the wedge while sawing
  double edge_friction = 0.3;        ///< mu_e (horizontal drag of the edge)
  double alpha_init = 1.3;           ///< initiation overshoot factor
  double trapping = 0;               ///< T_k (1 = serrations trap tough material)
  double thickness_m = 0.0015;       ///< wedge thickness t_k
  double mass_kg = 0.08;             ///< knife mass (for gravity on the sensor)
  double edge_offset_m = 0.19;       ///< edge below the sensor origin along the tool axis
  double com_offset_m = 0.12;        ///< centre of mass below the sensor origin
  double lateral_offset_m =
      0.03;  ///< knife plane offset from the flange axis (sign flips on switch)
};

class FoodLibrary {
 public:
  /// Load and validate; throws ConfigError with file:line for every problem.
  static FoodLibrary load(const std::string& path);
  static FoodLibrary parse(const std::string& text, const std::string& source_name);
  [[nodiscard]] const FoodParams& get(const std::string& id) const;  ///< UsageError if unknown
  [[nodiscard]] bool has(const std::string& id) const { return foods_.count(id) != 0; }
  [[nodiscard]] std::vector<std::string> ids() const;  ///< in file order
 private:
  std::map<std::string, FoodParams> foods_;
  std::vector<std::string> order_;
};

class KnifeLibrary {
 public:
  static KnifeLibrary load(const std::string& path);
  static KnifeLibrary parse(const std::string& text, const std::string& source_name);
  [[nodiscard]] const KnifeParams& get(KnifeId id) const { return knives_[static_cast<int>(id)]; }
  double mount_mass_kg = 0.35;  ///< mount (holder) mass, hangs on the sensor
  double mount_com_m = 0.04;    ///< mount centre of mass below the sensor origin
 private:
  KnifeParams knives_[2];
};

/// Path of a file shipped in firmware_cfg/ (source tree in a build, /etc/robocut installed),
/// overridable with $ROBOCUT_FIRMWARE_DIR.
std::string firmware_path(const std::string& name);

}  // namespace robocut::sim
