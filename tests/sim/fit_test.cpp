// Fitting the food model to recorded cuts: the parameters that made a set of simulated logs
// (sensor noise, a drifting zero, two control rates, the toughness field of each slice) are
// recovered from the library's prior, held-out slices are predicted better than by the prior,
// and bad requests and logs are refused by name.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "robocut/common/error.hpp"
#include "robocut/fit/food_fit.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/sim/lockstep.hpp"
#include "sim_fixture.hpp"

using namespace robocut;
using ::testing::HasSubstr;

namespace {

std::string tmp(const std::string& name) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("robocut_fit_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

// One slice of `lib`'s cucumber_true in lockstep, its log rewritten with a zero that drifts
// (offset 0.3 N, 0.2 N/s on Fz) as a real sensor's does.
std::string make_log(const sim::FoodLibrary& lib, const common::Config& cfg,
                     const std::string& name, double fz, double vs, std::uint64_t seed) {
  const std::string raw = tmp(name + ".raw.csv"), out = tmp(name + ".csv");
  {
    log::Metadata m{{"food", "cucumber_true"}, {"knife", "fruit"}};
    log::add_standard_metadata(m);
    log::SessionLogWriter w(raw, m);
    const sim::Lockstep ls(lib, test::knives(), cfg);
    sim::SliceSpec s;
    s.food = "cucumber_true";
    s.fz_n = fz;
    s.vs_cm_s = vs;
    s.seed = seed;
    s.randomise = false;  // the library's values; each slice keeps its own toughness field
    sim::SliceOptions o;
    o.log = &w;
    const auto r = ls.run_slice(s, o);
    EXPECT_TRUE(r.cut) << name;
    w.close();
  }
  log::SessionLogReader rd(raw);
  log::SessionLogWriter w(out, rd.metadata());
  log::LogRecord rec;
  while (rd.next(rec)) {
    rec.wrench[2] += 0.3 + 0.2 * rec.t_s;
    w.write(rec);
  }
  w.close();
  return out;
}

}  // namespace

TEST(FoodFit, RecoversTheParametersThatMadeNoisyDriftingLogsAtTwoRatesAndPredictsHeldOutOnes) {
  const sim::FoodParams& prior = test::foods().get("cucumber");
  sim::FoodParams truth = prior;
  truth.r_j_m2 *= 1.5;
  truth.e_pa *= 0.7;
  truth.mu *= 1.2;
  const auto lib = sim::FoodLibrary::parse(fit::food_toml(truth, "cucumber_true"), "truth.toml");
  common::Config c100 = test::config(), c200 = test::config();
  c200.control.period_ms = 4.0;  // a log at 250 Hz
  const auto l1 = make_log(lib, c100, "a", -13, 0.4, 1);
  const auto l2 = make_log(lib, c200, "b", -16, 0.8, 2);
  const auto l3 = make_log(lib, c100, "c", -22, 1.6, 3);
  const auto l4 = make_log(lib, c100, "d", -19, 1.2, 4);
  std::vector<fit::CutTrace> tr;
  for (const auto& l : {l1, l2, l3}) {
    auto t = fit::load_traces(l, prior, test::knives());
    tr.insert(tr.end(), t.begin(), t.end());
  }
  ASSERT_EQ(tr.size(), 3U);
  EXPECT_NEAR(tr[1].dt_s, 0.004, 1e-4);
  fit::FitSpec spec;  // r_j_m2, e_pa, mu free, started from the prior
  const auto r = fit::fit_food(prior, test::knives(), tr, spec);
  EXPECT_TRUE(r.converged) << r.report;
  ASSERT_EQ(r.params.size(), 3U);
  EXPECT_NEAR(r.fitted.r_j_m2 / truth.r_j_m2, 1.0, 0.10);
  EXPECT_NEAR(r.fitted.e_pa / truth.e_pa, 1.0, 0.20);
  EXPECT_NEAR(r.fitted.mu / truth.mu, 1.0, 0.15);
  for (std::size_t i = 0; i < tr.size(); ++i) EXPECT_LT(r.rms_fit_n[i], 0.8 * r.rms_prior_n[i]);
  for (const auto& t : fit::load_traces(l4, prior, test::knives())) {
    EXPECT_LT(fit::rms_residual(r.fitted, test::knives(), t, spec),
              0.8 * fit::rms_residual(prior, test::knives(), t, spec));
  }
  // The untouched parameters stay the prior's.
  EXPECT_DOUBLE_EQ(r.fitted.sigma_y_pa, prior.sigma_y_pa);
  EXPECT_DOUBLE_EQ(r.fitted.skin_r_j_m2, prior.skin_r_j_m2);
}

TEST(FoodFit, RefusesUnknownUnusableAndRepeatedParametersByName) {
  const sim::FoodParams& prior = test::foods().get("cucumber");
  fit::FitSpec s;
  s.free = {"colour"};
  try {
    s.validate(prior);
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_THAT(e.what(), HasSubstr("cannot fit 'colour': the fittable parameters are r_j_m2"));
  }
  s.free = {"skin_e_pa"};  // cucumber's is 0 (the flesh's)
  try {
    s.validate(prior);
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_THAT(e.what(), HasSubstr("template's value is 0"));
  }
  s.free = {"mu", "mu"};
  EXPECT_THROW(s.validate(prior), UsageError);
  s.free = {};
  EXPECT_THROW(s.validate(prior), UsageError);
}

TEST(FoodFit, TheEntryItWritesIsAFoodTheLibraryAccepts) {
  for (const std::string id : {"cucumber", "baguette", "tofu", "lemon"}) {
    const sim::FoodParams& f = test::foods().get(id);
    const auto lib =
        sim::FoodLibrary::parse(fit::food_toml(f, id + "_copy", {{"mu", "fitted"}}), "copy.toml");
    const auto& g = lib.get(id + "_copy");
    EXPECT_EQ(g.label, f.label);
    EXPECT_DOUBLE_EQ(g.r_j_m2, f.r_j_m2) << id;
    EXPECT_DOUBLE_EQ(g.mu, f.mu) << id;
    EXPECT_DOUBLE_EQ(g.cut_height_m(), f.cut_height_m()) << id;
    EXPECT_EQ(g.foam.has_value(), f.foam.has_value()) << id;
    EXPECT_EQ(g.sources.at("mu"), "fitted");
  }
}

TEST(FoodFit, ALogWithoutACutIsRefused) {
  const std::string p = tmp("air.csv");
  {
    log::Metadata m{{"knife", "fruit"}};
    log::add_standard_metadata(m);
    log::SessionLogWriter w(p, m);
    log::LogRecord r;
    for (int i = 0; i < 50; ++i) {
      r.t_s = i * 0.01;
      r.tcp_pose[2] = 0.3;  // far above the food
      r.phase = common::Phase::kApproach;
      w.write(r);
    }
    w.close();
  }
  try {
    (void)fit::load_traces(p, test::foods().get("cucumber"), test::knives());
    FAIL();
  } catch (const InsufficientDataError& e) {  // well formed, but nothing to fit: exit 1
    EXPECT_THAT(e.what(), HasSubstr("no slice to fit"));
  }
}
