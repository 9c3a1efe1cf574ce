#include "sim_fit.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "plot_script.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/fit/food_fit.hpp"

namespace robocut::apps {

using nlohmann::json;

CLI::App* add_fit_command(CLI::App& app, FitArgs& a) {
  auto* f = app.add_subcommand(
      "fit", "Fit a food's model parameters to recorded cuts (session logs with their motion)");
  f->add_option("--food", a.food, "Template food in the library (shape, size, the priors)")
      ->required();
  f->add_option("--log", a.logs, "Session logs of cuts of this food (one or more)")
      ->required()
      ->check(CLI::ExistingFile);
  std::string known;
  for (const auto& p : fit::fittable_parameters()) known += (known.empty() ? "" : ", ") + p;
  f->add_option("--free", a.free, "Parameters to fit, comma-separated (of: " + known + ")")
      ->delimiter(',')
      ->default_str("r_j_m2,e_pa,mu");
  f->add_option("--holdout", a.holdout,
                "Logs to predict with the prior and the fit (not fitted on)")
      ->check(CLI::ExistingFile);
  f->add_option("--out", a.out, "Write the fitted food entry (foods.toml format) here")->required();
  f->add_option("--id", a.id, "Id of the fitted food (default: TEMPLATE_fit)");
  f->add_option("--plot", a.plot, "Measured against fitted forces (PNG, needs matplotlib)");
  f->add_option("--huber", a.huber_n, "Robust loss scale [N]")
      ->check(CLI::Range(0.01, 100.0))
      ->capture_default_str();
  f->add_option("--max-iterations", a.max_iterations, "Solver iterations")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  f->add_flag("--json", a.json, "Print the result as JSON");
  return f;
}

int run_fit(const FitArgs& a, const common::Config& cfg, const sim::FoodLibrary& foods,
            const sim::KnifeLibrary& knives) {
  const sim::FoodParams& prior = foods.get(a.food);
  fit::FitSpec spec;
  if (!a.free.empty()) spec.free = a.free;
  spec.huber_n = a.huber_n;
  spec.max_iterations = a.max_iterations;
  spec.filter_cutoff_hz = cfg.sensor.filter_cutoff_hz;
  spec.validate(prior);  // a bad --free before anything is read
  const std::string id = a.id.empty() ? a.food + "_fit" : a.id;
  for (char ch : id) {
    if (!((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_'))
      throw UsageError("--id '" + id + "': food ids are lower case with underscores");
  }
  std::vector<fit::CutTrace> traces, held;
  for (const auto& l : a.logs) {
    auto t = fit::load_traces(l, prior, knives);
    traces.insert(traces.end(), t.begin(), t.end());
  }
  for (const auto& l : a.holdout) {
    auto t = fit::load_traces(l, prior, knives);
    held.insert(held.end(), t.begin(), t.end());
  }
  if (!a.json)
    std::fprintf(stderr, "robocut-sim fit: %zu slices from %zu logs, free: %zu parameters\n",
                 traces.size(), a.logs.size(), spec.free.size());
  const auto r = fit::fit_food(prior, knives, traces, spec);

  // The entry, checked by the library's own parser before it is written (atomically).
  std::ostringstream why;
  why << "fitted by robocut-sim fit to " << traces.size() << " slices of " << a.logs.size()
      << " logs from the template " << a.food;
  std::vector<std::pair<std::string, std::string>> src;
  for (const auto& p : r.params) {
    char b[240];
    if (p.rel_sd > 0) {
      std::snprintf(b, sizeof b, "%s; prior %.4g, +- %.1f %% (1 sigma, formal)", why.str().c_str(),
                    p.prior, p.rel_sd * 100);
    } else {
      std::snprintf(b, sizeof b, "%s; prior %.4g, uncertainty not identifiable", why.str().c_str(),
                    p.prior);
    }
    src.emplace_back(p.name, b);
  }
  const std::string entry = fit::food_toml(r.fitted, id, src);
  (void)sim::FoodLibrary::parse(entry, a.out);  // refuses what foods.toml would refuse
  common::write_file_atomic(a.out, entry);

  json j{{"food", a.food},
         {"id", id},
         {"out", a.out},
         {"slices", traces.size()},
         {"converged", r.converged},
         {"iterations", r.iterations},
         {"report", r.report},
         {"params", json::array()},
         {"fit", json::array()},
         {"holdout", json::array()}};
  for (const auto& p : r.params) {
    j["params"].push_back({{"name", p.name},
                           {"prior", p.prior},
                           {"value", p.value},
                           {"rel_sd", p.rel_sd > 0 ? json(p.rel_sd) : json(nullptr)},
                           {"at_bound", p.at_bound}});
  }
  for (std::size_t i = 0; i < traces.size(); ++i) {
    j["fit"].push_back({{"slice", traces[i].source},
                        {"rms_prior_n", r.rms_prior_n[i]},
                        {"rms_fit_n", r.rms_fit_n[i]}});
  }
  for (const auto& t : held) {
    j["holdout"].push_back({{"slice", t.source},
                            {"rms_prior_n", fit::rms_residual(prior, knives, t, spec)},
                            {"rms_fit_n", fit::rms_residual(r.fitted, knives, t, spec)}});
  }
  if (!a.plot.empty()) {
    // Measured and predicted forces of every slice, fitted and held out, for the plot.
    json pj = json::array();
    auto add = [&](const fit::CutTrace& t, bool is_held) {
      std::vector<double> fz_fit, fx_fit, fz_pri, fx_pri;
      (void)fit::rms_residual(r.fitted, knives, t, spec, &fz_fit, &fx_fit);
      (void)fit::rms_residual(prior, knives, t, spec, &fz_pri, &fx_pri);
      pj.push_back({{"slice", t.source},
                    {"holdout", is_held},
                    {"t", t.t_s},
                    {"fz", t.fz_n},
                    {"fx", t.fx_n},
                    {"fz_fit", fz_fit},
                    {"fx_fit", fx_fit},
                    {"fz_prior", fz_pri},
                    {"fx_prior", fx_pri}});
    };
    for (const auto& t : traces) add(t, false);
    for (const auto& t : held) add(t, true);
    const std::string data = a.plot + ".json";
    common::write_file_atomic(data, pj.dump());
    const std::string cmd = apps::plot_command("plot_fit.py", "'" + data + "' -o '" + a.plot + "'");
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr,
                   "robocut-sim fit: drawing %s failed (needs python3-matplotlib, or set "
                   "ROBOCUT_PYTHON); the forces are in %s\n",
                   a.plot.c_str(), data.c_str());
    } else {
      std::filesystem::remove(data);
      j["plot"] = a.plot;
    }
  }
  if (a.json) {
    std::cout << j.dump(2) << '\n';
  } else {
    std::printf("%s -> %s (%s, %d iterations)\n", a.food.c_str(), id.c_str(),
                r.converged ? "converged" : "NOT converged", r.iterations);
    std::printf("| parameter | prior | fitted | 1-sigma |\n|---|---|---|---|\n");
    for (const auto& p : r.params) {
      char sd[32] = "not identifiable";
      if (p.rel_sd > 0) std::snprintf(sd, sizeof sd, "%.1f %%", p.rel_sd * 100);
      std::printf("| %s | %.4g | %.4g%s | %s |\n", p.name.c_str(), p.prior, p.value,
                  p.at_bound ? " (at its bound)" : "", sd);
    }
    std::printf(
        "\nforce residual RMS [N] (Fz and Fx):\n| slice | prior | fitted |\n|---|---|---|\n");
    for (const auto& f : j["fit"])
      std::printf("| %s | %.3f | %.3f |\n", f["slice"].get<std::string>().c_str(),
                  f["rms_prior_n"].get<double>(), f["rms_fit_n"].get<double>());
    for (const auto& f : j["holdout"])
      std::printf("| %s (held out) | %.3f | %.3f |\n", f["slice"].get<std::string>().c_str(),
                  f["rms_prior_n"].get<double>(), f["rms_fit_n"].get<double>());
    std::printf("\nwritten: %s%s%s\n", a.out.c_str(), j.contains("plot") ? ", plot " : "",
                j.contains("plot") ? a.plot.c_str() : "");
  }
  return r.converged ? 0 : 1;
}

}  // namespace robocut::apps
