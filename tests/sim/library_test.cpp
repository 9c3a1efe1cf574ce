#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>

#include "robocut/common/error.hpp"
#include "sim_fixture.hpp"

using namespace robocut::sim;
using ::testing::HasSubstr;

TEST(FoodLibrary, ShipsTheTenPaperFoodsAndAtLeastFourMore) {
  const auto& lib = robocut::test::foods();
  for (const auto& f : {"cucumber", "tofu", "butter", "cheese", "sausage", "baguette", "potato",
                        "lemon", "carrot", "sweet_potato"}) {
    EXPECT_TRUE(lib.has(f)) << f;
  }
  EXPECT_GE(lib.ids().size(), 14U);
}

TEST(FoodLibrary, EveryMaterialValueNamesItsSource) {
  const auto& lib = robocut::test::foods();
  for (const auto& id : lib.ids()) {
    const auto& f = lib.get(id);
    for (const char* key : {"e_pa", "r_j_m2", "mu", "sigma_y_pa"}) {
      EXPECT_EQ(f.sources.count(key), 1U) << id << " has no source for " << key;
    }
    if (f.skin_r_j_m2 > 0) {
      EXPECT_EQ(f.sources.count("skin_r_j_m2"), 1U) << id;
    }
  }
}

TEST(FoodLibrary, RejectsBadFilesNamingLineAndKey) {
  auto err = [](const std::string& text) {
    try {
      FoodLibrary::parse(text, "f.toml");
    } catch (const robocut::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_THAT(err("[food.Potato]\nlabel = \"fruit\"\ndiameter_m = 0.05\n"),
              HasSubstr("lower case"));
  EXPECT_THAT(err("[food.x]\nlabel = \"spoon\"\ndiameter_m = 0.05\n"),
              HasSubstr("f.toml:2: food.x.label = \"spoon\": must be one of"));
  EXPECT_THAT(err("[food.x]\nlabel = \"fruit\"\ndiameter_m = 0.05\nmuu = 1\n"),
              HasSubstr("f.toml:4: unknown key 'food.x.muu'"));
  EXPECT_THAT(err("[food.x]\nlabel = \"fruit\"\ndiameter_m = -0.05\n"), HasSubstr("must be in"));
  EXPECT_THAT(err("[food.x]\nlabel = \"fruit\"\n"), HasSubstr("diameter_m is required"));
  EXPECT_THAT(
      err("[food.x]\nlabel = \"fruit\"\ndiameter_m = 0.05\n[food.x.sources]\nmass = \"x\"\n"),
      HasSubstr("names no parameter"));
  EXPECT_THAT(err("nothing = 1\n"), HasSubstr("no [food.<id>] tables"));
}

TEST(FoodLibrary, UnknownFoodIsAUsageErrorListingKnownOnes) {
  try {
    (void)robocut::test::foods().get("durian");
    FAIL();
  } catch (const robocut::UsageError& e) {
    EXPECT_THAT(e.what(), HasSubstr("durian"));
    EXPECT_THAT(e.what(), HasSubstr("cucumber"));
  }
}

TEST(KnifeLibrary, LoadsBothKnivesAndRejectsAMissingOne) {
  const auto& k = robocut::test::knives();
  EXPECT_FALSE(k.get(KnifeId::kFruit).kerf_removal);
  EXPECT_TRUE(k.get(KnifeId::kSerrated).kerf_removal);
  EXPECT_THROW(KnifeLibrary::parse("[knife.fruit]\n", "k.toml"), robocut::ConfigError);
  EXPECT_THROW(parse_knife("cleaver"), robocut::UsageError);
}
