#include "robocut/ft/can.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <deque>
#include <optional>

#include "robocut/common/error.hpp"

using namespace robocut::ft;

TEST(CanOem, IdsAreBaseShiftedByFourOrOpcode) {
  EXPECT_EQ(can_oem::make_id(0x20, can_oem::kReadSg), 0x200U);
  EXPECT_EQ(can_oem::make_id(0x7F, can_oem::kReadFirmware), 0x7FFU);
  const auto r = can_oem::read_matrix_request(0x20, 4);
  EXPECT_EQ(r.id, 0x202U);
  EXPECT_EQ(r.dlc, 1);
  EXPECT_EQ(r.data[0], 4);
}

TEST(CanOem, GaugeFramesGoldenAndInterleaved) {
  can_oem::Gauges g;
  g.status = 0x8001;
  for (int i = 0; i < 6; ++i) g.sg[i] = static_cast<std::int16_t>(100 * (i + 1) * (i % 2 ? -1 : 1));
  CanFrame a, b;
  can_oem::encode_gauges(g, 0x20, a, b);
  EXPECT_EQ(a.id, 0x200U);
  EXPECT_EQ(b.id, 0x201U);
  // status 0x8001, sg0 = 100 (0x0064), sg2 = 300 (0x012C), sg4 = 500 (0x01F4), big-endian
  EXPECT_EQ(std::vector<std::uint8_t>(a.data.begin(), a.data.end()),
            (std::vector<std::uint8_t>{0x80, 0x01, 0x00, 0x64, 0x01, 0x2C, 0x01, 0xF4}));
  can_oem::Gauges d;
  ASSERT_TRUE(can_oem::decode_gauges(a, b, 0x20, d));
  for (int i = 0; i < 6; ++i) EXPECT_EQ(d.sg[i], g.sg[i]);
  EXPECT_FALSE(can_oem::decode_gauges(b, a, 0x20, d)) << "the board sends op 0x0 first";
  EXPECT_FALSE(can_oem::decode_gauges(a, a, 0x20, d));
}

TEST(CanOem, MatrixRowsAreBigEndianFloats) {
  const double row[6] = {1.5, -2.25, 0, 1e-3, 100, -0.5};
  CanFrame f[3];
  can_oem::encode_matrix_row(row, 0x20, f);
  EXPECT_EQ(f[0].data[0], 0x3F);  // 1.5f = 0x3FC00000
  EXPECT_EQ(f[0].data[1], 0xC0);
  double out[6];
  ASSERT_TRUE(can_oem::decode_matrix_row(f, 0x20, out));
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(out[i], row[i], 1e-6);
}

TEST(CanBasic, ShortRepliesAreLittleEndian) {
  const auto req = can_basic::request_short(0x40);
  EXPECT_EQ(req.id, 0x40U);
  EXPECT_EQ(req.data[0], 0x02);
  can_basic::Short s{-100, 2, 3, 4, -500, 6, 0, 77};
  CanFrame a, b;
  can_basic::encode_short(s, 0x40, a, b);
  EXPECT_EQ(a.id, 0x45U);
  EXPECT_EQ(b.id, 0x46U);
  EXPECT_EQ(a.data[0], 0x9C);  // -100 = 0xFF9C, little-endian
  EXPECT_EQ(a.data[1], 0xFF);
  can_basic::Short d{};
  ASSERT_TRUE(can_basic::decode_short(a, b, 0x40, d));
  EXPECT_EQ(d.fz, -500);
  EXPECT_EQ(d.sample, 77);
}

namespace {
/// A Net CAN OEM board behind the transport seam.
class FakeBoard : public CanTransport {
 public:
  Eigen::Matrix<double, 6, 6> c;
  can_oem::Gauges g;
  std::deque<CanFrame> out;
  int base = 0x20;
  bool mute = false;
  bool delay_next_second_frame = false;  // hold op 0x1 of the next reply back one request
  std::optional<CanFrame> held;
  std::vector<std::uint32_t> filters;
  FakeBoard() {
    c = Eigen::Matrix<double, 6, 6>::Identity() * 1000.0;
    c(2, 0) = 50;
  }
  void send(const CanFrame& f) override {
    if (mute) return;
    const auto op = can_oem::opcode_of(f.id);
    if (op == can_oem::kReadSg) {
      CanFrame a, b;
      can_oem::encode_gauges(g, base, a, b);
      if (held) {  // the late frame of the last reply arrives now, before this reply
        out.push_back(*held);
        held.reset();
      }
      out.push_back(a);
      if (delay_next_second_frame) {
        held = b;
        delay_next_second_frame = false;
      } else {
        out.push_back(b);
      }
    } else if (op == can_oem::kReadMatrix) {
      double row[6];
      for (int k = 0; k < 6; ++k) row[k] = c(f.data[0], k);
      CanFrame fr[3];
      can_oem::encode_matrix_row(row, base, fr);
      for (auto& x : fr) out.push_back(x);
    } else if (op == can_oem::kReadCountsPerUnit) {
      out.push_back(can_oem::encode_counts(1000, 2000, base));
    }
  }
  bool receive(CanFrame& f, int) override {
    if (out.empty()) return false;
    f = out.front();
    out.pop_front();
    return true;
  }
  void set_filters(const std::vector<std::uint32_t>& ids) override { filters = ids; }
};
}  // namespace

