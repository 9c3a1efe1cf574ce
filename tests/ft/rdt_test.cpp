#include "robocut/ft/rdt.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "robocut/ft/sequence.hpp"
#include "robocut/ft/status.hpp"

using namespace robocut::ft;

TEST(RdtCodec, RequestGoldenBytes) {
  std::uint8_t b[8];
  rdt::encode_request({rdt::kStartRealtime, 0}, b);
  EXPECT_EQ(std::vector<std::uint8_t>(b, b + 8),
            (std::vector<std::uint8_t>{0x12, 0x34, 0x00, 0x02, 0, 0, 0, 0}));
  rdt::encode_request({rdt::kStartBuffered, 70000},
                      b);  // all four count bytes (a public bug wrote two)
  EXPECT_EQ(std::vector<std::uint8_t>(b, b + 8),
            (std::vector<std::uint8_t>{0x12, 0x34, 0x00, 0x03, 0x00, 0x01, 0x11, 0x70}));
  rdt::encode_request({rdt::kSetSoftwareBias, 0}, b);
  EXPECT_EQ(b[3], 0x42);  // hexadecimal 0x0042, not decimal 42
}

TEST(RdtCodec, DecodesNormalAndExtendedRequestsAndRejectsOthers) {
  const std::uint8_t ext[14] = {0x12, 0x34, 0x80, 0x02, 0,    0,    0,
                                0,    0xE0, 0x00, 0x05, 0x80, 0x6E, 0x5A};
  rdt::Request r;
  ASSERT_EQ(rdt::decode_request(ext, 14, r), rdt::RequestError::kNone);
  EXPECT_EQ(r.command, rdt::kStartRealtime);
  const std::uint8_t bad[8] = {0x43, 0x21, 0, 2, 0, 0, 0, 0};
  EXPECT_EQ(rdt::decode_request(bad, 8, r), rdt::RequestError::kWrongHeader);
  EXPECT_EQ(rdt::decode_request(bad, 7, r), rdt::RequestError::kWrongLength);
}

TEST(RdtCodec, RecordGoldenBytesRoundTrip) {
  rdt::Record r;
  r.rdt_sequence = 1;
  r.ft_sequence = 0x01020304;
  r.status = 0x80020000;
  r.counts[0] = -1;
  r.counts[2] = -5000000;  // -5 N at 1e6 counts/N
  std::uint8_t b[36];
  rdt::encode_record(r, b);
  const std::vector<std::uint8_t> head(b, b + 16);
  EXPECT_EQ(head, (std::vector<std::uint8_t>{0, 0, 0, 1, 1, 2, 3, 4, 0x80, 0x02, 0, 0, 0xFF, 0xFF,
                                             0xFF, 0xFF}));
  EXPECT_EQ(std::vector<std::uint8_t>(b + 20, b + 24),
            (std::vector<std::uint8_t>{0xFF, 0xB3, 0xB4, 0xC0}));
  rdt::Record d;
  rdt::decode_record(b, d);
  EXPECT_EQ(d.ft_sequence, r.ft_sequence);
  EXPECT_EQ(d.counts[2], -5000000);
  EXPECT_EQ(d.counts[0], -1);
}

TEST(RdtCodec, DatagramsHoldSeveralRecordsAndPartialOnesAreRejectedWhole) {
  std::vector<std::uint8_t> buf(36 * 3);
  for (int i = 0; i < 3; ++i) {
    rdt::Record r;
    r.rdt_sequence = static_cast<std::uint32_t>(i + 1);
    rdt::encode_record(r, buf.data() + 36 * i);
  }
  rdt::Record out[4];
  rdt::DatagramError e;
  EXPECT_EQ(rdt::decode_datagram(buf.data(), buf.size(), out, 4, e), 3);
  EXPECT_EQ(e, rdt::DatagramError::kNone);
  EXPECT_EQ(out[2].rdt_sequence, 3U);
  EXPECT_EQ(rdt::decode_datagram(buf.data(), 35, out, 4, e), 0);
  EXPECT_EQ(e, rdt::DatagramError::kPartialRecord);
  EXPECT_EQ(rdt::decode_datagram(buf.data(), 0, out, 4, e), 0);
  EXPECT_EQ(e, rdt::DatagramError::kEmpty);
  EXPECT_EQ(rdt::decode_datagram(buf.data(), buf.size(), out, 2, e), 0);
  EXPECT_EQ(e, rdt::DatagramError::kTooManyRecords);
}

TEST(Status, NetFtAndAxiaUseTheirOwnMaps) {
  EXPECT_TRUE(decode_status(0, DeviceFamily::kNetFt).healthy);
  const auto mon = decode_status(0x80010000, DeviceFamily::kNetFt);
  EXPECT_TRUE(mon.healthy);
  EXPECT_TRUE(mon.warning_only);
  const auto sat = decode_status(0x80020000, DeviceFamily::kNetFt);
  EXPECT_TRUE(sat.error);
  EXPECT_TRUE(sat.saturated);
  // The same word means "F/T out of range" on an Axia only through bit 30, not bit 17.
  EXPECT_FALSE(decode_status(0x80020000, DeviceFamily::kAxia).saturated);
  EXPECT_TRUE(decode_status(0xC0000000, DeviceFamily::kAxia).saturated);
  EXPECT_TRUE(decode_status(0x80000004, DeviceFamily::kAxia).error);  // broken gauge
  EXPECT_TRUE(decode_status(0x8, DeviceFamily::kAxia).healthy);       // busy is not an error
  EXPECT_NE(describe_status(0x80000004, DeviceFamily::kAxia).find("broken gauge"),
            std::string::npos);
  EXPECT_NE(describe_status(0x80020000, DeviceFamily::kNetFt).find("saturation"),
            std::string::npos);
}

