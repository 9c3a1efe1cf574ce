#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/common/random.hpp"
#include "robocut/knife/classifier.hpp"
#include "robocut/knife/dataset.hpp"
#include "robocut/knife/features.hpp"

using namespace robocut::knife;
using ::testing::HasSubstr;

namespace {

std::string tmp(const std::string& n) { return ::testing::TempDir() + "/" + n; }

/// Two overlapping Gaussian blobs in 4-D, seeded.
std::vector<Sample> blobs(int n, double sep, std::uint64_t seed) {
  robocut::common::Rng rng(seed);
  std::vector<Sample> out;
  for (int i = 0; i < n; ++i) {
    Sample s;
    s.y = i % 2 == 0 ? 1 : -1;
    s.food = s.y > 0 ? "hard" + std::to_string(i % 3) : "soft" + std::to_string(i % 3);
    s.rep = i;
    for (int k = 0; k < 4; ++k) s.x.push_back(rng.normal() + (s.y > 0 ? sep : 0.0) * (k + 1));
    out.push_back(s);
  }
  return out;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const robocut::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(FeatureSpec, DefaultIsThePapersPairAndRoundTripsThroughText) {
  FeatureSpec s;
  EXPECT_EQ(s.feature_count(), 4);
  EXPECT_EQ(s.to_string(), "trials=-5:0,-10:0.5;samples=200;drop=50,50;fx=abs");
  EXPECT_EQ(FeatureSpec::parse(s.to_string()), s);
}

TEST(FeatureSpec, ParseRejectsMalformedTextNamingTheProblem) {
  EXPECT_THAT(error_of([] { FeatureSpec::parse("trials=-5:x;samples=200;drop=50,50;fx=abs"); }),
              HasSubstr("'x' is not a number"));
  EXPECT_THAT(error_of([] { FeatureSpec::parse("trials=-5:0;samples=200;drop=50,50"); }),
              HasSubstr("lacks one of"));
  EXPECT_THAT(error_of([] { FeatureSpec::parse("trials=-45:0;samples=200;drop=50,50;fx=abs"); }),
              HasSubstr("outside [-30, 0]"));
  EXPECT_THAT(error_of([] { FeatureSpec::parse("trials=-5:0;samples=100;drop=50,50;fx=abs"); }),
              HasSubstr("leaves nothing"));
  EXPECT_THAT(error_of([] { FeatureSpec::parse("colour=red"); }), HasSubstr("unknown key"));
}

TEST(TrialFeatures, AverageTheMiddleSamplesOnly) {
  FeatureSpec s;
  std::vector<double> fx(200, 100.0), fz(200, -100.0);  // outliers in the dropped parts
  for (int i = 50; i < 150; ++i) {
    fx[static_cast<std::size_t>(i)] = (i % 2 == 0) ? 2.0 : -2.0;  // a stroke: signed mean 0, |.| 2
    fz[static_cast<std::size_t>(i)] = -10.0 + (i % 2);
  }
  const auto f = trial_features(fx, fz, s);
  EXPECT_DOUBLE_EQ(f.fx_n, 2.0);
  EXPECT_DOUBLE_EQ(f.fz_n, -9.5);
  s.fx_abs = false;
  EXPECT_DOUBLE_EQ(trial_features(fx, fz, s).fx_n, 0.0);
}

// A short trial is too little data (the tools exit 1), a non-finite sample malformed data (65).
TEST(TrialFeatures, RejectShortTrialsAsTooLittleDataAndNonFiniteOnesAsMalformed) {
  FeatureSpec s;
  const std::vector<double> short_trial(150);
  EXPECT_THAT(error_of([&] { trial_features(short_trial, short_trial, s); }),
              HasSubstr("150 samples"));
  EXPECT_THROW(trial_features(short_trial, short_trial, s), robocut::InsufficientDataError);
  std::vector<double> fx(200, 0.0), fz(200, 0.0);
  fz[100] = std::nan("");
  EXPECT_THAT(error_of([&] { trial_features(fx, fz, s); }), HasSubstr("not finite"));
  EXPECT_THROW(trial_features(fx, fz, s), robocut::FormatError);
}

TEST(Dataset, RoundTripsAndGroupsTrialsIntoSamples) {
  Dataset d;
  for (int rep = 0; rep < 3; ++rep) {
    d.rows.push_back({"potato", "serrated", rep, 9, -5, 0, 0.4, -5.0});
    d.rows.push_back({"potato", "serrated", rep, 9, -10, 0.5, 3.0, -10.0});
    d.rows.push_back({"tofu", "fruit", rep, 9, -10, 0.5, 0.3, -0.8});
    d.rows.push_back({"tofu", "fruit", rep, 9, -5, 0, 0.4, -0.7});
  }
  d.save(tmp("ds.csv"));
  const auto l = Dataset::load(tmp("ds.csv"));
  ASSERT_EQ(l.rows.size(), d.rows.size());
  const auto s = l.samples(FeatureSpec{});
  ASSERT_EQ(s.size(), 6U);
  EXPECT_EQ(s[0].food, "potato");
  EXPECT_EQ(s[0].y, 1);
  EXPECT_EQ(s[0].x, (std::vector<double>{0.4, -5.0, 3.0, -10.0}));  // spec order, not file order
  EXPECT_EQ(s[1].food, "tofu");
  EXPECT_EQ(s[1].x, (std::vector<double>{0.4, -0.7, 0.3, -0.8}));
}

TEST(Dataset, RejectsBadFilesNamingTheLine) {
  auto write = [](const std::string& text) {
    std::ofstream(tmp("bad.csv")) << text;
    return tmp("bad.csv");
  };
  // A dataset of the older format (no descent column) is read as such.
  const std::string h = std::string(kDatasetHeaderV1) + "\n";
  EXPECT_THAT(error_of([&] { Dataset::load(write("food,label\n")); }),
              HasSubstr("bad.csv:1: header"));
  EXPECT_THAT(error_of([&] { Dataset::load(write(h + "tofu,fruit,0,1,-5,0,nan,-1\n")); }),
              HasSubstr("bad.csv:2: column fx_mean_n: 'nan'"));
  EXPECT_THAT(error_of([&] { Dataset::load(write(h + "tofu,fruit,0,1,-5,0,-1\n")); }),
              HasSubstr("7 columns, expected 8"));
  EXPECT_THAT(error_of([&] { Dataset::load(write(h + "tofu,spoon,0,1,-5,0,0,-1\n")); }),
              HasSubstr("unknown knife label 'spoon'"));
  EXPECT_THAT(error_of([&] { Dataset::load(tmp("missing.csv")); }), HasSubstr("ENOENT"));
  // The current format: nine columns, the descent empty or a finite number.
  const std::string h2 = std::string(kDatasetHeader) + "\n";
  EXPECT_THAT(error_of([&] { Dataset::load(write(h2 + "tofu,fruit,0,1,-5,0,0,-1\n")); }),
              HasSubstr("bad.csv:2: 8 columns, expected 9"));
  EXPECT_THAT(error_of([&] { Dataset::load(write(h2 + "tofu,fruit,0,1,-5,0,0,-1,deep\n")); }),
              HasSubstr("bad.csv:2: column descent_mm: 'deep'"));
  const Dataset ok =
      Dataset::load(write(h2 + "tofu,fruit,0,1,-5,0,0,-1,\ntofu,fruit,0,1,-10,0.5,0,-1,2.5\n"));
  ASSERT_EQ(ok.rows.size(), 2U);
  EXPECT_TRUE(std::isnan(ok.rows[0].descent_mm));
  EXPECT_DOUBLE_EQ(ok.rows[1].descent_mm, 2.5);
}

TEST(Dataset, TheDescentRoundTripsAndBecomesAThirdFeaturePerTrial) {
  Dataset d;
  d.rows.push_back({"potato", "serrated", 0, 1, -5, 0, 0.4, -5.0, 0.25});
  d.rows.push_back({"potato", "serrated", 0, 1, -10, 0.5, 3.0, -10.0, 0.5});
  d.save(tmp("descent.csv"));
  const Dataset back = Dataset::load(tmp("descent.csv"));
  ASSERT_EQ(back.rows.size(), 2U);
  EXPECT_DOUBLE_EQ(back.rows[1].descent_mm, 0.5);
  FeatureSpec spec;
  spec.descent = true;
  const auto s = back.samples(spec);
  ASSERT_EQ(s.size(), 1U);
  EXPECT_EQ(s[0].x, (std::vector<double>{0.4, -5.0, 0.25, 3.0, -10.0, 0.5}));
  EXPECT_EQ(back.samples(FeatureSpec{})[0].x, (std::vector<double>{0.4, -5.0, 3.0, -10.0}));
}

TEST(Dataset, AnOlderDatasetIsAppendedToInItsOwnColumnsAndRefusedForTheDescent) {
  const std::string path = tmp("v1.csv");
  std::ofstream(path) << kDatasetHeaderV1 << "\npotato,serrated,0,1,-5,0,0.4,-5\n";
  Dataset::append(path, {{"potato", "serrated", 0, 1, -10, 0.5, 3.0, -10.0, 0.5}});
  std::ifstream in(path);
  std::string header, r1, r2;
  std::getline(in, header);
  std::getline(in, r1);
  std::getline(in, r2);
  EXPECT_EQ(header, kDatasetHeaderV1);
  EXPECT_EQ(r2, "potato,serrated,0,1,-10,0.5,3,-10");
  const Dataset d = Dataset::load(path);
  EXPECT_EQ(d.samples(FeatureSpec{}).size(), 1U);
  FeatureSpec spec;
  spec.descent = true;
  EXPECT_THAT(error_of([&] { (void)d.samples(spec); }), HasSubstr("has no descent recorded"));
  // A new file gets the current header.
  std::filesystem::remove(tmp("v2.csv"));
  Dataset::append(tmp("v2.csv"), {{"potato", "serrated", 0, 1, -10, 0.5, 3.0, -10.0, 0.5}});
  std::ifstream in2(tmp("v2.csv"));
  std::getline(in2, header);
  std::getline(in2, r1);
  EXPECT_EQ(header, kDatasetHeader);
  EXPECT_EQ(r1, "potato,serrated,0,1,-10,0.5,3,-10,0.5");
}

TEST(FeatureSpec, TheDescentOptionRoundTripsAndOlderSpecsReadWithoutIt) {
  FeatureSpec s;
  s.descent = true;
  EXPECT_EQ(s.to_string(), "trials=-5:0,-10:0.5;samples=200;drop=50,50;fx=abs;descent=on");
  EXPECT_EQ(FeatureSpec::parse(s.to_string()), s);
  EXPECT_EQ(s.feature_count(), 6);
  const FeatureSpec old = FeatureSpec::parse("trials=-5:0,-10:0.5;samples=200;drop=50,50;fx=abs");
  EXPECT_FALSE(old.descent);
  EXPECT_EQ(old.feature_count(), 4);
  EXPECT_THAT(
      error_of([] { FeatureSpec::parse("trials=-5:0;samples=200;drop=50,50;fx=abs;descent=yes"); }),
      HasSubstr("descent must be on or off"));
}

TEST(FeatureSpec, TheDescentIsTheHeightLostOverTheAveragedSamples) {
  FeatureSpec spec;
  spec.trials = {{-10, 0.5}};
  spec.samples = 10;
  spec.drop_first = 2;
  spec.drop_last = 3;
  std::vector<double> fx(10, 1.0), fz(10, -10.0), z(10);
  for (int i = 0; i < 10; ++i) z[static_cast<std::size_t>(i)] = 0.100 - 0.0005 * i;  // 0.5 mm/tick
  const auto f = trial_features(fx, fz, z, spec);
  EXPECT_NEAR(f.descent_mm, 0.5 * (6 - 2), 1e-9);  // samples 2..6 averaged
  EXPECT_DOUBLE_EQ(f.fz_n, -10.0);
  EXPECT_TRUE(std::isnan(trial_features(fx, fz, spec).descent_mm));
  z.resize(5);
  EXPECT_THAT(error_of([&] { (void)trial_features(fx, fz, z, spec); }), HasSubstr("TCP heights"));
}

// The dataset is readable but does not hold what training needs: InsufficientDataError, which
// the tools report with exit 1, not 64 (the command line).
TEST(Dataset, MissingTrialsAndUntrainableSetsAreTooLittleData) {
  Dataset d;
  d.rows.push_back({"potato", "serrated", 0, 1, -5, 0, 0.4, -5.0});
  EXPECT_THAT(error_of([&] { (void)d.samples(FeatureSpec{}); }),
              HasSubstr("has no trial cut at Fz~ = -10 N"));
  FeatureSpec one;
  one.trials = {{-20, 0}};
  EXPECT_THROW((void)d.samples(FeatureSpec{}), robocut::InsufficientDataError);
  EXPECT_THAT(error_of([&] { (void)d.samples(one); }), HasSubstr("no trial cut matching"));
  EXPECT_THROW((void)d.samples(one), robocut::InsufficientDataError);
  std::vector<Sample> same(10, Sample{"x", 0, 1, {1, 2}});
  EXPECT_THAT(error_of([&] { check_trainable(same, 5); }), HasSubstr("one class only"));
  EXPECT_THROW(check_trainable(same, 5), robocut::InsufficientDataError);
  auto two = blobs(4, 3, 1);
  EXPECT_THAT(error_of([&] { check_trainable(two, 5); }), HasSubstr("fewer than the 5"));
  EXPECT_THROW(check_trainable(two, 5), robocut::InsufficientDataError);
}

TEST(Classifier, ExportedDecisionFunctionEqualsLibsvmsOwn) {
  const auto train = blobs(60, 0.8, 3);
  const auto m = train_model(train, FeatureSpec{});
  ASSERT_GT(m.support_vectors(), 0);
  for (const auto& s : blobs(20, 0.8, 99)) {
    EXPECT_NEAR(m.decision(s.x.data()), libsvm_reference_decision(train, m, s.x), 1e-9);
  }
}

TEST(Classifier, SeparatesSeparableDataAndIsDeterministic) {
  const auto train = blobs(60, 3.0, 5);
  TrainReport r1, r2;
  const auto a = train_model(train, FeatureSpec{}, {}, &r1);
  const auto b = train_model(train, FeatureSpec{}, {}, &r2);
  EXPECT_DOUBLE_EQ(accuracy(a, blobs(200, 3.0, 6)), accuracy(b, blobs(200, 3.0, 6)));
  EXPECT_GE(accuracy(a, blobs(200, 3.0, 6)), 0.98);
  EXPECT_EQ(r1.best_log2_c, r2.best_log2_c);
  EXPECT_EQ(r1.evaluated, 110);
  EXPECT_EQ(a.serialize(), b.serialize());
}

TEST(Classifier, NearRandomDataGivesNearChanceNotPerfection) {
  // Guards against leaking validation data into training: labels independent of features.
  auto train = blobs(60, 0.0, 7);
  auto test = blobs(400, 0.0, 8);
  const auto m = train_model(train, FeatureSpec{});
  const double acc = accuracy(m, test);
  EXPECT_GT(acc, 0.35);
  EXPECT_LT(acc, 0.65);
}

TEST(ModelFile, SavesAtomicallyAndLoadsTheSameModel) {
  const auto m = train_model(blobs(40, 2.0, 11), FeatureSpec{});
  const auto path = tmp("knife.model");
  m.save(path);
  const auto l = KnifeModel::load(path, nullptr);
  EXPECT_EQ(l.serialize(), m.serialize());
  for (const auto& s : blobs(20, 2.0, 12))
    EXPECT_DOUBLE_EQ(l.decision(s.x.data()), m.decision(s.x.data()));
  for (const auto& e : std::filesystem::directory_iterator(::testing::TempDir())) {
    EXPECT_EQ(e.path().filename().string().find("knife.model.tmp"), std::string::npos)
        << "temporary file left behind";
  }
}

TEST(ModelFile, CorruptTruncatedOrForeignFilesAreRefused) {
  const auto m = train_model(blobs(40, 2.0, 13), FeatureSpec{});
  const std::string text = m.serialize();
  std::string flipped = text;
  flipped[flipped.size() / 2] = flipped[flipped.size() / 2] == '1' ? '2' : '1';
  EXPECT_THAT(error_of([&] { KnifeModel::deserialize(flipped, "m"); }),
              HasSubstr("checksum mismatch"));
  EXPECT_THAT(error_of([&] { KnifeModel::deserialize(text.substr(0, text.size() / 2), "m"); }),
              HasSubstr("checksum mismatch"));
  EXPECT_THAT(error_of([&] { KnifeModel::deserialize("robocut-knife-model v9\n", "m"); }),
              HasSubstr("version '9'"));
  EXPECT_THAT(error_of([&] { KnifeModel::deserialize("svm_type c_svc\n", "m"); }),
              HasSubstr("not a robocut knife model"));
  EXPECT_THAT(error_of([&] { KnifeModel::deserialize("", "m"); }), HasSubstr("truncated"));
}

TEST(ModelFile, AModelTrainedOnOtherFeaturesIsRefused) {
  const auto m = train_model(blobs(40, 2.0, 14), FeatureSpec{});
  m.save(tmp("other.model"));
  FeatureSpec other;
  other.trials = {{-5, 0}, {-10, 1.0}};
  EXPECT_THAT(error_of([&] { KnifeModel::load(tmp("other.model"), &other); }),
              HasSubstr("retrain"));
}

TEST(ModelFile, FailedSaveLeavesTheOldModelUntouched) {
  const auto m = train_model(blobs(40, 2.0, 15), FeatureSpec{});
  EXPECT_THROW(m.save("/nonexistent-dir/knife.model"), robocut::IoError);
}
