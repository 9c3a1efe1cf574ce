#include "robocut/rt/spsc_ring.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <thread>

using robocut::rt::OnFull;
using robocut::rt::SpscRing;

namespace {

/// A record whose payload can be checked for tearing.
struct Rec {
  std::uint64_t seq;
  std::uint64_t payload[6];
  std::uint64_t check;
};

Rec make(std::uint64_t seq) {
  Rec r{};
  r.seq = seq;
  std::uint64_t c = seq * 0x9E3779B97F4A7C15ULL;
  for (auto& p : r.payload) {
    c = c * 6364136223846793005ULL + 1442695040888963407ULL;
    p = c;
  }
  r.check = seq;
  for (auto p : r.payload) r.check ^= p;
  return r;
}

bool intact(const Rec& r) {
  std::uint64_t c = r.seq;
  for (auto p : r.payload) c ^= p;
  return c == r.check && make(r.seq).payload[0] == r.payload[0];
}

}  // namespace

TEST(SpscRing, KeepsOrderAndRejectsWhenFull) {
  SpscRing<int> q(3);
  EXPECT_TRUE(q.try_push(1));
  EXPECT_TRUE(q.try_push(2));
  EXPECT_TRUE(q.try_push(3));
  EXPECT_FALSE(q.try_push(4));
  EXPECT_EQ(q.dropped(), 1U);
  int v = 0;
  EXPECT_TRUE(q.try_pop(v));
  EXPECT_EQ(v, 1);
  EXPECT_TRUE(q.try_push(5));
  for (int want : {2, 3, 5}) {
    ASSERT_TRUE(q.try_pop(v));
    EXPECT_EQ(v, want);
  }
  EXPECT_FALSE(q.try_pop(v));
  EXPECT_TRUE(q.empty());
}

TEST(SpscRing, OverwriteOldestKeepsTheNewestRecords) {
  SpscRing<int> q(3, OnFull::kOverwriteOldest);
  for (int i = 1; i <= 7; ++i) EXPECT_TRUE(q.try_push(i));
  EXPECT_EQ(q.overwritten(), 4U);
  EXPECT_EQ(q.dropped(), 0U);
  int v = 0;
  for (int want : {5, 6, 7}) {
    ASSERT_TRUE(q.try_pop(v));
    EXPECT_EQ(v, want);
  }
  EXPECT_FALSE(q.try_pop(v));
}

TEST(SpscRing, WrapsManyTimesWithoutLosingOrder) {
  SpscRing<std::uint32_t> q(5);
  std::uint32_t next_in = 0, next_out = 0;
  std::mt19937 rng(42);
  for (int round = 0; round < 10000; ++round) {
    const int n = static_cast<int>(rng() % 6);
    for (int i = 0; i < n; ++i) {
      if (q.try_push(next_in)) ++next_in;
    }
    const int m = static_cast<int>(rng() % 6);
    std::uint32_t v;
    for (int i = 0; i < m && q.try_pop(v); ++i) EXPECT_EQ(v, next_out++);
  }
  EXPECT_EQ(q.pushed(), next_in);
}

// Two threads, reject policy: nothing is lost while the consumer keeps up (the producer retries
// on full), order is kept and no record is torn.
TEST(SpscRingStress, TwoThreadsRejectPolicyLosesNothingAndKeepsOrder) {
  constexpr std::uint64_t kN = 300000;
  SpscRing<Rec> q(64);
  std::thread prod([&] {
    for (std::uint64_t i = 0; i < kN;) {
      if (q.try_push(make(i))) ++i;
    }
  });
  std::uint64_t expect = 0;
  std::uint64_t torn = 0;
  Rec r;
  while (expect < kN) {
    if (q.try_pop(r)) {
      if (!intact(r)) ++torn;
      ASSERT_EQ(r.seq, expect);
      ++expect;
    }
  }
  prod.join();
  EXPECT_EQ(torn, 0U);
  EXPECT_EQ(q.pushed(), kN);
}

// Two threads, overwrite policy: what the consumer sees is strictly increasing, never torn, and
// every push is either read or counted as overwritten.
TEST(SpscRingStress, TwoThreadsOverwritePolicyAccountsForEveryRecord) {
  constexpr std::uint64_t kN = 300000;
  SpscRing<Rec> q(16, OnFull::kOverwriteOldest);
  std::atomic<bool> done{false};
  std::thread prod([&] {
    for (std::uint64_t i = 0; i < kN; ++i) q.try_push(make(i));
    done = true;
  });
  std::uint64_t got = 0, torn = 0;
  std::int64_t last = -1;
  Rec r;
  for (;;) {
    const bool finished = done.load();
    while (q.try_pop(r)) {
      if (!intact(r)) ++torn;
      EXPECT_GT(static_cast<std::int64_t>(r.seq), last);
      last = static_cast<std::int64_t>(r.seq);
      ++got;
    }
    if (finished) break;
  }
  prod.join();
  while (q.try_pop(r)) ++got;
  EXPECT_EQ(torn, 0U);
  EXPECT_EQ(got + q.overwritten(), kN);
  EXPECT_EQ(last, static_cast<std::int64_t>(kN - 1));
}
