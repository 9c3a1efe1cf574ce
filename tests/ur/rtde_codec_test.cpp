#include "robocut/ur/rtde_codec.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "robocut/common/error.hpp"
#include "robocut/ur/robot_state.hpp"

using namespace robocut::ur;
using namespace robocut::ur::rtde;
using Bytes = std::vector<std::uint8_t>;

namespace {
Bytes enc(std::size_t (*f)(std::span<std::uint8_t>)) {
  std::uint8_t b[64];
  return Bytes(b, b + f(std::span<std::uint8_t>(b, sizeof b)));
}
}  // namespace

TEST(RtdeCodec, GoldenBytesOfTheHandshake) {
  std::uint8_t b[64];
  EXPECT_EQ(Bytes(b, b + encode_request_protocol_version(2, b)),
            (Bytes{0x00, 0x05, 0x56, 0x00, 0x02}));
  EXPECT_EQ(enc(encode_get_urcontrol_version), (Bytes{0x00, 0x03, 0x76}));
  EXPECT_EQ(enc(encode_start), (Bytes{0x00, 0x03, 0x53}));
  EXPECT_EQ(enc(encode_pause), (Bytes{0x00, 0x03, 0x50}));
  EXPECT_EQ(Bytes(b, b + encode_accepted(Type::kRequestProtocolVersion, true, b)),
            (Bytes{0x00, 0x04, 0x56, 0x01}));
  EXPECT_EQ(Bytes(b, b + encode_accepted(Type::kStart, true, b)), (Bytes{0x00, 0x04, 0x53, 0x01}));
  const std::uint32_t v[4] = {5, 15, 0, 1234};
  const Bytes ver(b, b + encode_urcontrol_version(v, b));
  ASSERT_EQ(ver.size(), 19U);
  EXPECT_EQ(Bytes(ver.begin(), ver.begin() + 7), (Bytes{0x00, 0x13, 0x76, 0, 0, 0, 5}));
}

TEST(RtdeCodec, SetupOutputsCarriesTheFrequencyAsABigEndianDouble) {
  std::uint8_t b[128];
  const auto n = encode_setup_outputs(500.0, "timestamp", b);
  ASSERT_EQ(n, 3U + 8 + 9);
  // 500.0 = 0x407F400000000000
  EXPECT_EQ(Bytes(b, b + 11), (Bytes{0x00, 0x14, 0x4F, 0x40, 0x7F, 0x40, 0, 0, 0, 0, 0}));
  EXPECT_EQ(std::string(b + 11, b + n), "timestamp");
}

TEST(RtdeCodec, DataAndTextMessagesRoundTrip) {
  std::uint8_t b[128];
  const std::uint8_t data[4] = {0, 0, 0, 7};
  EXPECT_EQ(Bytes(b, b + encode_data_package(13, data, b)),
            (Bytes{0x00, 0x08, 0x55, 0x0D, 0, 0, 0, 7}));
  const auto n = encode_text_message("hello", "robocut", 2, b);
  Reassembler r;
  r.feed({b, n});
  Package p;
  Reassembler::Error e;
  ASSERT_TRUE(r.next(p, e));
  std::string_view m, s;
  std::uint8_t lvl = 0;
  ASSERT_TRUE(decode_text_message(p, m, s, lvl));
  EXPECT_EQ(m, "hello");
  EXPECT_EQ(s, "robocut");
  EXPECT_EQ(lvl, 2);
}

TEST(Reassembler, HandlesPackagesSplitOverReadsAndSeveralInOneRead) {
  std::uint8_t b[256];
  std::size_t n = encode_request_protocol_version(2, b);
  n += encode_start({b + n, sizeof b - n});
  n += encode_setup_inputs("input_int_register_24", {b + n, sizeof b - n});
  Reassembler r;
  std::vector<Type> seen;
  Package p;
  Reassembler::Error e;
  for (std::size_t i = 0; i < n; ++i) {  // one byte per read
    r.feed({b + i, 1});
    while (r.next(p, e)) seen.push_back(p.type);
    ASSERT_EQ(e, Reassembler::Error::kNone);
  }
  EXPECT_EQ(seen,
            (std::vector<Type>{Type::kRequestProtocolVersion, Type::kStart, Type::kSetupInputs}));
  r.feed({b, n});  // all three in one read
  int count = 0;
  while (r.next(p, e)) ++count;
  EXPECT_EQ(count, 3);
}

