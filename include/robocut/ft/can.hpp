// F/T over CAN. Codecs are pure functions over frames; the transport is a seam (SocketCAN on the
// robot PC, a fake in tests), so the protocol logic is tested without a bus.
//  - ATI Net CAN OEM (9610-05-1030): 11-bit id = base << 4 | opcode, big-endian payloads, raw
//    strain gauges converted on the host with the 6x6 calibration matrix and counts per unit.
//  - ATI Net F/T "basic CAN": request short (0x02) to the base id, replies on base+5 / base+6,
//    little-endian int16 (the opposite of RDT).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "robocut/common/types.hpp"

namespace robocut::ft {

struct CanFrame {
  std::uint32_t id = 0;  ///< 11-bit standard id; for an error frame the error class bits
  std::uint8_t dlc = 0;
  std::array<std::uint8_t, 8> data{};
  bool error = false;  ///< an error frame from the CAN controller (SocketCAN CAN_ERR_FLAG)
};

/// Error classes of an error frame (the values of linux/can/error.h).
namespace can_err {
inline constexpr std::uint32_t kTxTimeout = 0x001;
inline constexpr std::uint32_t kController = 0x004;  ///< data[1]: error-passive, warning, ...
inline constexpr std::uint32_t kProtocol = 0x008;
inline constexpr std::uint32_t kBusOff = 0x040;
inline constexpr std::uint32_t kBusError = 0x080;
inline constexpr std::uint32_t kRestarted = 0x100;  ///< the controller restarted after bus-off
}  // namespace can_err

namespace can_oem {
enum Opcode : std::uint8_t {
  kReadSg = 0x0,  ///< reply: op 0x0 (status, sg0, sg2, sg4) and op 0x1 (sg1, sg3, sg5)
  kReadSg2 = 0x1,
  kReadMatrix = 0x2,  ///< 1 byte row; reply ops 0x2, 0x3, 0x4 with 2 float32 each
  kReadSerial = 0x5,
  kSetActiveCal = 0x6,
  kReadCountsPerUnit = 0x7,  ///< reply: u32 CpF, u32 CpT
  kReadUnitCodes = 0x8,
  kReset = 0xC,
  kReadFirmware = 0xF,
};
std::uint32_t make_id(int base, std::uint8_t op) noexcept;
std::uint8_t opcode_of(std::uint32_t id) noexcept;
CanFrame read_sg_request(int base) noexcept;
CanFrame read_matrix_request(int base, int row) noexcept;
CanFrame read_counts_request(int base) noexcept;

struct Gauges {
  std::uint16_t status = 0;
  std::int16_t sg[6] = {};
};
/// The two replies of READ_SG in the board's order: op 0x0 first (8 bytes), then op 0x1 (6).
/// False if the frames are not that pair.
bool decode_gauges(const CanFrame& a, const CanFrame& b, int base, Gauges& out) noexcept;
/// The three replies of READ_MATRIX for one row (in op order 2, 3, 4).
bool decode_matrix_row(const CanFrame f[3], int base, double row[6]) noexcept;
bool decode_counts(const CanFrame& f, int base, std::uint32_t& cpf, std::uint32_t& cpt) noexcept;
/// Replies a board would send (for the fake board and golden tests).
void encode_gauges(const Gauges& g, int base, CanFrame& a, CanFrame& b) noexcept;
void encode_matrix_row(const double row[6], int base, CanFrame f[3]) noexcept;
CanFrame encode_counts(std::uint32_t cpf, std::uint32_t cpt, int base) noexcept;

/// wrench = C (sg - sg_bias), force rows / CpF, torque rows / CpT.
common::Wrench convert(const Eigen::Matrix<double, 6, 6>& c, const Gauges& g,
                       const double sg_bias[6], double cpf, double cpt) noexcept;
}  // namespace can_oem

namespace can_basic {
CanFrame request_short(int base) noexcept;  ///< id base, DLC 1, data 0x02
CanFrame request_bias(int base) noexcept;   ///< id base, DLC 1, data 0x04
struct Short {
  std::int16_t fx, tx, fy, ty, fz, tz, status, sample;
};
bool decode_short(const CanFrame& a, const CanFrame& b, int base, Short& out) noexcept;
void encode_short(const Short& s, int base, CanFrame& a, CanFrame& b) noexcept;
}  // namespace can_basic

/// The transport seam.
class CanTransport {
 public:
  virtual ~CanTransport() = default;
  virtual void send(const CanFrame& f) = 0;
  /// Next frame within `timeout_ms` (0: only what is queued); false on time-out. Error frames
  /// come through too (CanFrame::error).
  virtual bool receive(CanFrame& f, int timeout_ms) = 0;
  /// Accept only these ids (empty = all).
  virtual void set_filters(const std::vector<std::uint32_t>& ids) = 0;
};

/// Raw SocketCAN socket on `interface`. Throws IoError with what to do on a kernel without
/// SocketCAN (AF_CAN unsupported) or a missing/down interface.
class SocketCanTransport final : public CanTransport {
 public:
  explicit SocketCanTransport(const std::string& interface);
  ~SocketCanTransport() override;
  void send(const CanFrame& f) override;
  bool receive(CanFrame& f, int timeout_ms) override;
  void set_filters(const std::vector<std::uint32_t>& ids) override;

