// libFuzzer target: ATI CAN frames (13 bytes each: 4 id, 1 DLC, 8 data) through every decoder of
// the OEM and basic protocols, and the gauge-to-wrench conversion with a fixed matrix.
#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "robocut/ft/can.hpp"

using namespace robocut::ft;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr std::size_t kFrame = 13;
  CanFrame f[4];
  const std::size_t n = size / kFrame < 4 ? size / kFrame : 4;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = data + i * kFrame;
    std::uint32_t id;
    std::memcpy(&id, p, 4);
    f[i].id = id & 0x1fffffffu;
    f[i].error = (id & 0x20000000u) != 0;
    f[i].dlc = p[4];  // may exceed 8: the decoders must refuse it, not read past data
    std::memcpy(f[i].data.data(), p + 5, 8);
  }
  const int base = size > 0 ? (data[size - 1] & 0x7f) << 4 : 0;
  (void)can_oem::opcode_of(f[0].id);
  can_oem::Gauges g;
  if (can_oem::decode_gauges(f[0], f[1], base, g)) {
    static const Eigen::Matrix<double, 6, 6> kC = Eigen::Matrix<double, 6, 6>::Identity() * 1e-3;
    static const double kBias[6] = {1, -2, 3, -4, 5, -6};
    const auto w = can_oem::convert(kC, g, kBias, 1000000, 1000000);
    (void)w;
  }
  double row[6];
  (void)can_oem::decode_matrix_row(f, base, row);
  std::uint32_t cpf, cpt;
  (void)can_oem::decode_counts(f[2], base, cpf, cpt);
  can_basic::Short s;
  (void)can_basic::decode_short(f[1], f[3], base, s);
  return 0;
}