TEST(SequenceTracker, CountsLossDuplicatesAndReorderingAcrossTheWrap) {
  SequenceTracker t;
  using V = SequenceTracker::Verdict;
  std::uint32_t s = 0xFFFFFFF0U;
  EXPECT_EQ(t.rt_update(s, 100), V::kNew);
  for (int i = 1; i <= 20; ++i) {
    if (i == 5 || i == 6) continue;  // two lost across ...
    EXPECT_EQ(t.rt_update(s + static_cast<std::uint32_t>(i), 100 + static_cast<std::uint32_t>(i)),
              V::kNew);
  }
  EXPECT_EQ(t.stats().lost, 2U);                 // ... the 0xFFFFFFFF -> 0 wrap
  EXPECT_EQ(t.rt_update(s + 5, 105), V::kLate);  // one arrives late: not lost after all
  EXPECT_EQ(t.stats().lost, 1U);
  EXPECT_EQ(t.stats().reordered, 1U);
  EXPECT_EQ(t.rt_update(s + 5, 105), V::kDuplicate);
  EXPECT_EQ(t.rt_update(s + 20, 120), V::kDuplicate);
  EXPECT_EQ(t.stats().duplicated, 2U);
  EXPECT_EQ(t.stats().received, 19U);  // 1 + 20 - 2 lost
  EXPECT_EQ(t.stats().restarts, 0U);   // passing through 0 and 1 on the wrap is no restart
}

TEST(SequenceTracker, ANewRequestRestartsAtOne) {
  SequenceTracker t;
  for (std::uint32_t i = 1; i <= 50; ++i) t.rt_update(i, i);
  EXPECT_EQ(t.rt_update(1, 51), SequenceTracker::Verdict::kNew);
  EXPECT_EQ(t.stats().restarts, 1U);
  EXPECT_EQ(t.stats().lost, 0U);
}

TEST(SequenceTracker, ReportsAStalledOrBackwardDeviceCounterApartFromLoss) {
  SequenceTracker t;
  t.rt_update(1, 50);
  t.rt_update(2, 50);  // new record, same device sample: frozen sensor
  t.rt_update(3, 10);  // device counter went back: restart
  EXPECT_EQ(t.stats().ft_stalled, 1U);
  EXPECT_EQ(t.stats().ft_backward, 1U);
  EXPECT_EQ(t.stats().lost, 0U);
}

TEST(SequenceTracker, OneDatagramFarAheadDoesNotMoveTheWindowAndTheGenuineStreamGoesOn) {
  SequenceTracker t;
  using V = SequenceTracker::Verdict;
  for (std::uint32_t i = 100; i < 200; ++i) ASSERT_EQ(t.rt_update(i, i), V::kNew);
  EXPECT_EQ(t.rt_update(100 + (1U << 30), 7), V::kDiscarded);  // spoofed or garbage
  for (std::uint32_t i = 200; i < 300; ++i) EXPECT_EQ(t.rt_update(i, i), V::kNew) << i;
  EXPECT_EQ(t.stats().lost, 0U);
  EXPECT_EQ(t.stats().out_of_window, 1U);
  EXPECT_EQ(t.stats().resyncs, 0U);
  EXPECT_EQ(t.stats().received, 200U);
}

TEST(SequenceTracker, AJumpWithinReachLosesAFewSamplesAndTheStreamResynchronises) {
  SequenceTracker t;
  using V = SequenceTracker::Verdict;
  for (std::uint32_t i = 1; i < 100; ++i) t.rt_update(i, i);
  EXPECT_EQ(t.rt_update(300, 1), V::kNew);  // +201: taken as loss
  // The genuine stream, now 200 behind: out of the window; 8 in sequence resynchronise.
  int discarded = 0;
  for (std::uint32_t i = 100; i < 120; ++i) {
    if (t.rt_update(i, i) == V::kDiscarded) ++discarded;
  }
  EXPECT_EQ(discarded, SequenceTracker::kResyncRun - 1);
  EXPECT_EQ(t.stats().resyncs, 1U);
  EXPECT_EQ(t.rt_update(120, 120), V::kNew);
}

TEST(SequenceTracker, AStreamThatReallyMovedOnIsFollowedAfterARun) {
  // A device whose counter jumped by more than kMaxAhead (restarted without a new request).
  SequenceTracker t;
  for (std::uint32_t i = 1; i < 50; ++i) t.rt_update(i, i);
  const std::uint32_t base = 1U << 20;
  for (int k = 0; k < SequenceTracker::kResyncRun - 1; ++k)
    EXPECT_EQ(t.rt_update(base + static_cast<std::uint32_t>(k), 1),
              SequenceTracker::Verdict::kDiscarded);
  EXPECT_EQ(t.rt_update(base + SequenceTracker::kResyncRun - 1, 1), SequenceTracker::Verdict::kNew);
  EXPECT_EQ(t.rt_update(base + SequenceTracker::kResyncRun, 1), SequenceTracker::Verdict::kNew);
  EXPECT_EQ(t.stats().resyncs, 1U);
}
