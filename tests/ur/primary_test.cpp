// The primary interface codec: golden bytes of the robot messages robocut acts on, the stream's
// reassembly, and malformed packages that are errors, not crashes.
#include <gtest/gtest.h>

#include <vector>

#include "robocut/ur/primary.hpp"

using namespace robocut::ur::primary;

TEST(PrimaryCodec, GoldenBytesOfAKeyMessage) {
  const auto b = encode_key(0x0102030405060708ULL, "PROGRAM_XXX_STARTED", "robocut_control");
  const std::vector<std::uint8_t> head{0,    0, 0, static_cast<std::uint8_t>(b.size()),  // length
                                       20,                                               // message
                                       1,    2, 3, 4,
                                       5,    6, 7, 8,  // t [us]
                                       0xFE,           // source -2
                                       7,              // key
                                       0,    0, 0, 0,
                                       0,    0, 0, 0,  // code, arg
                                       19};            // title len
  ASSERT_GT(b.size(), head.size());
  EXPECT_EQ(std::vector<std::uint8_t>(b.begin(), b.begin() + head.size()), head);
  Message m;
  bool bad = true;
  ASSERT_TRUE(decode(b, m, bad));
  EXPECT_FALSE(bad);
  EXPECT_EQ(m.type, MessageType::kKey);
  EXPECT_EQ(m.timestamp_us, 0x0102030405060708ULL);
  EXPECT_EQ(m.source, -2);
  EXPECT_EQ(m.title, "PROGRAM_XXX_STARTED");
  EXPECT_EQ(m.text, "robocut_control");
}

TEST(PrimaryCodec, RuntimeExceptionsErrorCodesVersionsAndTextsRoundTrip) {
  Message m;
  bool bad = false;
  ASSERT_TRUE(decode(encode_runtime_exception(5, 42, 7, "syntax_error_on_line:42:"), m, bad));
  EXPECT_EQ(m.type, MessageType::kRuntimeException);
  EXPECT_EQ(m.line, 42);
  EXPECT_EQ(m.column, 7);
  EXPECT_EQ(describe(m), "runtime exception at line 42, column 7: syntax_error_on_line:42:");
  ASSERT_TRUE(
      decode(encode_error_code(5, kCodeLocalControl, 0, kLevelWarning, "read-only"), m, bad));
  EXPECT_EQ(m.type, MessageType::kErrorCode);
  EXPECT_EQ(m.code, 210);
  EXPECT_EQ(m.level, kLevelWarning);
  EXPECT_EQ(describe(m), "C210A0 (level 2): read-only");
  ASSERT_TRUE(decode(encode_version(5, "URControl", 5, 15, 1, 99), m, bad));
  EXPECT_EQ(m.project, "URControl");
  EXPECT_EQ(m.major, 5);
  EXPECT_EQ(m.minor, 15);
  EXPECT_EQ(m.build, 99);
  ASSERT_TRUE(decode(encode_text(5, "hello"), m, bad));
  EXPECT_EQ(m.text, "hello");
}

TEST(PrimaryCodec, RobotStatePackagesAreSkippedNotDecoded) {
  Message m;
  bool bad = true;
  EXPECT_FALSE(decode(encode_robot_state(1, 7, false, true), m, bad));
  EXPECT_FALSE(bad);
}

TEST(PrimaryCodec, MalformedPackagesAreErrorsNotCrashes) {
  Message m;
  bool bad = false;
  auto b = encode_key(1, "PROGRAM_XXX_STARTED", "x");
  b[3] = static_cast<std::uint8_t>(b[3] + 1);  // length disagrees with the bytes
  EXPECT_FALSE(decode(b, m, bad));
  EXPECT_TRUE(bad);
  auto k = encode_key(1, "T", "");
  k[k.size() - 2] = 200;  // the title length byte: runs past the end
  EXPECT_FALSE(decode(k, m, bad));
  EXPECT_TRUE(bad);
  const std::vector<std::uint8_t> tiny{0, 0, 0, 5, 20};  // a message without its header
  EXPECT_FALSE(decode(tiny, m, bad));
  EXPECT_TRUE(bad);
}

TEST(PrimaryReassembler, SplitsAStreamIntoPackagesAndRefusesImpossibleLengths) {
  const auto a = encode_text(1, "first");
  const auto b = encode_key(2, "PROGRAM_XXX_STOPPED", "p");
  std::vector<std::uint8_t> stream(a);
  stream.insert(stream.end(), b.begin(), b.end());
  Reassembler r;
  std::vector<std::uint8_t> pkg;
  for (std::size_t i = 0; i < stream.size(); i += 3) {
    r.feed(stream.data() + i, std::min<std::size_t>(3, stream.size() - i));
  }
  ASSERT_TRUE(r.next(pkg));
  EXPECT_EQ(pkg, a);
  ASSERT_TRUE(r.next(pkg));
  EXPECT_EQ(pkg, b);
  EXPECT_FALSE(r.next(pkg));
  const std::uint8_t junk[] = {0, 0, 0, 2, 20};
  r.feed(junk, sizeof junk);
  EXPECT_FALSE(r.next(pkg));
  EXPECT_TRUE(r.error());
}
