#include "robocut/ft/can.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "robocut/common/error.hpp"

namespace robocut::ft {

namespace {
inline void be16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
inline std::uint16_t rbe16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}
inline void be32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (24 - 8 * i));
}
inline std::uint32_t rbe32(const std::uint8_t* p) noexcept {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         p[3];
}
inline void le16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline std::uint16_t rle16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t float_bits(float f) noexcept {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}
inline float bits_float(std::uint32_t u) noexcept {
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
}  // namespace

namespace can_oem {

std::uint32_t make_id(int base, std::uint8_t op) noexcept {
  return (static_cast<std::uint32_t>(base & 0x7F) << 4) | (op & 0xF);
}
std::uint8_t opcode_of(std::uint32_t id) noexcept { return static_cast<std::uint8_t>(id & 0xF); }

CanFrame read_sg_request(int base) noexcept { return {make_id(base, kReadSg), 0, {}}; }
CanFrame read_matrix_request(int base, int row) noexcept {
  CanFrame f{make_id(base, kReadMatrix), 1, {}};
  f.data[0] = static_cast<std::uint8_t>(row);
  return f;
}
CanFrame read_counts_request(int base) noexcept {
  return {make_id(base, kReadCountsPerUnit), 0, {}};
}

bool decode_gauges(const CanFrame& a0, const CanFrame& b0, int base, Gauges& out) noexcept {
  const CanFrame* a = &a0;
  const CanFrame* b = &b0;
  if (a->error || b->error || a->id != make_id(base, kReadSg) || b->id != make_id(base, kReadSg2) ||
      a->dlc != 8 || b->dlc != 6)
    return false;
  out.status = rbe16(&a->data[0]);
  // Interleaved gauge order: frame 0 holds sg0, sg2, sg4; frame 1 holds sg1, sg3, sg5.
  out.sg[0] = static_cast<std::int16_t>(rbe16(&a->data[2]));
  out.sg[2] = static_cast<std::int16_t>(rbe16(&a->data[4]));
  out.sg[4] = static_cast<std::int16_t>(rbe16(&a->data[6]));
  out.sg[1] = static_cast<std::int16_t>(rbe16(&b->data[0]));
  out.sg[3] = static_cast<std::int16_t>(rbe16(&b->data[2]));
  out.sg[5] = static_cast<std::int16_t>(rbe16(&b->data[4]));
  return true;
}

void encode_gauges(const Gauges& g, int base, CanFrame& a, CanFrame& b) noexcept {
  a = {make_id(base, kReadSg), 8, {}};
  b = {make_id(base, kReadSg2), 6, {}};
  be16(&a.data[0], g.status);
  be16(&a.data[2], static_cast<std::uint16_t>(g.sg[0]));
  be16(&a.data[4], static_cast<std::uint16_t>(g.sg[2]));
  be16(&a.data[6], static_cast<std::uint16_t>(g.sg[4]));
  be16(&b.data[0], static_cast<std::uint16_t>(g.sg[1]));
  be16(&b.data[2], static_cast<std::uint16_t>(g.sg[3]));
  be16(&b.data[4], static_cast<std::uint16_t>(g.sg[5]));
}

bool decode_matrix_row(const CanFrame f[3], int base, double row[6]) noexcept {
  for (int k = 0; k < 3; ++k) {
    if (f[k].id != make_id(base, static_cast<std::uint8_t>(kReadMatrix + k)) || f[k].dlc != 8)
      return false;
    row[2 * k] = bits_float(rbe32(&f[k].data[0]));
    row[2 * k + 1] = bits_float(rbe32(&f[k].data[4]));
  }
  return true;
}

void encode_matrix_row(const double row[6], int base, CanFrame f[3]) noexcept {
  for (int k = 0; k < 3; ++k) {
    f[k] = {make_id(base, static_cast<std::uint8_t>(kReadMatrix + k)), 8, {}};
    be32(&f[k].data[0], float_bits(static_cast<float>(row[2 * k])));
    be32(&f[k].data[4], float_bits(static_cast<float>(row[2 * k + 1])));
  }
}

bool decode_counts(const CanFrame& f, int base, std::uint32_t& cpf, std::uint32_t& cpt) noexcept {
  if (f.id != make_id(base, kReadCountsPerUnit) || f.dlc != 8) return false;
  cpf = rbe32(&f.data[0]);
  cpt = rbe32(&f.data[4]);
  return cpf != 0 && cpt != 0;
}

CanFrame encode_counts(std::uint32_t cpf, std::uint32_t cpt, int base) noexcept {
  CanFrame f{make_id(base, kReadCountsPerUnit), 8, {}};
  be32(&f.data[0], cpf);
  be32(&f.data[4], cpt);
  return f;
}

common::Wrench convert(const Eigen::Matrix<double, 6, 6>& c, const Gauges& g, const double bias[6],
                       double cpf, double cpt) noexcept {
  Eigen::Matrix<double, 6, 1> sg;
  for (int i = 0; i < 6; ++i) sg[i] = g.sg[i] - bias[i];
  const Eigen::Matrix<double, 6, 1> w = c * sg;
  return {w.head<3>() / cpf, w.tail<3>() / cpt};
}

}  // namespace can_oem

