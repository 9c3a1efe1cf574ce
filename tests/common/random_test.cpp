#include "robocut/common/random.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

using robocut::common::NormalTable;
using robocut::common::Rng;

namespace {

// The generator's contract as first written: five 12-bit table indices per 64-bit draw, low bits
// first, the rest of a draw discarded when a call ends.
std::vector<double> five_per_draw(Rng& rng, int n) {
  const NormalTable& t = NormalTable::get();
  std::vector<double> out;
  while (n > 0) {
    std::uint64_t r = rng.next_u64();
    for (int k = 0; k < 5 && n > 0; ++k, --n, r >>= NormalTable::kBits) out.push_back(t[r]);
  }
  return out;
}

}  // namespace

TEST(TableNormals, GiveFivePerDrawInOrderWhateverTheCountAndPairedStores) {
  Rng a(42), b(42);
  for (int n = 1; n <= 13; ++n) {
    for (int call = 0; call < 3; ++call) {
      std::vector<double> got(static_cast<std::size_t>(n) + 1, -99.0);
      a.table_normals(got.data(), n);
      const auto want = five_per_draw(b, n);
      for (int i = 0; i < n; ++i)
        EXPECT_EQ(std::memcmp(&got[i], &want[i], sizeof(double)), 0) << "n " << n << " i " << i;
      EXPECT_EQ(got[n], -99.0) << "n " << n << ": written past the end";
    }
  }
  EXPECT_EQ(a.next_u64(), b.next_u64()) << "the same number of draws";
}

TEST(TableNormals, HaveUnitVarianceAndZeroMean) {
  Rng rng(7);
  double s = 0, s2 = 0;
  constexpr int kN = 600000;
  std::vector<double> v(6);
  for (int i = 0; i < kN / 6; ++i) {
    rng.table_normals(v.data(), 6);
    for (double x : v) {
      s += x;
      s2 += x * x;
    }
  }
  EXPECT_NEAR(s / kN, 0.0, 0.01);
  EXPECT_NEAR(s2 / kN, 1.0, 0.01);
}