TEST(AtiCanOemSensor, ReadsTheMatrixAndConvertsGaugesWithHostSideBias) {
  FakeBoard board;
  AtiCanOemSensor s(board, 0x20);
  EXPECT_EQ(board.filters.size(), 16U);  // one filter per response id
  s.initialise();
  EXPECT_NEAR(s.matrix()(2, 0), 50, 1e-6);
  board.g.sg[0] = 10;
  board.g.sg[2] = -20;
  robocut::common::Wrench w;
  std::uint16_t st = 1;
  ASSERT_TRUE(s.read(w, st));
  EXPECT_EQ(st, 0);
  EXPECT_NEAR(w.force_n.x(), 10 * 1000.0 / 1000, 1e-6);
  EXPECT_NEAR(w.force_n.z(), (-20 * 1000.0 + 10 * 50.0) / 1000, 1e-6);
  board.mute = true;
  EXPECT_FALSE(s.read(w, st));
  EXPECT_EQ(s.timeouts(), 1U);
}

TEST(AtiCanOemSensor, ADelayedReplyFrameCostsOneReadingAndNeverPairsTwoSamples) {
  FakeBoard board;
  AtiCanOemSensor s(board, 0x20);
  s.initialise();
  robocut::common::Wrench w;
  std::uint16_t st = 0;
  int ok = 0, failed = 0;
  for (int k = 0; k < 20; ++k) {
    // Every reading has its own gauges: frame 0x0 carries sg0, frame 0x1 sg1.
    board.g.sg[0] = static_cast<std::int16_t>(100 + k);
    board.g.sg[1] = static_cast<std::int16_t>(-100 - k);
    if (k == 5) board.delay_next_second_frame = true;
    if (s.read(w, st)) {
      ++ok;
      // Identity-like matrix (x1000, / cpf 1000): Fx = sg0, Fy = sg1 of the same request.
      EXPECT_NEAR(w.force_n.x(), 100 + k, 1e-9) << "reading " << k;
      EXPECT_NEAR(w.force_n.y(), -100 - k, 1e-9) << "reading " << k << ": halves of two samples";
    } else {
      ++failed;
    }
  }
  EXPECT_EQ(failed, 1) << "the delayed reply costs its own reading only";
  EXPECT_EQ(ok, 19);
  EXPECT_EQ(s.stale_frames(), 1U) << "the late frame was discarded, not paired";
}

TEST(AtiCanOemSensor, BusOffIsReportedUntilTheControllerRestarts) {
  FakeBoard board;
  AtiCanOemSensor s(board, 0x20);
  s.initialise();
  robocut::common::Wrench w;
  std::uint16_t st = 0;
  ASSERT_TRUE(s.read(w, st));
  CanFrame err;
  err.error = true;
  err.id = can_err::kBusOff;
  board.out.push_back(err);
  board.mute = true;  // a bus-off controller sends nothing and hears nothing
  EXPECT_FALSE(s.read(w, st));
  EXPECT_TRUE(s.bus_off());
  EXPECT_EQ(s.bus_errors(), 1U);
  CanFrame restarted;
  restarted.error = true;
  restarted.id = can_err::kRestarted;
  board.out.push_back(restarted);
  board.mute = false;
  EXPECT_TRUE(s.read(w, st));
  EXPECT_FALSE(s.bus_off());
  EXPECT_EQ(s.restarts(), 1U);
}

TEST(AtiCanOemSensor, SilentBoardFailsInitialisationNamingTheStep) {
  FakeBoard board;
  board.mute = true;
  AtiCanOemSensor s(board, 0x20);
  try {
    s.initialise();
    FAIL();
  } catch (const robocut::IoError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("READ_MATRIX row 0"));
  }
}

TEST(SocketCan, OpeningFailsWithWhatToDo) {
  // On a kernel without SocketCAN (this machine, CI) the socket itself fails; on one with it,
  // an interface of this name does not exist. Either way: an IoError saying what to do.
  try {
    SocketCanTransport t("rcnocan0");
    FAIL() << "expected IoError";
  } catch (const robocut::IoError& e) {
    const std::string m = e.what();
    const bool no_af_can = m.find("no SocketCAN") != std::string::npos &&
                           m.find("modprobe can can_raw") != std::string::npos;
    const bool no_if =
        m.find("not found") != std::string::npos && m.find("ip link") != std::string::npos;
    EXPECT_TRUE(no_af_can || no_if) << m;
  }
}

#include "robocut/common/config.hpp"
#include "robocut/ft/source_factory.hpp"

TEST(SourceFactory, CanTransportFromConfigurationFailsClearlyWithoutSocketCan) {
  auto cfg = robocut::common::parse_config(
      "[sensor]\ntransport = \"can\"\n[sensor.can]\ninterface = \"rcnocan1\"\n", "t");
  try {
    auto s = make_wrench_source(cfg.sensor);
    FAIL();
  } catch (const robocut::IoError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("rcnocan1"));
  }
}

TEST(SourceFactory, NetFtFromConfigurationIsTheUdpSource) {
  auto cfg = robocut::common::parse_config("[sensor]\ntransport = \"netft_udp\"\n", "t");
  auto s = make_wrench_source(cfg.sensor);
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->stats().received, 0U);
}