namespace can_basic {
CanFrame request_short(int base) noexcept {
  CanFrame f{static_cast<std::uint32_t>(base), 1, {}};
  f.data[0] = 0x02;
  return f;
}
CanFrame request_bias(int base) noexcept {
  CanFrame f{static_cast<std::uint32_t>(base), 1, {}};
  f.data[0] = 0x04;
  return f;
}
bool decode_short(const CanFrame& a0, const CanFrame& b0, int base, Short& s) noexcept {
  const CanFrame* a = &a0;
  const CanFrame* b = &b0;
  if (a->id == static_cast<std::uint32_t>(base + 6)) std::swap(a, b);
  if (a->id != static_cast<std::uint32_t>(base + 5) ||
      b->id != static_cast<std::uint32_t>(base + 6) || a->dlc != 8 || b->dlc != 8) {
    return false;
  }
  auto v = [](const CanFrame* f, int i) {
    return static_cast<std::int16_t>(rle16(&f->data[static_cast<std::size_t>(2 * i)]));
  };
  s = {v(a, 0), v(a, 1), v(a, 2), v(a, 3), v(b, 0), v(b, 1), v(b, 2), v(b, 3)};
  return true;
}
void encode_short(const Short& s, int base, CanFrame& a, CanFrame& b) noexcept {
  a = {static_cast<std::uint32_t>(base + 5), 8, {}};
  b = {static_cast<std::uint32_t>(base + 6), 8, {}};
  const std::int16_t av[4] = {s.fx, s.tx, s.fy, s.ty}, bv[4] = {s.fz, s.tz, s.status, s.sample};
  for (int i = 0; i < 4; ++i) {
    le16(&a.data[static_cast<std::size_t>(2 * i)], static_cast<std::uint16_t>(av[i]));
    le16(&b.data[static_cast<std::size_t>(2 * i)], static_cast<std::uint16_t>(bv[i]));
  }
}
}  // namespace can_basic

// ---------------------------------------------------------------------------------------------

SocketCanTransport::SocketCanTransport(const std::string& ifname) : ifname_(ifname) {
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    const int e = errno;
    if (e == EAFNOSUPPORT || e == EPROTONOSUPPORT) {
      throw IoError(
          "cannot open CAN interface '" + ifname + "': this kernel has no SocketCAN (" +
          errno_text(e) +
          "). Load the modules with 'modprobe can can_raw' (and "
          "'modprobe vcan' for a virtual bus), bring the interface up with 'ip link set " +
          ifname +
          " up type can bitrate 1000000', or use the Net F/T UDP transport "
          "(sensor.transport = \"netft_udp\")");
    }
    throw IoError("cannot open a raw CAN socket: " + errno_text(e));
  }
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, ifname.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd_, SIOCGIFINDEX, &ifr) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw IoError("CAN interface '" + ifname + "' not found (" + errno_text(e) +
                  "): check 'ip link show', or create a virtual one with 'ip link add dev " +
                  ifname + " type vcan'");
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw IoError("cannot bind to CAN interface '" + ifname + "': " + errno_text(e) +
                  " (is it up? 'ip link set " + ifname + " up')");
  }
  // Error frames too: bus-off and the controller's restart are part of the sensor's state.
  can_err_mask_t err = CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_PROT | CAN_ERR_BUSOFF |
                       CAN_ERR_BUSERROR | CAN_ERR_RESTARTED;
  ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err, sizeof err);
}

SocketCanTransport::~SocketCanTransport() {
  if (fd_ >= 0) ::close(fd_);
}

void SocketCanTransport::send(const CanFrame& f) {
  can_frame cf{};
  cf.can_id = f.id & CAN_SFF_MASK;
  cf.can_dlc = f.dlc;
  std::memcpy(cf.data, f.data.data(), 8);
  if (::write(fd_, &cf, sizeof cf) != static_cast<ssize_t>(sizeof cf)) {
    throw IoError("writing a CAN frame on '" + ifname_ + "' failed: " + errno_text(errno));
  }
}