 private:
  std::string ifname_;
  int fd_ = -1;
};

/// The ATI Net CAN OEM protocol over a transport: reads the calibration, then wrenches.
///
/// Replies are matched to their request: the receive queue is flushed before each READ_SG, and
/// the reply is op 0x0 followed by op 0x1. A late frame of an earlier request (an op 0x1 before
/// any op 0x0, or an op 0x0 followed by another) is discarded and counted, so one delayed frame
/// costs one reading, never a wrench made of two samples' halves. (The protocol carries no
/// sequence number: a late op 0x0 immediately followed by the next request's op 0x1 with its own
/// op 0x0 lost cannot be told apart; both losses at once is the residual risk.) Error frames
/// keep the bus state: bus-off until the controller reports its restart.
class AtiCanOemSensor {
 public:
  AtiCanOemSensor(CanTransport& t, int base, int timeout_ms = 20);
  /// Read the 6x6 matrix row by row and the counts per unit. Throws IoError naming what did not
  /// answer.
  void initialise();
  /// One wrench (READ_SG and its two replies); false on time-out or a bad reply (counted). The
  /// host-side tare is the source's conditioning stage (ft::Conditioner).
  bool read(common::Wrench& out, std::uint16_t& status);
  [[nodiscard]] const Eigen::Matrix<double, 6, 6>& matrix() const noexcept { return c_; }
  [[nodiscard]] std::uint64_t bad_replies() const noexcept { return bad_; }
  [[nodiscard]] std::uint64_t stale_frames() const noexcept { return stale_; }
  [[nodiscard]] std::uint64_t timeouts() const noexcept { return timeouts_; }
  [[nodiscard]] bool bus_off() const noexcept { return bus_off_; }
  [[nodiscard]] std::uint64_t bus_errors() const noexcept { return bus_errors_; }
  [[nodiscard]] std::uint64_t restarts() const noexcept { return restarts_; }

 private:
  bool read_gauges(can_oem::Gauges& g);
  void on_error_frame(const CanFrame& f) noexcept;
  void flush();
  CanTransport& t_;
  int base_;
  int timeout_ms_;
  Eigen::Matrix<double, 6, 6> c_ = Eigen::Matrix<double, 6, 6>::Identity();
  double cpf_ = 1, cpt_ = 1;
  std::uint64_t bad_ = 0, stale_ = 0, timeouts_ = 0, bus_errors_ = 0, restarts_ = 0;
  bool bus_off_ = false;
};

}  // namespace robocut::ft
