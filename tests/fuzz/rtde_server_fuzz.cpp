// libFuzzer target: the simulated controller's side of RTDE (what robocut-sim serve answers any
// local client): bytes through the reassembler into RtdeServerProtocol from two connections
// (the first input byte says which gets each package), with a data package emitted after every
// package so the accepted output recipes are encoded too (200 x actual_q once overflowed the
// package buffer: issue 16, item 4). Every reply must be a well-formed RTDE package no larger
// than kMaxPackage.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string_view>
#include <vector>

#include "robocut/sim/rtde_server.hpp"

using namespace robocut;
namespace rtde = ur::rtde;

namespace {

/// A controller's field table in miniature: the types a UR5e reports for these names.
class FakeBackend : public sim::RtdeBackend {
 public:
  bool output_type(std::string_view n, rtde::FieldType& t) const override {
    if (n == "timestamp" || n == "speed_scaling") {
      t = rtde::FieldType::kDouble;
    } else if (n == "actual_q" || n == "actual_TCP_pose" || n == "ft_raw_wrench") {
      t = rtde::FieldType::kVector6d;
    } else if (n == "robot_mode" || n == "output_int_register_0") {
      t = rtde::FieldType::kInt32;
    } else if (n == "runtime_state" || n == "robot_status_bits") {
      t = rtde::FieldType::kUint32;
    } else if (n == "actual_digital_input_bits") {
      t = rtde::FieldType::kUint64;
    } else {
      return false;
    }
    return true;
  }
  void output_value(std::string_view, std::uint8_t* out) const override {
    std::memset(out, 0x5a, 48);  // the largest field (VECTOR6D)
  }
  bool input_type(std::string_view n, rtde::FieldType& t) const override {
    if (n == "input_int_register_24" || n == "input_int_register_25") {
      t = rtde::FieldType::kInt32;
    } else if (n == "input_double_register_24" || n == "input_double_register_25") {
      t = rtde::FieldType::kDouble;
    } else if (n == "input_bit_registers0_to_31") {
      t = rtde::FieldType::kUint32;
    } else {
      return false;
    }
    return true;
  }
  void input_value(std::string_view, const std::uint8_t*) override {}
  void cycle(double, bool) override {}
};

/// The reply stream is a sequence of whole packages: size (big-endian, header included) within
/// [3, kMaxPackage], a known type.
void check_replies(const std::vector<std::uint8_t>& tx) {
  std::size_t off = 0;
  while (off < tx.size()) {
    if (tx.size() - off < rtde::kHeaderSize) std::abort();
    const std::size_t n = static_cast<std::size_t>(tx[off]) << 8 | tx[off + 1];
    if (n < rtde::kHeaderSize || n > rtde::kMaxPackage || !rtde::known_type(tx[off + 2]) ||
        n > tx.size() - off)
      std::abort();
    off += n;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  FakeBackend backend;
  sim::RtdeServerOptions opt;
  sim::RtdeServerProtocol proto(opt, backend);
  sim::RtdeServerProtocol::Connection conns[2] = {proto.open(), proto.open()};
  rtde::Reassembler rx;
  if (rx.feed({data + 1, size - 1}) != rtde::Reassembler::Error::kNone) return 0;
  rtde::Package p;
  rtde::Reassembler::Error e;
  std::uint64_t cycle = 0;
  for (int k = 0; rx.next(p, e); ++k) {
    auto& c = conns[(data[0] >> (k % 8)) & 1];
    proto.handle(c, p);
    proto.emit_data(c, ++cycle, 0.002 * static_cast<double>(cycle));
  }
  for (auto& c : conns) {
    check_replies(c.tx);
    proto.release(c);
  }
  (void)proto.take_inputs_seen();
  return 0;
}
