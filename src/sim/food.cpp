#include "robocut/sim/food.hpp"

#include <sys/stat.h>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "common/toml_reader.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"

#ifndef ROBOCUT_FIRMWARE_DIR
#define ROBOCUT_FIRMWARE_DIR "/etc/robocut"
#endif

namespace robocut::sim {
namespace {

using common::detail::Section;

toml::table parse_toml(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, std::string_view(source));
  } catch (const toml::parse_error& e) {
    throw ConfigError(source + ":" + std::to_string(e.source().begin.line) +
                      ": TOML syntax error: " + std::string(e.description()));
  }
}

bool valid_id(const std::string& id) {
  if (id.empty()) return false;
  for (char c : id) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  }
  return id[0] >= 'a' && id[0] <= 'z';
}

const std::vector<std::string_view> kFoodKeys{
    "label",      "shape",      "diameter_m",  "height_m",      "width_m",   "e_pa",
    "sigma_y_pa", "r_j_m2",     "skin_r_j_m2", "skin_t_m",      "skin_e_pa", "skin_sigma_y_pa",
    "delta_i_m",  "mu",         "chi",         "extensibility", "c_v",       "tau_a_pa",
    "foam",       "variability"};

FoodParams read_food(Section s, const std::string& id, std::vector<std::string>& errs) {
  FoodParams f;
  f.id = id;
  std::string shape = "cylinder";
  s.string("label", f.label, {"fruit", "serrated"});
  if (!s.has("label")) errs.push_back(s.file() + ": " + s.full("label") + " is required");
  s.string("shape", shape, {"cylinder", "block"});
  f.shape = shape == "block" ? Shape::kBlock : Shape::kCylinder;
  s.number("diameter_m", f.diameter_m, 0.005, 0.2);
  s.number("height_m", f.height_m, 0.005, 0.2);
  s.number("width_m", f.width_m, 0.005, 0.3);
  if (f.shape == Shape::kCylinder && !s.has("diameter_m")) {
    errs.push_back(s.file() + ": " + s.full("diameter_m") + " is required for a cylinder");
  }
  if (f.shape == Shape::kBlock && (!s.has("height_m") || !s.has("width_m"))) {
    errs.push_back(s.file() + ": " + s.full("height_m") + " and width_m are required for a block");
  }
  s.number("e_pa", f.e_pa, 1e3, 1e9);
  s.number("sigma_y_pa", f.sigma_y_pa, 1e2, 1e8);
  s.number("r_j_m2", f.r_j_m2, 0.1, 1e5);
  s.number("skin_r_j_m2", f.skin_r_j_m2, 0.0, 1e5);
  s.number("skin_t_m", f.skin_t_m, 0.0, 0.02);
  s.number("skin_e_pa", f.skin_e_pa, 0.0, 1e9);
  s.number("skin_sigma_y_pa", f.skin_sigma_y_pa, 0.0, 1e8);
  s.number("delta_i_m", f.delta_i_m, 1e-5, 0.05);
  s.number("mu", f.mu, 0.0, 2.0);
  s.number("chi", f.chi, 0.0, 1.0);
  s.number("extensibility", f.extensibility, 0.0, 100.0);
  s.number("c_v", f.c_v, 0.0, 1e4);
  s.number("tau_a_pa", f.tau_a_pa, 0.0, 1e5);
  if (s.has("foam")) {
    Section fo = s.sub("foam");
    FoamParams p;
    fo.number("eps_y", p.eps_y, 0.01, 0.5);
    fo.number("sigma_p_pa", p.sigma_p_pa, 10.0, 1e6);
    fo.number("eps_d", p.eps_d, 0.3, 0.99);
    fo.number("width_m", p.width_m, 0.001, 0.1);
    fo.finish();
    if (p.eps_d <= p.eps_y)
      errs.push_back(s.file() + ": " + s.full("foam.eps_d") + " must exceed eps_y");
    f.foam = p;
  }
  if (s.has("variability")) {
    Section v = s.sub("variability");
    v.number("e", f.variability.e, 0.0, 1.0);
    v.number("r", f.variability.r, 0.0, 1.0);
    v.number("skin_r", f.variability.skin_r, 0.0, 1.0);
    v.number("mu", f.variability.mu, 0.0, 1.0);
    v.number("size", f.variability.size, 0.0, 0.5);
    v.number("heterogeneity", f.variability.heterogeneity, 0.0, 0.6);
    v.number("correlation_m", f.variability.correlation_m, 1e-4, 0.02);
    v.finish();
  }
  if (s.has("sources")) {
    s.accept("sources");
    if (const toml::table* src = s.table()->get("sources")->as_table()) {
      for (auto&& [k, v] : *src) {
        const std::string key(k.str());
        bool known = false;
        for (auto fk : kFoodKeys) known = known || fk == key;
        if (!known) {
          errs.push_back(s.file() + ":" + std::to_string(k.source().begin.line) + ": " +
                         s.full("sources." + key) + " names no parameter of a food");
        } else if (!v.is_string()) {
          errs.push_back(s.file() + ":" + std::to_string(k.source().begin.line) + ": " +
                         s.full("sources." + key) + " must be a string");
        } else {
          f.sources[key] = *v.value<std::string>();
        }
      }
    }
  }
  s.finish();
  return f;
}

}  // namespace