TEST(Reassembler, MalformedTruncatedAndOversizedStreamsAreErrorsNotCrashes) {
  Package p;
  Reassembler::Error e;
  {
    Reassembler r;
    const std::uint8_t short_pkg[3] = {0x00, 0x02, 0x55};
    r.feed(short_pkg);
    EXPECT_FALSE(r.next(p, e));
    EXPECT_EQ(e, Reassembler::Error::kTooShort);
  }
  {
    Reassembler r;
    const std::uint8_t big[3] = {0x13, 0x88, 0x55};  // 5000 bytes
    r.feed(big);
    EXPECT_FALSE(r.next(p, e));
    EXPECT_EQ(e, Reassembler::Error::kTooLarge);
  }
  {
    Reassembler r;
    const std::uint8_t unk[4] = {0x00, 0x04, 0x58, 0x00};  // 'X'
    r.feed(unk);
    EXPECT_FALSE(r.next(p, e));
    EXPECT_EQ(e, Reassembler::Error::kUnknownType);
  }
  {
    Reassembler r;
    const std::uint8_t trunc[5] = {0x00, 0x10, 0x55, 0x01, 0x02};  // says 16, has 5
    r.feed(trunc);
    EXPECT_FALSE(r.next(p, e));
    EXPECT_EQ(e, Reassembler::Error::kNone);  // waits for the rest
    EXPECT_EQ(r.buffered(), 5U);
  }
}

TEST(RtdeNames, SplitToleratesTrailingCommasAndCrlf) {
  EXPECT_EQ(split_names("timestamp,actual_q,\r\n"),
            (std::vector<std::string>{"timestamp", "actual_q"}));
  EXPECT_EQ(split_names(" a , b ,,c"), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_TRUE(split_names("").empty());
}

TEST(Recipe, NotFoundAndInUseNameTheFieldAndTheLikelyCause) {
  auto err = [](const std::vector<std::string>& n, const std::string& t, bool in) {
    try {
      Recipe::from_reply(n, t, 1, in);
    } catch (const robocut::FormatError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_THAT(err({"timestamp", "actual_TCP_posee"}, "DOUBLE,NOT_FOUND", false),
              ::testing::HasSubstr("'actual_TCP_posee' is NOT_FOUND"));
  EXPECT_THAT(err({"input_int_register_24"}, "IN_USE", true), ::testing::HasSubstr("EtherNet/IP"));
  const auto r = Recipe::from_reply({"timestamp", "actual_q", "robot_mode"},
                                    "DOUBLE,VECTOR6D,INT32", 1, false);
  EXPECT_EQ(r.bytes, 8U + 48 + 4);
  EXPECT_EQ(r.fields[2].offset, 56U);
}

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <thread>

#include "robocut/common/knife.hpp"
#include "robocut/ur/rtde_client.hpp"

using robocut::common::knife_switch_target;

TEST(KnifeSwitch, TurnsByPiInsideTheJointRangeTowardZero) {
  EXPECT_NEAR(*knife_switch_target(0.0), M_PI,
              1e-12);  // either fits: the one nearer zero (tie: up)
  EXPECT_NEAR(*knife_switch_target(M_PI), 0.0, 1e-12);
  EXPECT_NEAR(*knife_switch_target(1.5 * M_PI), 0.5 * M_PI, 1e-12);  // +pi would leave +2 pi
  EXPECT_NEAR(*knife_switch_target(-1.5 * M_PI), -0.5 * M_PI, 1e-12);
  EXPECT_FALSE(knife_switch_target(0.0, -1.0, 1.0).has_value());  // a narrowed range
  // Repeated switches never walk out of the range.
  double q = 0.3;
  for (int i = 0; i < 20; ++i) {
    q = *knife_switch_target(q);
    EXPECT_LE(std::abs(q), 2 * M_PI);
  }
}

TEST(RtdeClient, AControllerRefusingProtocolTwoGetsAClearError) {
  const int ls = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(ls, reinterpret_cast<sockaddr*>(&a), sizeof a);
  ::listen(ls, 1);
  socklen_t l = sizeof a;
  ::getsockname(ls, reinterpret_cast<sockaddr*>(&a), &l);
  std::thread old_controller([ls] {
    const int fd = ::accept(ls, nullptr, nullptr);
    std::uint8_t req[5];
    ::recv(fd, req, 5, MSG_WAITALL);
    const std::uint8_t refuse[4] = {0x00, 0x04, 0x56, 0x00};
    ::send(fd, refuse, 4, 0);
    std::uint8_t b[64];
    ::recv(fd, b, sizeof b, 0);  // until the client closes
    ::close(fd);
  });
  RtdeClientOptions o;
  o.port = ntohs(a.sin_port);
  RtdeClient c(o);
  try {
    c.connect();
    ADD_FAILURE() << "expected FormatError";
  } catch (const robocut::FormatError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("refused RTDE protocol version 2"));
  }
  old_controller.join();
  ::close(ls);
}
