#include "robocut/ft/rdt.hpp"

namespace robocut::ft::rdt {
namespace {

inline void put16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
inline void put32(std::uint8_t* p, std::uint32_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v >> 24);
  p[1] = static_cast<std::uint8_t>(v >> 16);
  p[2] = static_cast<std::uint8_t>(v >> 8);
  p[3] = static_cast<std::uint8_t>(v);
}
inline std::uint16_t get16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}
inline std::uint32_t get32(const std::uint8_t* p) noexcept {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

}  // namespace

void encode_request(const Request& r, std::uint8_t out[kRequestSize]) noexcept {
  put16(out, kHeader);
  put16(out + 2, r.command);
  put32(out + 4, r.sample_count);  // all four bytes (one public driver writes only two)
}

RequestError decode_request(const std::uint8_t* p, std::size_t n, Request& out) noexcept {
  if (n != kRequestSize && n != kExtendedRequestSize) return RequestError::kWrongLength;
  if (get16(p) != kHeader) return RequestError::kWrongHeader;
  out.command = static_cast<std::uint16_t>(get16(p + 2) & 0x7FFF);  // high bit: extended form
  out.sample_count = get32(p + 4);
  return RequestError::kNone;
}

void encode_record(const Record& r, std::uint8_t out[kRecordSize]) noexcept {
  put32(out, r.rdt_sequence);
  put32(out + 4, r.ft_sequence);
  put32(out + 8, r.status);
  for (int i = 0; i < 6; ++i) put32(out + 12 + 4 * i, static_cast<std::uint32_t>(r.counts[i]));
}

void decode_record(const std::uint8_t in[kRecordSize], Record& out) noexcept {
  out.rdt_sequence = get32(in);
  out.ft_sequence = get32(in + 4);
  out.status = get32(in + 8);
  for (int i = 0; i < 6; ++i) out.counts[i] = static_cast<std::int32_t>(get32(in + 12 + 4 * i));
}

int decode_datagram(const std::uint8_t* p, std::size_t n, Record* out, int max,
                    DatagramError& err) noexcept {
  err = DatagramError::kNone;
  if (n == 0) {
    err = DatagramError::kEmpty;
    return 0;
  }
  if (n % kRecordSize != 0) {
    err = DatagramError::kPartialRecord;
    return 0;
  }
  const auto count = static_cast<int>(n / kRecordSize);
  if (count > max) {
    err = DatagramError::kTooManyRecords;
    return 0;
  }
  for (int i = 0; i < count; ++i)
    decode_record(p + static_cast<std::size_t>(i) * kRecordSize, out[i]);
  return count;
}

const char* to_string(DatagramError e) noexcept {
  switch (e) {
    case DatagramError::kNone:
      return "none";
    case DatagramError::kEmpty:
      return "empty datagram";
    case DatagramError::kPartialRecord:
      return "length not a multiple of 36";
    case DatagramError::kTooManyRecords:
      return "more records than the receive buffer holds";
  }
  return "?";
}

}  // namespace robocut::ft::rdt