const char* knife_name(KnifeId k) { return k == KnifeId::kFruit ? "fruit" : "serrated"; }

KnifeId parse_knife(const std::string& s) {
  if (s == "fruit") return KnifeId::kFruit;
  if (s == "serrated") return KnifeId::kSerrated;
  throw UsageError("unknown knife '" + s + "': use \"fruit\" or \"serrated\"");
}

FoodLibrary FoodLibrary::parse(const std::string& text, const std::string& source) {
  const toml::table root = parse_toml(text, source);
  std::vector<std::string> errs;
  FoodLibrary lib;
  Section top(&root, "", source, errs);
  Section foods = top.sub("food");
  if (foods.table() == nullptr) errs.push_back(source + ": no [food.<id>] tables");
  if (foods.table() != nullptr) {
    for (auto&& [k, v] : *foods.table()) {
      const std::string id(k.str());
      if (!valid_id(id)) {
        errs.push_back(source + ":" + std::to_string(k.source().begin.line) + ": food id '" + id +
                       "' must be lower case letters, digits and underscores");
      }
      FoodParams f = read_food(foods.sub(id), id, errs);
      lib.order_.push_back(id);
      lib.foods_[id] = std::move(f);
    }
  }
  top.finish();
  common::detail::throw_if_errors(errs);
  return lib;
}

FoodLibrary FoodLibrary::load(const std::string& path) {
  return parse(common::read_file(path), path);
}

const FoodParams& FoodLibrary::get(const std::string& id) const {
  auto it = foods_.find(id);
  if (it == foods_.end()) {
    std::string known;
    for (const auto& o : order_) known += (known.empty() ? "" : ", ") + o;
    throw UsageError("unknown food '" + id + "' (known: " + known + ")");
  }
  return it->second;
}

std::vector<std::string> FoodLibrary::ids() const { return order_; }

KnifeLibrary KnifeLibrary::parse(const std::string& text, const std::string& source) {
  const toml::table root = parse_toml(text, source);
  std::vector<std::string> errs;
  KnifeLibrary lib;
  Section top(&root, "", source, errs);
  {
    Section m = top.sub("mount");
    m.number("mass_kg", lib.mount_mass_kg, 0.0, 5.0);
    m.number("com_m", lib.mount_com_m, 0.0, 0.5);
    m.finish();
  }
  Section kn = top.sub("knife");
  for (KnifeId id : {KnifeId::kFruit, KnifeId::kSerrated}) {
    Section s = kn.sub(knife_name(id));
    KnifeParams& k = lib.knives_[static_cast<int>(id)];
    k.id = id;
    if (s.table() == nullptr)
      errs.push_back(source + ": [knife." + knife_name(id) + "] is missing");
    s.number("push_penalty", k.push_penalty, 0.5, 5.0);
    s.number("slicing_efficiency", k.slicing_efficiency, 0.0, 0.99);
    s.number("edge_friction", k.edge_friction, 0.0, 2.0);
    s.number("alpha_init", k.alpha_init, 1.0, 5.0);
    s.number("trapping", k.trapping, 0.0, 1.0);
    s.number("thickness_m", k.thickness_m, 1e-4, 0.01);
    s.number("mass_kg", k.mass_kg, 0.0, 2.0);
    s.number("edge_offset_m", k.edge_offset_m, 0.0, 0.5);
    s.number("com_offset_m", k.com_offset_m, 0.0, 0.5);
    s.number("lateral_offset_m", k.lateral_offset_m, 0.0, 0.2);
    std::string kerf = k.kerf_removal ? "yes" : "no";
    s.string("kerf_removal", kerf, {"yes", "no"});
    k.kerf_removal = kerf == "yes";
    s.finish();
  }
  kn.finish();  // [knife] holds only the two knives
  top.finish();
  common::detail::throw_if_errors(errs);
  return lib;
}

KnifeLibrary KnifeLibrary::load(const std::string& path) {
  return parse(common::read_file(path), path);
}

std::string firmware_path(const std::string& name) {
  if (const char* env = std::getenv("ROBOCUT_FIRMWARE_DIR"); env != nullptr && *env != '\0') {
    return std::string(env) + "/" + name;
  }
  struct stat st {};
  const std::string built = std::string(ROBOCUT_FIRMWARE_DIR) + "/" + name;
  if (::stat(built.c_str(), &st) == 0) return built;
  return "/etc/robocut/" + name;
}

}  // namespace robocut::sim
