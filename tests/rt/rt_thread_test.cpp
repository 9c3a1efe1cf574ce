#include "robocut/rt/rt_thread.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>

#include <atomic>
#include <fstream>
#include <thread>

#include "robocut/common/error.hpp"
#include "robocut/rt/cpu_latency.hpp"

using namespace robocut::rt;

TEST(RtThread, ParsesPolicyNamesAndRejectsOthers) {
  EXPECT_EQ(parse_rt_policy("enforce"), RtPolicy::kEnforce);
  EXPECT_EQ(parse_rt_policy("best_effort"), RtPolicy::kBestEffort);
  EXPECT_THROW(parse_rt_policy("sometimes"), robocut::UsageError);
}

TEST(RtThread, RunsBodyWithRequestedNameAndReportsWhatItGot) {
  RtThreadSpec spec;
  spec.name = "rc-test-thread";
  spec.priority = 10;
  spec.lock_memory = false;
  spec.policy = RtPolicy::kBestEffort;
  std::atomic<int> policy{-1};
  char name[16] = {};
  RtSetupReport rep;
  auto th = start_rt_thread(
      spec,
      [&] {
        int pol = 0;
        sched_param sp{};
        pthread_getschedparam(pthread_self(), &pol, &sp);
        policy = pol;
        pthread_getname_np(pthread_self(), name, sizeof name);
      },
      &rep);
  th.join();
  EXPECT_STREQ(name, "rc-test-thread");
  // Root (as here and in CI) gets SCHED_FIFO; an unprivileged run reports why not.
  if (rep.fifo) {
    EXPECT_EQ(policy.load(), SCHED_FIFO);
    EXPECT_TRUE(rep.warnings.empty());
  } else {
    EXPECT_NE(rep.warnings.find("SCHED_FIFO"), std::string::npos);
  }
}

TEST(RtThread, EnforcePolicyFailsWithTheReasonWhenRealTimeCannotBeHad) {
  RtThreadSpec spec;
  spec.name = "rc-enforce";
  spec.cpu = 4096;  // no such CPU: pinning must fail on any machine
  spec.lock_memory = false;
  spec.priority = 0;
  spec.policy = RtPolicy::kEnforce;
  bool ran = false;
  try {
    auto th = start_rt_thread(spec, [&] { ran = true; });
    th.join();
    FAIL() << "expected RealtimeError";
  } catch (const robocut::RealtimeError& e) {
    EXPECT_NE(std::string(e.what()).find("CPU 4096"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("best_effort"), std::string::npos);
  }
  EXPECT_FALSE(ran);
}

TEST(RtThread, BestEffortPolicyRunsAnywayAndWarns) {
  RtThreadSpec spec;
  spec.cpu = 4096;
  spec.lock_memory = false;
  spec.priority = 0;
  spec.policy = RtPolicy::kBestEffort;
  bool ran = false;
  RtSetupReport rep;
  auto th = start_rt_thread(
      spec, [&] { ran = true; }, &rep);
  th.join();
  EXPECT_TRUE(ran);
  EXPECT_FALSE(rep.pinned);
  EXPECT_NE(rep.warnings.find("CPU 4096"), std::string::npos);
}

TEST(RtThread, ThreadsStartedAfterSettingTheDefaultStackGetThatStackStdThreadIncluded) {
  // robocutd sets 1 MiB before its first thread: under mlockall each thread's whole stack is
  // locked, and glibc's default is RLIMIT_STACK (8 MiB).
  const std::size_t before = default_thread_stack();
  set_default_thread_stack(kDaemonThreadStackBytes);
  EXPECT_EQ(default_thread_stack(), kDaemonThreadStackBytes);
  std::size_t got = 0;
  std::thread([&] {
    pthread_attr_t a;
    ASSERT_EQ(pthread_getattr_np(pthread_self(), &a), 0);
    pthread_attr_getstacksize(&a, &got);
    pthread_attr_destroy(&a);
  }).join();
  EXPECT_EQ(got, kDaemonThreadStackBytes);
  // A size glibc refuses is an error naming it, not a silent default.
  EXPECT_THROW(set_default_thread_stack(1), robocut::RealtimeError);
  // Put back what the other tests of this binary had (glibc's default: RLIMIT_STACK).
  rlimit rl{};
  getrlimit(RLIMIT_STACK, &rl);
  set_default_thread_stack(before != 0                    ? before
                           : rl.rlim_cur != RLIM_INFINITY ? rl.rlim_cur
                                                          : 8 * 1024 * 1024);
}

TEST(CpuLatencyHold, WritesTheBoundAsABinaryIntegerAndKeepsTheFileOpen) {
  const std::string path = ::testing::TempDir() + "/cpu_dma_latency_stand_in";
  { std::ofstream(path, std::ios::trunc); }
  {
    CpuLatencyHold h(0, path);
    ASSERT_TRUE(h.held()) << h.error();
    EXPECT_EQ(h.value_us(), 0);
    std::ifstream in(path, std::ios::binary);
    std::int32_t v = -1;
    in.read(reinterpret_cast<char*>(&v), sizeof v);  // NOLINT
    EXPECT_EQ(in.gcount(), 4);
    EXPECT_EQ(v, 0);
  }
  CpuLatencyHold h7(7, path);
  ASSERT_TRUE(h7.held());
  std::ifstream in(path, std::ios::binary);
  std::int32_t v = -1;
  in.read(reinterpret_cast<char*>(&v), sizeof v);  // NOLINT
  EXPECT_EQ(v, 7);
}

TEST(CpuLatencyHold, AFileThatCannotBeOpenedIsReportedWithItsNameAndTheReason) {
  CpuLatencyHold h(0, "/nonexistent-dir/cpu_dma_latency");
  EXPECT_FALSE(h.held());
  EXPECT_THAT(h.error(), ::testing::HasSubstr("/nonexistent-dir/cpu_dma_latency"));
  EXPECT_THAT(h.error(), ::testing::HasSubstr("No such file"));
}