bool SocketCanTransport::receive(CanFrame& f, int timeout_ms) {
  pollfd p{fd_, POLLIN, 0};
  if (::poll(&p, 1, timeout_ms) != 1) return false;
  can_frame cf{};
  if (::read(fd_, &cf, sizeof cf) != static_cast<ssize_t>(sizeof cf)) return false;
  f.error = (cf.can_id & CAN_ERR_FLAG) != 0;
  f.id = f.error ? (cf.can_id & CAN_ERR_MASK) : (cf.can_id & CAN_SFF_MASK);
  f.dlc = cf.can_dlc;
  std::memcpy(f.data.data(), cf.data, 8);
  return true;
}

void SocketCanTransport::set_filters(const std::vector<std::uint32_t>& ids) {
  std::vector<can_filter> fl;
  for (auto id : ids) fl.push_back({id, CAN_SFF_MASK});
  ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, fl.empty() ? nullptr : fl.data(),
               static_cast<socklen_t>(fl.size() * sizeof(can_filter)));
}

// ---------------------------------------------------------------------------------------------

AtiCanOemSensor::AtiCanOemSensor(CanTransport& t, int base, int timeout_ms)
    : t_(t), base_(base), timeout_ms_(timeout_ms) {
  std::vector<std::uint32_t> ids;
  for (std::uint8_t op = 0; op < 16; ++op) ids.push_back(can_oem::make_id(base, op));
  t_.set_filters(ids);
}

void AtiCanOemSensor::initialise() {
  for (int row = 0; row < 6; ++row) {
    t_.send(can_oem::read_matrix_request(base_, row));
    CanFrame f[3];
    for (auto& x : f) {
      if (!t_.receive(x, timeout_ms_)) {
        throw IoError("the ATI CAN board (base id " + std::to_string(base_) +
                      ") did not answer READ_MATRIX row " + std::to_string(row) +
                      ": check sensor.can.base_id, the bit rate and the wiring");
      }
    }
    double r[6];
    if (!can_oem::decode_matrix_row(f, base_, r)) {
      throw IoError("malformed READ_MATRIX reply for row " + std::to_string(row));
    }
    for (int k = 0; k < 6; ++k) c_(row, k) = r[k];
  }
  t_.send(can_oem::read_counts_request(base_));
  CanFrame f;
  std::uint32_t cpf = 0, cpt = 0;
  if (!t_.receive(f, timeout_ms_) || !can_oem::decode_counts(f, base_, cpf, cpt)) {
    throw IoError("the ATI CAN board did not report its counts per unit (READ_COUNTS_PER_UNIT)");
  }
  cpf_ = cpf;
  cpt_ = cpt;
}

void AtiCanOemSensor::on_error_frame(const CanFrame& f) noexcept {
  ++bus_errors_;
  if ((f.id & can_err::kBusOff) != 0) bus_off_ = true;
  if ((f.id & can_err::kRestarted) != 0) {
    if (bus_off_) ++restarts_;
    bus_off_ = false;
  }
}

void AtiCanOemSensor::flush() {
  CanFrame f;
  while (t_.receive(f, 0)) {
    if (f.error) {
      on_error_frame(f);
    } else {
      ++stale_;  // a reply nobody waits for any more
    }
  }
}

bool AtiCanOemSensor::read_gauges(can_oem::Gauges& g) {
  flush();
  t_.send(can_oem::read_sg_request(base_));
  const std::uint32_t id0 = can_oem::make_id(base_, can_oem::kReadSg);
  const std::uint32_t id1 = can_oem::make_id(base_, can_oem::kReadSg2);
  CanFrame first;
  bool have_first = false;
  // At most a handful of frames per reading: the two replies and whatever was late.
  for (int n = 0; n < 8; ++n) {
    CanFrame f;
    if (!t_.receive(f, timeout_ms_)) break;
    if (f.error) {
      on_error_frame(f);
      continue;
    }
    if (f.id == id0) {
      if (have_first) ++stale_;  // the earlier op 0x0 was a late one
      first = f;
      have_first = true;
    } else if (f.id == id1 && have_first) {
      if (can_oem::decode_gauges(first, f, base_, g)) return true;
      ++bad_;
      return false;
    } else {
      ++stale_;  // op 0x1 before any op 0x0, or another opcode's reply
    }
  }
  ++timeouts_;
  return false;
}

bool AtiCanOemSensor::read(common::Wrench& out, std::uint16_t& status) {
  can_oem::Gauges g;
  if (!read_gauges(g)) return false;
  status = g.status;
  static constexpr double kNoBias[6] = {};
  out = can_oem::convert(c_, g, kNoBias, cpf_, cpt_);
  return out.all_finite();
}

}  // namespace robocut::ft
